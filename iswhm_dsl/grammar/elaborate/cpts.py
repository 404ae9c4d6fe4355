"""Pass 5: a pending declaration -> a flat :class:`Variable` with exact rows (prior, list or keyed
cpt, function, sensor template, flight rule)."""
from __future__ import annotations

import itertools
from fractions import Fraction

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar import conditions as C
from iswhm_dsl.grammar.document import DMap, DNode, DSeq, describe, expect_map, expect_seq
from iswhm_dsl.grammar.elaborate.keyed import keyed
from iswhm_dsl.grammar.elaborate.schema import MAX_MATCH_WORK, MAX_ROWS, RULE_STATES
from iswhm_dsl.grammar.elaborate.scope import Pending, PendingRule, PendingVar
from iswhm_dsl.grammar.elaborate.values import did_you_mean, expect_number, name_text
from iswhm_dsl.grammar.evidence import parse_evidence
from iswhm_dsl.model import Kind, Variable


def build(p: Pending, states: dict[str, tuple[str, ...]]) -> Variable:
    """The flat variable of a pending declaration, its rows exact, given every variable's states."""
    if isinstance(p, PendingRule):
        return _rule_variable(p, states)
    own = states[p.name]
    pnames = [r.name for r in p.parents]
    pstates = [states[n] for n in pnames]
    nrows = 1
    for s in pstates:
        nrows *= len(s)
    if nrows > MAX_ROWS:
        raise SpecError.at("E204", f"{p.name!r} has {nrows} parent combinations, over the limit of {MAX_ROWS}",
                           p.span)
    attrs: dict[str, object] = {}
    if p.source == "prior":
        row, span = _row(p.node.items["prior"], f"prior of {p.name!r}")
        rows, spans = [row], [span]
    elif p.source == "cpt":
        rows, spans = _cpt_rows(p, pnames, pstates)
    elif p.source == "function":
        rows, spans = _function_rows(p, pnames, pstates, own)
    else:
        rows, spans = _sensor_rows(p, pstates, own, states)
        attrs["sensor"] = {"reads": p.sensor["reads"].name,
                           "health": p.sensor["health"].name if p.sensor["health"] else None,
                           "noise": p.sensor["noise"]}
    if "evidence" in p.node:  # the signal and preprocessing that observe it (grammar/evidence.py)
        attrs["evidence"] = parse_evidence(p.node.items["evidence"], p.name,
                                           p.kind.value if p.kind else None, own)
    return Variable(p.name, own, tuple(pnames), tuple(rows), p.kind, p.instance, p.clamp, p.deterministic,
                    p.description, p.span, tuple(spans), attrs)


def _cpt_rows(p: PendingVar, pnames, pstates):
    node = p.node.items["cpt"]
    what = f"cpt of {p.name!r}"
    if isinstance(node, DSeq):
        rows, spans = [], []
        for item in node:
            row, span = _row(item, f"a row of the {what}")
            rows.append(row)
            spans.append(span)
        return rows, spans
    if not isinstance(node, DMap):
        raise SpecError.at("E102", f"{what} must be a mapping of parent states to rows, or a list of rows, "
                           f"found {describe(node)}", node.span)
    cache: dict[int, tuple] = {}

    def value(v: DNode):
        if id(v) not in cache:
            cache[id(v)] = _row(v, f"a row of the {what}")
        return cache[id(v)]

    chosen = keyed(node, p.name, pnames, pstates, what, p.node.key_span("cpt"))
    rows, spans = [], []
    for v in chosen:
        row, span = value(v)
        rows.append(row)
        spans.append(span)
    return rows, spans


def _function_rows(p: PendingVar, pnames, pstates, own):
    node = expect_map(p.node.items["function"], f"function of {p.name!r}")
    chosen = keyed(node, p.name, pnames, pstates, f"function of {p.name!r}", p.node.key_span("function"))
    rows, spans = [], []
    for v in chosen:
        state = name_text(v, f"a value of the function of {p.name!r}")
        if state not in own:
            raise SpecError.at("E159", f"function of {p.name!r} gives {state!r}, which is not one of its "
                               f"states {list(own)}", v.span, did_you_mean(state, own))
        rows.append(tuple(Fraction(int(s == state)) for s in own))
        spans.append(v.span)
    return rows, spans


def _rule_variable(p: PendingRule, states) -> Variable:
    parents: list[str] = []
    for cond, (base, quoted) in zip((p.cond_if, p.cond_then), p.places):
        if cond is None:
            continue
        for cmp in C.comparisons(cond):
            if cmp.state not in states[cmp.var]:
                raise SpecError.at("E171", f"rule {p.name!r}: {cmp.state!r} is not a state of {cmp.var!r} "
                                   f"(states: {', '.join(states[cmp.var])})",
                                   C.offset_span(base, cmp.state_offset, quoted) or p.span,
                                   did_you_mean(cmp.state, states[cmp.var]))
            if cmp.var not in parents:
                parents.append(cmp.var)
    nrows = 1
    for v in parents:
        nrows *= len(states[v])
    work = nrows * sum(len(C.comparisons(c)) for c in (p.cond_if, p.cond_then) if c is not None)
    if nrows > MAX_ROWS or work > MAX_MATCH_WORK:
        raise SpecError.at("E204", f"rule {p.name!r} mentions variables with {nrows} combinations: too many "
                           "to tabulate", p.span, "split the rule into smaller rules")
    w = p.weight
    rows = []
    for config in itertools.product(*(states[v] for v in parents)):
        assignment = dict(zip(parents, config))
        holds = (p.cond_if is not None and not C.evaluate(p.cond_if, assignment)) or \
            C.evaluate(p.cond_then, assignment)
        rows.append((Fraction(1), Fraction(0)) if holds else (1 - w, w))
    attrs = {"rule": {"if": C.to_text(p.cond_if) if p.cond_if is not None else None,
                      "then": C.to_text(p.cond_then), "weight": w}}
    return Variable(p.name, RULE_STATES, tuple(parents), tuple(rows), Kind.BEHAVIOR, p.scope.instance,
                    "holds", w == 1, p.description, p.span, (), attrs)


def _row(node: DNode, what: str) -> tuple[tuple[Fraction, ...], Span]:
    seq = expect_seq(node, what)
    return tuple(expect_number(x, "probability") for x in seq), seq.span


def _sensor_rows(p: PendingVar, pstates, own: tuple[str, ...], states) -> tuple[list, list]:
    spec = p.sensor
    reads = spec["reads"].name
    for u, (s, span) in spec["map"].items():
        if u not in states[reads]:
            raise SpecError.at("E162", f"sensor map of {p.name!r}: {u!r} is not a state of {reads!r}", span,
                               did_you_mean(u, states[reads]))
        if s not in own:
            raise SpecError.at("E162", f"sensor map of {p.name!r}: {s!r} is not a state of {p.name!r}", span,
                               did_you_mean(s, own))
    target = []
    for u in states[reads]:
        s = spec["map"][u][0] if u in spec["map"] else u
        if s not in own:
            raise SpecError.at("E162", f"sensor {p.name!r} has no state {s!r} to report {reads}={u!r}",
                               spec["span"], "add a 'map:' entry or the state")
        target.append(own.index(s))
    health_states: tuple[str, ...] = (None,)  # type: ignore[assignment]
    behaviours: list = [None]
    if spec["health"] is not None:
        hname = spec["health"].name
        health_states = states[hname]
        faulty = spec["faulty"]
        for k, (_, kspan, _) in faulty.items():
            if k != "default" and k not in health_states[1:]:
                raise SpecError.at("E162", f"faulty behaviour for {k!r}: not a faulty state of {hname!r} "
                                   f"(its first state {health_states[0]!r} is the healthy one)", kspan,
                                   did_you_mean(k, health_states[1:]))
        fallback = faulty.get("default", (None, None, None))
        behaviours = [None] + [faulty.get(h, fallback) for h in health_states[1:]]
        for b in behaviours[1:]:
            if b[0] is not None and b[0] not in own:
                raise SpecError.at("E162", f"sensor {p.name!r} cannot be stuck at {b[0]!r}: not one of its states",
                                   b[2], did_you_mean(b[0], own))
    n = len(own)
    eps = spec["noise"]
    rows, spans = [], []
    for t in target:
        for i, _h in enumerate(health_states):
            if i == 0:
                if n == 1:
                    row = (Fraction(1),)
                else:
                    row = tuple(1 - eps if j == t else eps / (n - 1) for j in range(n))
            elif behaviours[i][0] is None:
                row = tuple(Fraction(1, n) for _ in range(n))
            else:
                stuck = own.index(behaviours[i][0])
                row = tuple(Fraction(int(j == stuck)) for j in range(n))
            rows.append(row)
            spans.append(spec["span"])
    return rows, spans
