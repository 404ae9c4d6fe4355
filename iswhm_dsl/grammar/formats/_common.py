"""Pieces every foreign-format reader and writer shares: exact numbers, positions, names, metadata.

Numbers are read from their text into :class:`~fractions.Fraction` (never through ``float``), so
``0.1`` is exactly 1/10. Our own node metadata (kind, instance, clamp, deterministic, description)
travels as ``key = value`` pairs that each format stores in its own way (BIF ``property`` lines,
Hugin node attributes, XMLBIF ``PROPERTY`` elements).
"""
from __future__ import annotations

import bisect
import decimal
import json
import math
import re
from dataclasses import replace
from fractions import Fraction
from typing import Iterable, Mapping

from iswhm_dsl.errors import Diagnostic, Span, SpecError, warning
from iswhm_dsl.model import Kind, Model, Variable, normalise_rows
from iswhm_dsl.numbers import format_fraction, is_finite_decimal

# Rows whose sum is off from 1 by no more than this are renormalised exactly (with a warning).
ROUNDING_TOLERANCE = Fraction(1, 10**6)
# ... or, for a variable with many states, by half a unit in the sixth decimal place per entry:
# networks printed to six significant digits (aGrUM's Munin1: 19 states summing to 0.99999897)
# carry that much rounding. A row of n entries may be off by max(1e-6, n * 5e-7).
ROUNDING_PER_ENTRY = Fraction(5, 10**7)


def rounding_tolerance(card: int) -> Fraction:
    """How far from 1 a row of ``card`` printed entries may sum and still be renormalised (W211)."""
    return max(ROUNDING_TOLERANCE, card * ROUNDING_PER_ENTRY)
# Decimal exponents beyond this are refused: 1e999999999 would take minutes to build exactly.
MAX_EXPONENT = 400
MAX_DIGITS = 400
# Largest CPT (rows x states) an import may declare; pgmpy's largest (mildew) has 280,000 entries.
MAX_CELLS = 5_000_000

_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[+-]?[0-9]+/[0-9]+")
_number_cache: dict[str, Fraction] = {}


def number_or_none(text: str) -> Fraction | None:
    """The exact value of a decimal (``0.1``, ``1.0E-2``, ``.5``, ``5.``) or ratio (``1/3``) text."""
    value = _number_cache.get(text)
    if value is not None:
        return value
    if len(text) > MAX_DIGITS or _NUMBER.fullmatch(text) is None:
        return None
    mantissa, _, exponent = text.lower().partition("e")
    if exponent and abs(int(exponent)) > MAX_EXPONENT:
        return None
    if "/" in mantissa:
        num, den = mantissa.split("/")
        if int(den) == 0:
            return None
        value = Fraction(int(num), int(den))
    else:
        sign = -1 if mantissa.startswith("-") else 1
        mantissa = mantissa.lstrip("+-")
        whole, _, frac = mantissa.partition(".")
        digits = int((whole or "0") + frac) if (whole or frac) else 0
        value = sign * Fraction(digits, 10 ** len(frac))
        if exponent:
            e = int(exponent)
            value = value * 10**e if e >= 0 else value / 10**-e
    if len(_number_cache) < 100_000:
        _number_cache[text] = value
    return value


class Lines:
    """Offset -> (line, column) for one text, by binary search over the line starts."""

    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self._starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def end(self) -> Span:
        """The position just after the last line (for "unexpected end of file")."""
        return Span(self.path, len(self._starts), 1)

    def span(self, offset: int, end: int | None = None) -> Span:
        line = bisect.bisect_right(self._starts, offset)
        col = offset - self._starts[line - 1] + 1
        if end is None:
            return Span(self.path, line, col)
        end_line = bisect.bisect_right(self._starts, end)
        return Span(self.path, line, col, end_line, end - self._starts[end_line - 1] + 1)


def clean_name(name: str, what: str, span: Span | None, notes: list[Diagnostic]) -> str:
    """Our names hold no white space: a foreign ``"Dog Problem"`` becomes ``Dog_Problem`` (warned)."""
    if name and not any(c.isspace() for c in name):
        return name
    fixed = re.sub(r"\s+", "_", name.strip())
    notes.append(warning("W330", f"{what} {name!r} contains white space; renamed {fixed!r}", span,
                         "our names may not contain white space"))
    return fixed


# ---- our metadata as key = value pairs -------------------------------------------------------------
META_KEYS = ("kind", "instance", "clamp", "deterministic", "description")


def meta_pairs(var: Variable) -> list[tuple[str, str]]:
    """The metadata of ``var`` that differs from the defaults, as (key, text) pairs in fixed order."""
    out: list[tuple[str, str]] = []
    if var.kind is not None:
        out.append(("kind", var.kind.value))
    if var.instance is not None:
        out.append(("instance", var.instance))
    if var.clamp is not None:
        out.append(("clamp", var.clamp))
    if var.deterministic:
        out.append(("deterministic", "true"))
    if var.description:
        out.append(("description", var.description))
    return out


def quote(text: str) -> str:
    """A double-quoted string with JSON escapes; ``;`` is escaped too so BIF property lines stay whole."""
    return json.dumps(text, ensure_ascii=False).replace(";", "\\u003b")


def unquote(text: str, span: Span | None, code: str) -> str:
    """The inverse of :func:`quote`; bare text is returned stripped."""
    text = text.strip()
    if not text.startswith('"'):
        return text
    try:
        value = json.loads(text)
    except ValueError:
        value = None
    if not isinstance(value, str):
        raise SpecError.at(code, f"malformed quoted string {text[:40]!r}", span,
                           'use "..." with backslash escapes')
    return value


def apply_meta(fields: dict, key: str, value: str, span: Span | None, code: str) -> bool:
    """Store one metadata pair into Variable keyword ``fields``; False when ``key`` is not ours."""
    key = key.strip().lower()
    if key == "kind":
        try:
            fields["kind"] = Kind.parse(value)
        except KeyError:
            raise SpecError.at("E312", f"unknown node kind {value!r}", span,
                               "one of " + ", ".join(k.value for k in Kind)) from None
    elif key == "instance":
        fields["instance"] = value
    elif key == "clamp":
        fields["clamp"] = value
    elif key == "deterministic":
        low = value.strip().lower()
        if low not in ("true", "false", "1", "0", "yes", "no"):
            raise SpecError.at("E312", f"deterministic must be true or false, not {value!r}", span)
        fields["deterministic"] = low in ("true", "1", "yes")
    elif key == "description":
        fields["description"] = value
    else:
        return False
    return True


# ---- building the model ----------------------------------------------------------------------------
def finish(variables: Iterable[Variable], name: str, path: str, notes: list[Diagnostic],
           code: str = "E301", network: Mapping[str, object] | None = None) -> Model:
    """A Model whose rows that are off from 1 only by rounding are renormalised exactly (warned).

    The rows as the file gave them are kept in ``attrs["source_rows"]`` so writers can emit the
    original decimal text (readable by every tool) instead of a ``p/q`` ratio; see :func:`rows_to_write`.
    """
    out = []
    network = network or {}
    for var in restore_peer_names(list(variables), code):
        if all(_sums_to_one(row) for row in var.cpt):
            out.append(var)
            continue
        fixed, more = normalise_rows(var, rounding_tolerance(var.card))
        if more:
            source = {r: row for r, (row, new) in enumerate(zip(var.cpt, fixed.cpt)) if row != new}
            fixed = with_attrs(fixed, {"source_rows": source})
        out.append(fixed)
        notes.extend(more)
    return Model(tuple(out), name=str(network.get("name") or name or "model"), source=path, warnings=tuple(notes),
                 description=str(network.get("description", "")), telemetry_bits=network.get("telemetry_bits"))


def _sums_to_one(row: tuple[Fraction, ...]) -> bool:
    """Exact ``sum(row) == 1`` in integers over the common denominator (much faster than Fractions)."""
    if not row:
        return False
    den = math.lcm(*(x.denominator for x in row))
    return sum(x.numerator * (den // x.denominator) for x in row) == den


def rows_to_write(var: Variable) -> list[tuple[Fraction, ...]]:
    """The CPT rows a writer emits: a renormalised row as its source text's values when those still
    renormalise to exactly this row (so re-reading gives the identical model), else the row itself."""
    source = var.attrs.get("source_rows") or {}
    if not source:
        return list(var.cpt)
    out = []
    for r, row in enumerate(var.cpt):
        original = source.get(r) if isinstance(source, dict) else None
        if original is not None and len(original) == len(row):
            total = sum(original, Fraction(0))
            if total > 0 and all(o / total == x for o, x in zip(original, row)):
                out.append(original)
                continue
        out.append(row)
    return out


def rows_from_child_major(values: list[Fraction], card: int) -> list[tuple[Fraction, ...]]:
    """Rows (one per parent configuration) from a flat list that has the child state slowest."""
    n = len(values) // card
    return [tuple(values[s * n + r] for s in range(card)) for r in range(n)]


def number_writer(digits: int | None):
    """A cached Fraction -> text function for writers.

    ``digits=None`` (the default) is exact: a decimal where one exists, else ``p/q``. With ``digits``,
    a value without a finite decimal expansion is rounded to that many significant digits instead,
    for tools that cannot read ``p/q``; re-reading such a file renormalises the rows (warning W211).
    """
    cache: dict[Fraction, str] = {}

    def text(x: Fraction) -> str:
        out = cache.get(x)
        if out is None:
            if digits is None or is_finite_decimal(x):
                out = format_fraction(x)
            else:
                with decimal.localcontext() as ctx:
                    ctx.prec = digits
                    out = str(decimal.Decimal(x.numerator) / decimal.Decimal(x.denominator))
            cache[x] = out
        return out

    return text


def with_attrs(var: Variable, extra: Mapping[str, object]) -> Variable:
    attrs = dict(var.attrs)
    attrs.update(extra)
    return replace(var, attrs=attrs)


# ---- what peers (pgmpy, pyAgrum, Hugin) can read ---------------------------------------------------
# Peers read our exports with hand-written scanners that take no backslash escapes inside quoted
# strings, stop a property at ';', split it at '=', drop '//' comments even inside strings and scan
# the whole text for 'node ', 'variable', 'probability' and 'potential'. Our own text (descriptions,
# instances, evidence, real names) therefore travels percent-encoded: every character outside
# _TEXT_SAFE is written as %XX (UTF-8 bytes), and so are the characters of those sequences.
_TEXT_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"
                       " _.,:!?'()[]{}<>+*/@#$^&|~-")
_TRIGGERS = re.compile(r"//|/\*|\*/|(?i:node|variable|probability|potential)")
# Names every peer takes bare: pyAgrum's BIF ident (letter {letter | digit | . ? - %}), pgmpy's
# Word(alphanums + "-_."), minus the keywords of the BIF and Hugin grammars.
PEER_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
PEER_STATE = re.compile(r"(?:[A-Za-z_][A-Za-z0-9_.\-]*|[0-9]+)\Z")
RESERVED = frozenset({"network", "variable", "probability", "property", "type", "discrete", "default",
                      "table", "node", "potential", "net", "class", "states", "data", "label"})


def pct(text: str, also: str = "") -> str:
    """``text`` percent-encoded for peers (see above); ``also`` lists more characters to encode."""
    out = []
    for ch in text:
        if ch in _TEXT_SAFE and ch not in also:
            out.append(ch)
        else:
            out.extend(f"%{b:02X}" for b in ch.encode("utf-8"))
    return _TRIGGERS.sub(lambda m: m.group()[0] + "%%%02X" % ord(m.group()[1]) + m.group()[2:], "".join(out))


def unpct(text: str, span: Span | None, code: str) -> str:
    """The inverse of :func:`pct` (any %XX sequence is decoded; bad UTF-8 is refused)."""
    if "%" not in text:
        return text
    from urllib.parse import unquote

    try:
        return unquote(text, errors="strict")
    except UnicodeDecodeError:
        raise SpecError.at(code, f"percent-encoded text {text[:40]!r} is not UTF-8", span) from None


def peer_names(names: Iterable[str], pattern: re.Pattern[str] = PEER_NAME) -> list[str]:
    """A peer-readable, unique stand-in for each name: the name itself when it already is one."""
    names = list(names)
    ok = [bool(pattern.match(n)) and n.lower() not in RESERVED for n in names]
    taken = {n for n, good in zip(names, ok) if good}
    out = []
    for name, good in zip(names, ok):
        if good:
            out.append(name)
            continue
        base = re.sub(r"[^A-Za-z0-9_]", "_", name) or "_"
        if not (base[0].isalpha() or base[0] == "_") or base.lower() in RESERVED:
            base = "n_" + base
        ident, k = base, 2
        while ident in taken:
            ident, k = f"{base}_{k}", k + 1
        taken.add(ident)
        out.append(ident)
    return out


def peer_number(x: Fraction) -> str:
    """The shortest decimal that reads back as the same float as ``x`` (``repr(float(x))``)."""
    return repr(float(x))


def peer_cells(var: Variable, rows: list[tuple[Fraction, ...]], cache: dict) -> tuple[list[list[str]], str]:
    """The cells of ``rows`` as peer decimals, and the ``iswhm_exact`` text (``row:col:value`` words)
    naming every cell whose decimal is not exactly its value ('' when all are exact)."""
    texts, exact = [], []
    for r, row in enumerate(rows):
        line = []
        for k, x in enumerate(row):
            hit = cache.get(x)
            if hit is None:
                text = peer_number(x)
                hit = cache[x] = (text, number_or_none(text) == x)
            line.append(hit[0])
            if not hit[1]:
                exact.append(f"{r}:{k}:{format_fraction(x)}")
        texts.append(line)
    return texts, " ".join(exact)


def _evidence_text(ev) -> str:
    parts = ["signal", ev.signal, "window", ev.window, str(ev.length), "thresholds",
             *map(str, ev.thresholds), "hysteresis", str(ev.hysteresis), "states",
             *(pct(s, " ") for s in ev.states)]
    return " ".join(parts)


def peer_meta(var: Variable, state_names: list[str] | None = None,
              ident: str | None = None) -> list[tuple[str, str]]:
    """Every piece of ``var`` a peer file must carry for iswhm to read it back, as (key, value):
    ``kind`` and ``deterministic`` as bare words, the rest percent-encoded under ``iswhm_*`` keys.
    ``state_names``/``ident`` are the stand-ins written for peers; the real ones are kept when they differ."""
    out: list[tuple[str, str]] = []
    if ident is not None and ident != var.name:
        out.append(("iswhm_name", pct(var.name)))
    if state_names is not None and list(state_names) != list(var.states):
        out.append(("iswhm_states", " ".join(pct(s, " ") for s in var.states)))
    if var.kind is not None:
        out.append(("kind", var.kind.value))
    if var.instance is not None:
        out.append(("iswhm_instance", pct(var.instance)))
    if var.clamp is not None:
        out.append(("iswhm_clamp", pct(var.clamp)))
    if var.deterministic:
        out.append(("deterministic", "true"))
    if var.description:
        out.append(("iswhm_description", pct(var.description)))
    attrs = var.attrs if isinstance(var.attrs, Mapping) else {}
    ev = attrs.get("evidence")
    if ev is not None:
        out.append(("iswhm_evidence", _evidence_text(ev)))
    rule = attrs.get("rule")
    if isinstance(rule, Mapping) and rule.get("then"):
        if rule.get("if"):
            out.append(("iswhm_rule_if", pct(str(rule["if"]))))
        out.append(("iswhm_rule_then", pct(str(rule["then"]))))
        if rule.get("weight") is not None:
            out.append(("iswhm_rule_weight", format_fraction(Fraction(rule["weight"]))))
    return out


def network_meta(model: Model, ident: str | None = None) -> list[tuple[str, str]]:
    """The model-level pairs: the real name (when ``ident`` differs), description, telemetry bits."""
    out = []
    if ident is not None and ident != (model.name or "model"):
        out.append(("iswhm_network", pct(model.name or "model")))
    if model.description:
        out.append(("iswhm_description", pct(model.description)))
    if model.telemetry_bits is not None:
        out.append(("iswhm_telemetry_bits", str(model.telemetry_bits)))
    return out


PEER_KEYS = ("iswhm_name", "iswhm_states", "iswhm_instance", "iswhm_clamp", "iswhm_description",
             "iswhm_evidence", "iswhm_rule_if", "iswhm_rule_then", "iswhm_rule_weight", "iswhm_exact")


def apply_peer_meta(fields: dict, key: str, value: str, span: Span | None, code: str) -> bool:
    """Store one pair written by :func:`peer_meta` (or a plain metadata pair) into ``fields``;
    False when the key is neither. Names, states, evidence, rules and exact values are resolved
    later by :func:`finish` (they need the whole model)."""
    key = key.strip()
    low = key.lower()
    if low in ("iswhm_instance", "iswhm_clamp", "iswhm_description"):
        return apply_meta(fields, low[len("iswhm_"):], unpct(value.strip(), span, code), span, code)
    if low in PEER_KEYS:
        fields.setdefault("attrs", {}).setdefault("_peer", {})[low] = (value.strip(), span)
        return True
    return apply_meta(fields, key, value, span, code)


def apply_network_meta(out: dict, key: str, value: str, span: Span | None, code: str) -> bool:
    low = key.strip().lower()
    if low == "iswhm_network":
        out["name"] = unpct(value.strip(), span, code)
    elif low == "iswhm_description":
        out["description"] = unpct(value.strip(), span, code)
    elif low == "iswhm_telemetry_bits":
        text = value.strip()
        if not re.fullmatch(r"[0-9]{1,3}", text):
            raise SpecError.at(code, f"iswhm_telemetry_bits must be a whole number, not {text[:40]!r}", span)
        out["telemetry_bits"] = int(text)
    else:
        return False
    return True


def _restore(var: Variable, peer: dict, code: str) -> tuple[Variable, str | None]:
    """``var`` with the exact values, real state names, rule and (later) evidence of its iswhm_* pairs;
    also the real name when iswhm_name gives one."""
    attrs = {k: v for k, v in var.attrs.items() if k != "_peer"}
    changes: dict = {}
    if "iswhm_exact" in peer:
        text, span = peer["iswhm_exact"]
        rows = [list(row) for row in var.cpt]
        for word in text.split():
            r, _, rest = word.partition(":")
            k, _, num = rest.partition(":")
            value = number_or_none(num) if r.isdigit() and k.isdigit() else None
            if value is None or int(r) >= len(rows) or int(k) >= len(rows[int(r)]):
                raise SpecError.at("E310", f"iswhm_exact of {var.name!r}: {word[:40]!r} is not "
                                   "row:column:value inside the table", span)
            rows[int(r)][int(k)] = value
        changes["cpt"] = tuple(tuple(row) for row in rows)
    if "iswhm_states" in peer:
        text, span = peer["iswhm_states"]
        states = tuple(unpct(s, span, code) for s in text.split())
        if len(states) != len(var.states) or len(set(states)) != len(states):
            raise SpecError.at(code, f"iswhm_states of {var.name!r} names {len(states)} distinct states; "
                               f"the variable has {len(var.states)}", span)
        attrs["_state_map"] = dict(zip(var.states, states))
        changes["states"] = states
    if "iswhm_rule_then" in peer:
        rule = {"if": None, "then": unpct(peer["iswhm_rule_then"][0], peer["iswhm_rule_then"][1], code),
                "weight": None}
        if "iswhm_rule_if" in peer:
            rule["if"] = unpct(peer["iswhm_rule_if"][0], peer["iswhm_rule_if"][1], code)
        if "iswhm_rule_weight" in peer:
            text, span = peer["iswhm_rule_weight"]
            rule["weight"] = number_or_none(text)
            if rule["weight"] is None:
                raise SpecError.at("E310", f"iswhm_rule_weight of {var.name!r} is not a number", span)
        attrs["rule"] = rule
    if "iswhm_evidence" in peer:
        attrs["_evidence"] = peer["iswhm_evidence"]
    name = None
    if "iswhm_name" in peer:
        name = unpct(*peer["iswhm_name"], code)
        if not name:
            raise SpecError.at(code, f"empty iswhm_name on {var.name!r}", peer["iswhm_name"][1])
    return replace(var, attrs=attrs, **changes), name


def _evidence(var: Variable, text: str, span: Span | None, code: str):
    """The Evidence of an ``iswhm_evidence`` text, validated as the spec's ``evidence:`` mapping is."""
    from iswhm_dsl.grammar.evidence import parse_evidence
    from iswhm_dsl.grammar.yaml_spec import parse_doc

    words = text.split()
    fields: dict = {}
    key, i = None, 0
    try:
        while i < len(words):
            key = words[i]
            if key in ("signal", "hysteresis"):
                fields[key] = words[i + 1] if key == "signal" else int(words[i + 1])
                i += 2
            elif key == "window":
                op, n = words[i + 1], int(words[i + 2])
                fields["window"] = "last" if op == "last" else {op: n}
                i += 3
            elif key in ("thresholds", "states"):
                i += 1
                items = []
                while i < len(words) and words[i] not in ("signal", "window", "thresholds", "hysteresis",
                                                          "states"):
                    items.append(int(words[i]) if key == "thresholds" else unpct(words[i], span, code))
                    i += 1
                fields[key] = items
            else:
                raise ValueError(key)
    except (ValueError, IndexError):
        raise SpecError.at(code, f"iswhm_evidence of {var.name!r} is malformed near {str(key)[:40]!r}", span,
                           "signal S window OP N thresholds T... hysteresis H states S...") from None
    try:
        node = parse_doc(json.dumps({"evidence": fields}), "iswhm_evidence").items["evidence"]
        return parse_evidence(node, var.name, var.kind.value if var.kind else None, var.states)
    except SpecError as exc:
        d = exc.diagnostics[0]
        raise SpecError.at(d.code, d.message, span, d.hint) from None


def restore_peer_names(variables: list[Variable], code: str) -> list[Variable]:
    """Undo what :func:`peer_meta` did for peers: real names, states, exact values, rules, evidence."""
    if not any("_peer" in v.attrs for v in variables):
        return variables
    renamed: dict[str, str] = {}
    staged = []
    for var in variables:
        peer = var.attrs.get("_peer")
        if peer:
            var, name = _restore(var, peer, code)
            if name is not None:
                renamed[var.name] = name
        staged.append(var)
    state_maps = {v.name: v.attrs["_state_map"] for v in staged if "_state_map" in v.attrs}
    out = []
    for var in staged:
        attrs = dict(var.attrs)
        attrs.pop("_state_map", None)
        clamp = var.clamp
        if clamp is not None and var.name in state_maps and clamp not in var.states:
            clamp = state_maps[var.name].get(clamp, clamp)
        var = replace(var, name=renamed.get(var.name, var.name),
                      parents=tuple(renamed.get(p, p) for p in var.parents), clamp=clamp, attrs=attrs)
        if "_evidence" in attrs:
            text, span = attrs.pop("_evidence")
            attrs["evidence"] = _evidence(var, text, span, code)
            var = replace(var, attrs=attrs)
        out.append(var)
    return out


def losses(model: Model, fmt: str, names: bool, meta: bool, exact: bool) -> list[Diagnostic]:
    """One W332 warning listing what writing ``model`` as ``fmt`` drops (``iswhm convert`` prints it)."""
    lost = []
    if names and any(v.name != f"var_{i}" or v.states != tuple(str(k) for k in range(v.card))
                     for i, v in enumerate(model.variables)):
        lost.append("variable and state names (UAI numbers them var_0, ... and 0, 1, ...)")
    if meta:
        for what, test in (("kinds", lambda v: v.kind is not None), ("instances", lambda v: v.instance is not None),
                           ("clamps", lambda v: v.clamp is not None), ("deterministic flags", lambda v: v.deterministic),
                           ("descriptions", lambda v: bool(v.description)),
                           ("evidence mappings", lambda v: v.attrs.get("evidence") is not None),
                           ("flight rules", lambda v: bool(v.attrs.get("rule")))):
            hit = [v.name for v in model.variables if test(v)]
            if hit:
                lost.append(f"{what} of {len(hit)} variable(s) ({', '.join(hit[:3])}{', ...' if len(hit) > 3 else ''})")
        if model.description:
            lost.append("the model description")
        if model.telemetry_bits is not None:
            lost.append("telemetry_bits")
    if exact:
        n = sum(1 for v in model.variables for row in rows_to_write(v) for x in row
                if number_or_none(peer_number(x)) != x)
        if n:
            lost.append(f"the exact value of {n} CPT entr{'y' if n == 1 else 'ies'} without a float-exact "
                        "decimal (written as the nearest float's shortest decimal)")
    if not lost:
        return []
    return [warning("W332", f"{fmt} cannot hold " + "; ".join(lost) + ": they are dropped",
                    Span(model.source or model.name or "model"),
                    "write .yaml, .iswhm, .bif, .net or .xmlbif to keep everything")]
