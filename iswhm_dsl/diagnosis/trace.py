"""Signal trace files: a time column ``t_ms`` and one column per evidence signal of a spec.

The format (docs/diagnosis-tests.md): plain comma-separated text, no quoting; the first line that is
neither blank nor a ``#`` comment is the header; every further row holds ``t_ms`` (non-decreasing)
and, per signal, an integer in the spec's raw units, or an empty cell when that signal has no
sample at that instant (signals sampled more slowly than the row rate). Every problem is a located
error (E700-E709): a signal the spec needs and the file lacks, an unknown column, time going
backwards, a NaN or a non-number, a value outside int32.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

from iswhm_dsl.codegen.preprocess import INT32_MAX, INT32_MIN
from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.io import read_text

TIME = "t_ms"


@dataclass(frozen=True)
class Row:
    t_ms: float
    values: tuple[tuple[str, int], ...]  # (signal, value) for the row's non-empty cells, in column order


@dataclass(frozen=True)
class Trace:
    path: str
    signals: tuple[str, ...]  # the signal columns, in file order
    rows: tuple[Row, ...]

    def series(self, signal: str) -> tuple[list[float], list[int]]:
        """Times and values of one signal's samples."""
        ts, xs = [], []
        for r in self.rows:
            for s, x in r.values:
                if s == signal:
                    ts.append(r.t_ms)
                    xs.append(x)
        return ts, xs


def _number(text: str, what: str, span: Span) -> float:
    try:
        x = float(text)
    except ValueError:
        raise IswhmError.at("E705", f"{what} {text!r} is not a number", span) from None
    if not math.isfinite(x):
        raise IswhmError.at("E705", f"{what} is {text!r}, not a finite number", span,
                            "leave the cell empty where a signal has no sample") from None
    return x


def _fields(line: str, lineno: int, path: str) -> list[tuple[str, Span]]:
    out, col = [], 1
    for f in line.split(","):
        out.append((f.strip(), Span(path, lineno, col + len(f) - len(f.lstrip()))))
        col += len(f) + 1
    return out


def parse_trace(text: str, path: str, needed: tuple[str, ...]) -> Trace:
    """The trace in ``text``, checked against the signals ``needed`` (a spec's evidence signals)."""
    lines = [(n, s) for n, s in enumerate(text.split("\n"), 1) if s.strip() and not s.lstrip().startswith("#")]
    if not lines:
        raise IswhmError.at("E700", "the trace is empty: it needs a header line (t_ms and one column per "
                            "signal) and rows", Span(path))
    head_no, head_line = lines[0]
    header = _fields(head_line, head_no, path)
    names = [n for n, _ in header]
    if TIME not in names:
        raise IswhmError.at("E701", f"the header has no {TIME!r} column (time of each row in milliseconds)",
                            Span(path, head_no, 1), "found: " + ", ".join(names))
    for k, (name, span) in enumerate(header):
        if name in names[:k]:
            raise IswhmError.at("E702", f"column {name!r} appears twice", span)
        if name != TIME and name not in needed:
            close = difflib.get_close_matches(name, needed, n=1)
            raise IswhmError.at("E702", f"column {name!r} is not an evidence signal of the spec", span,
                                f"did you mean {close[0]!r}?" if close else "signals: " + ", ".join(needed))
    missing = [s for s in needed if s not in names]
    if missing:
        raise IswhmError.at("E703", "the spec observes signal(s) the trace lacks: " + ", ".join(missing),
                            Span(path, head_no, 1), "add a column per signal (docs/diagnosis-tests.md)")
    ti = names.index(TIME)
    rows, last, seen = [], -math.inf, set()
    for lineno, line in lines[1:]:
        cells = _fields(line, lineno, path)
        if len(cells) != len(names):
            raise IswhmError.at("E708", f"the row has {len(cells)} fields, the header {len(names)}",
                                Span(path, lineno, 1))
        t_text, t_span = cells[ti]
        if not t_text:
            raise IswhmError.at("E705", f"{TIME} is empty", t_span)
        t = _number(t_text, TIME, t_span)
        if t < last:
            raise IswhmError.at("E704", f"time goes backwards: {t_text} ms after {last:g} ms", t_span,
                                "rows must be in time order")
        last = t
        values = []
        for k, (text, span) in enumerate(cells):
            if k == ti or not text:
                continue
            x = _number(text, f"signal {names[k]!r}", span)
            if x != int(x) or not INT32_MIN <= x <= INT32_MAX:
                raise IswhmError.at("E706", f"signal {names[k]!r} value {text} is not an int32 whole number",
                                    span, "signals are integers in the spec's raw units (e.g. mV, not V)")
            values.append((names[k], int(x)))
            seen.add(names[k])
        rows.append(Row(t, tuple(values)))
    silent = [s for s in needed if s not in seen]
    if silent:
        raise IswhmError.at("E707", "signal(s) without a single sample: " + ", ".join(silent),
                            Span(path, head_no, 1), "no evidence would ever be entered for them")
    return Trace(path, tuple(n for n in names if n != TIME), tuple(rows))


def load_trace(path: str, needed: tuple[str, ...]) -> Trace:
    return parse_trace(read_text(path), str(path), needed)


def trace_csv(signals: tuple[str, ...], rows) -> str:
    """A trace file from ``rows`` of (t_ms, {signal: value}) (a missing signal is an empty cell)."""
    lines = [",".join((TIME,) + tuple(signals))]
    for t, values in rows:
        cells = [str(int(t)) if t == int(t) else repr(float(t))]
        cells += [str(values[s]) if s in values else "" for s in signals]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"
