"""Evidence preprocessing in integer arithmetic: signals -> ring buffers -> windows -> states.

The spec's evidence mappings (:mod:`iswhm_dsl.grammar.evidence`) become a :class:`PreprocessPlan`
(signals, and per observed variable its window, thresholds and hysteresis). :class:`Preprocessor`
runs it exactly as the generated C (:mod:`iswhm_dsl.codegen.preprocess_c`) does: ``push(signal,
value)`` appends one int32 sample to every ring buffer fed by that signal; ``evidence()`` computes,
per variable, the window value in int64 and the interval with hysteresis, returning the state
index (into the variable's states) or -1 while no sample has arrived. Only integer operations with
C semantics are used (floor division written out), so the two agree bit for bit.
"""
from __future__ import annotations

from dataclasses import dataclass

from iswhm_dsl.errors import IswhmError

OPS = {"last": 0, "avg": 1, "min": 2, "max": 3, "rate": 4, "count": 5, "range": 6}
INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1


@dataclass(frozen=True)
class PpVar:
    var: int  # model variable index
    name: str
    signal: int  # index into PreprocessPlan.signals
    op: int
    length: int  # window length in samples
    size: int  # ring buffer size (length + 1 for rate)
    thresholds: tuple[int, ...]
    hysteresis: int
    states: tuple[int, ...]  # variable state index per interval


@dataclass(frozen=True)
class PreprocessPlan:
    model_name: str
    signals: tuple[str, ...]
    vars: tuple[PpVar, ...]

    @property
    def buffer_words(self) -> int:
        return sum(v.size for v in self.vars)


def plan_of(model) -> PreprocessPlan:
    """The preprocessing of every variable of ``model`` that has an evidence mapping, in model order."""
    items = [(i, v, v.attrs["evidence"]) for i, v in enumerate(model.variables)
             if isinstance(v.attrs, dict) and v.attrs.get("evidence") is not None]
    signals = tuple(sorted({ev.signal for _, _, ev in items}))
    out = []
    for i, v, ev in items:
        size = ev.length + 1 if ev.window == "rate" else ev.length
        out.append(PpVar(i, v.name, signals.index(ev.signal), OPS[ev.window], ev.length, size,
                         tuple(ev.thresholds), ev.hysteresis, tuple(v.state_index(s) for s in ev.states)))
    return PreprocessPlan(model.name, signals, tuple(out))


def floor_div(a: int, b: int) -> int:
    """floor(a / b) for b > 0 (the C computes C99's truncating quotient and corrects it)."""
    return a // b


def window_value(op: int, buf: list[int], head: int, count: int, size: int, length: int) -> int:
    """The window value over the ``count`` newest samples of a ring buffer (newest at head - 1)."""
    newest = buf[(head - 1) % size]
    if op == 0:
        return newest
    if op == 4:  # rate: newest - oldest of the last length + 1 samples
        oldest = buf[(head - count) % size]
        return newest - oldest
    n = min(count, length)
    acc = 0
    lo, hi = INT32_MAX, INT32_MIN
    for k in range(1, n + 1):
        x = buf[(head - k) % size]
        if op == 1:
            acc += x
        elif op == 2:
            lo = min(lo, x)
        elif op == 3:
            hi = max(hi, x)
        elif op == 6:
            lo, hi = min(lo, x), max(hi, x)
        else:
            acc += x != 0
    if op == 1:
        return floor_div(2 * acc + n, 2 * n)  # mean rounded half up
    if op == 2:
        return lo
    if op == 3:
        return hi
    if op == 6:  # range: max - min, in int64 (it can exceed int32)
        return hi - lo
    return acc


def classify(x: int, thresholds: tuple[int, ...], h: int, current: int) -> int:
    """Interval of ``x`` (0..k) with hysteresis against leaving ``current`` (-1: none yet)."""
    k = len(thresholds)
    if current < 0:
        s = 0
        while s < k and x >= thresholds[s]:
            s += 1
        return s
    s = current
    while s < k and x >= thresholds[s] + h:
        s += 1
    if s == current:
        while s > 0 and x < thresholds[s - 1] - h:
            s -= 1
    return s


class Preprocessor:
    """The run-time state: one ring buffer and one hysteresis interval per observed variable."""

    def __init__(self, plan: PreprocessPlan):
        self.plan = plan
        self.signal_index = {s: i for i, s in enumerate(plan.signals)}
        self._fed = [[k for k, v in enumerate(plan.vars) if v.signal == i] for i in range(len(plan.signals))]
        self.reset()

    def reset(self) -> None:
        self.bufs = [[0] * v.size for v in self.plan.vars]
        self.head = [0] * len(self.plan.vars)
        self.count = [0] * len(self.plan.vars)
        self.interval = [-1] * len(self.plan.vars)
        self.values = [0] * len(self.plan.vars)

    def push(self, signal: int | str, value: int) -> None:
        sig = self.signal_index[signal] if isinstance(signal, str) else int(signal)
        value = int(value)
        if not INT32_MIN <= value <= INT32_MAX:
            raise IswhmError.at("E639", f"signal {self.plan.signals[sig]!r} value {value} is outside int32")
        for k in self._fed[sig]:  # the entries this signal feeds, in plan order (as the C loop visits them)
            v = self.plan.vars[k]
            self.bufs[k][self.head[k]] = value
            self.head[k] = (self.head[k] + 1) % v.size
            if self.count[k] < v.size:
                self.count[k] += 1

    def evidence(self) -> list[int]:
        """State index per plan variable (-1 when its signal has no sample yet); updates hysteresis."""
        out = []
        for k, v in enumerate(self.plan.vars):
            if self.count[k] == 0:
                out.append(-1)
                continue
            x = window_value(v.op, self.bufs[k], self.head[k], self.count[k], v.size, v.length)
            self.values[k] = x
            self.interval[k] = classify(x, v.thresholds, v.hysteresis, self.interval[k])
            out.append(v.states[self.interval[k]])
        return out
