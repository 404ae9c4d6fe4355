"""Flight rules: the condition language against Python's own boolean evaluation, and the rule's
BEHAVIOR node and clamped joint against brute-force enumeration."""
from __future__ import annotations

import itertools
import textwrap
from fractions import Fraction as F

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.grammar import conditions as C
from iswhm_dsl.model import Kind

VARS = {"A": ["on", "off"], "b.c[1]": ["x", "y", "z"], "D": ["0", "1"]}


# ---- the condition language ------------------------------------------------------------------------
@st.composite
def exprs(draw, depth=3):
    """(condition text, equivalent Python expression over the dict `v`)."""
    if depth == 0 or draw(st.booleans()):
        var = draw(st.sampled_from(sorted(VARS)))
        state = draw(st.sampled_from(VARS[var]))
        op = draw(st.sampled_from(["==", "!="]))
        shown = draw(st.sampled_from([state, f'"{state}"', f"'{state}'"]))
        return f"{var} {op} {shown}", f"(v[{var!r}] {op} {state!r})"
    kind = draw(st.sampled_from(["and", "or", "not", "paren"]))
    if kind == "not":
        t, p = draw(exprs(depth - 1))
        return f"not ({t})", f"(not ({p}))"
    if kind == "paren":
        t, p = draw(exprs(depth - 1))
        return f"({t})", f"({p})"
    (t1, p1), (t2, p2) = draw(exprs(depth - 1)), draw(exprs(depth - 1))
    return f"{t1} {kind} {t2}", f"{p1} {kind} {p2}"   # same precedence rules as Python


@settings(max_examples=150, deadline=None, derandomize=True)
@given(exprs())
def test_conditions_evaluate_like_python(pair):
    text, py = pair
    cond = C.parse_condition(text)
    for states in itertools.product(*VARS.values()):
        v = dict(zip(VARS, states))
        assert C.evaluate(cond, v) == eval(py, {}, {"v": v})  # noqa: S307 - oracle on generated text
        # the canonical text parses back to an equivalent condition
        assert C.evaluate(C.parse_condition(C.to_text(cond)), v) == C.evaluate(cond, v)


def test_precedence_not_and_or():
    cond = C.parse_condition("A == on or A == off and not D == 1")
    assert isinstance(cond, C.Or) and isinstance(cond.operands[1], C.And)
    assert isinstance(cond.operands[1].operands[1], C.Not)


def test_variables_in_order_of_first_appearance():
    cond = C.parse_condition("(D == 1 or A == on) and not (b.c[1] == x or D != 0)")
    assert C.variables(cond) == ["D", "A", "b.c[1]"]


@pytest.mark.parametrize("text,col", [
    ("A ==", 5), ("A == on and", 12), ("(A == on", 9), ("A on", 3), ("== on", 1), ("A == on)", 8),
    ("A = on", 3), ("A == on && D == 1", 9), ("", 1),
])
def test_syntax_errors_point_into_the_condition(text, col):
    from iswhm_dsl.errors import Span

    with pytest.raises(IswhmError) as info:
        C.parse_condition(text, Span("r.yaml", 3, 11))
    assert info.value.code == "E170"
    assert info.value.span.line == 3
    assert info.value.span.col == 11 + col - 1


def test_nesting_is_bounded():
    with pytest.raises(IswhmError) as info:
        C.parse_condition("(" * 1000 + "A == on" + ")" * 1000)
    assert info.value.code == "E170"
    with pytest.raises(IswhmError):
        C.parse_condition("not " * 1000 + "A == on")
    C.parse_condition("(" * 30 + "A == on" + ")" * 30)


# ---- rules as BEHAVIOR nodes ---------------------------------------------------------------------
RULED = """
    variables:
      Touch: {kind: SENSOR, states: [pressed, free], prior: [0.1, 0.9]}
      Sonar: {kind: SENSOR, states: [near, mid, far], prior: [0.2, 0.3, 0.5]}
      Motor: {kind: STATUS, states: [on, off], prior: [0.6, 0.4]}
    rules:
      touch_means_near:
        description: "a touch means the obstacle is near"
        if: "Touch == pressed and Motor == on"
        then: "Sonar == near or Sonar == mid"
        weight: 0.9
      hard:
        then: "not (Motor == off and Touch == pressed)"
"""


def _joint(model, clamp: bool):
    """Brute-force joint over all variables; with ``clamp``, rule nodes are fixed to ``holds``."""
    names = model.names
    out = {}
    for config in itertools.product(*(model[n].states for n in names)):
        a = dict(zip(names, config))
        if clamp and any(a[v.name] != v.clamp for v in model if v.clamp):
            continue
        p = F(1)
        for v in model:
            row = 0
            for par in v.parents:
                row = row * model[par].card + model[par].state_index(a[par])
            p *= v.cpt[row][v.state_index(a[v.name])]
        out[config] = p
    return out


def test_rule_node_matches_the_contract():
    m = loader.parse(textwrap.dedent(RULED), "r.yaml")
    r = m["rule.touch_means_near"]
    assert r.kind is Kind.BEHAVIOR and r.states == ("holds", "violated") and r.clamp == "holds"
    assert r.parents == ("Touch", "Motor", "Sonar") and not r.deterministic
    w = F(9, 10)
    expect = []
    for touch, motor, sonar in itertools.product(["pressed", "free"], ["on", "off"], ["near", "mid", "far"]):
        ok = not (touch == "pressed" and motor == "on") or sonar in ("near", "mid")
        expect.append((F(1), F(0)) if ok else (1 - w, w))
    assert r.cpt == tuple(expect)
    assert r.attrs["rule"] == {"if": "Touch == pressed and Motor == on", "then": "Sonar == near or Sonar == mid",
                               "weight": w}
    h = m["rule.hard"]
    assert h.deterministic and h.parents == ("Motor", "Touch") and h.attrs["rule"]["if"] is None


def test_clamping_holds_scales_the_joint_by_the_rule():
    m = loader.parse(textwrap.dedent(RULED), "r.yaml")
    plain = [v for v in m if v.kind is not Kind.BEHAVIOR]
    from iswhm_dsl.model import Model

    base = _joint(Model(tuple(plain)), clamp=False)
    clamped = _joint(m, clamp=True)
    w = F(9, 10)
    names = [v.name for v in plain]
    for config, p in base.items():
        a = dict(zip(names, config))
        soft_ok = not (a["Touch"] == "pressed" and a["Motor"] == "on") or a["Sonar"] in ("near", "mid")
        hard_ok = not (a["Motor"] == "off" and a["Touch"] == "pressed")
        factor = (F(1) if soft_ok else 1 - w) * (F(1) if hard_ok else F(0))
        assert clamped[config + ("holds", "holds")] == p * factor
    # the hard rule removes every configuration that violates it
    assert all(p == 0 for c, p in clamped.items() if c[2] == "off" and c[0] == "pressed")


def test_rules_inside_modules_are_namespaced_and_resolve_ports():
    m = loader.parse(textwrap.dedent("""
        modules:
          wheel:
            ports: [cmd]
            variables:
              spd: {states: [fast, slow], parents: [cmd], cpt: {go: [0.9, 0.1], halt: [0.1, 0.9]}}
            rules:
              moves: {if: cmd == go, then: spd == fast, weight: 0.5}
        variables:
          Cmd: {states: [go, halt], prior: [0.5, 0.5]}
        instances:
          w: {module: wheel, ports: {cmd: Cmd}, count: 2}
        rules:
          same: {if: "w[0].spd == fast", then: "'w[1].spd' == fast"}
    """).replace("'w[1].spd'", "w[1].spd"), "m.yaml")
    assert m.names == ["Cmd", "w[0].spd", "w[0].rule.moves", "w[1].spd", "w[1].rule.moves", "rule.same"]
    r = m["w[1].rule.moves"]
    assert r.parents == ("Cmd", "w[1].spd") and r.instance == "w[1]"
    assert r.cpt == ((1, 0), (F(1, 2), F(1, 2)), (1, 0), (1, 0))
    assert r.attrs["rule"]["if"] == "Cmd == go" and r.attrs["rule"]["then"] == "w[1].spd == fast"
    assert m["rule.same"].parents == ("w[0].spd", "w[1].spd") and m["rule.same"].instance is None


def test_weight_boundaries():
    base = "variables:\n  A: {states: [a, b], prior: [0.5, 0.5]}\nrules:\n  r: {then: A == a, weight: W}\n"
    assert loader.parse(base.replace("W", "1"), "w.yaml")["rule.r"].deterministic
    assert loader.parse(base.replace("W", "1e-9"), "w.yaml")["rule.r"].cpt[1] == (1 - F(1, 10**9), F(1, 10**9))
    for bad in ("0", "1.5", "-1", "1.0000001"):
        with pytest.raises(IswhmError) as info:
            loader.parse(base.replace("W", bad), "w.yaml")
        assert info.value.code == "E172" and info.value.span.line == 4


_MODEL_VARS = {"A": ["on", "off"], "acc[1].h": ["x", "y", "z"], "D": ["0", "1"]}
_MODEL_TEXT = ('variables:\n  A: {states: [on, off], prior: [0.5, 0.5]}\n'
               '  acc[1].h: {states: [x, y, z], prior: [0.25, 0.25, 0.5]}\n'
               '  D: {states: ["0", "1"], prior: [0.5, 0.5]}\n')


@settings(max_examples=60, deadline=None, derandomize=True)
@given(exprs(), st.one_of(st.none(), exprs()), st.sampled_from(["1", "0.5", "1/3", "0.001"]))
def test_random_rules_tabulate_like_python(then_pair, if_pair, weight):
    """Oracle: the rule CPT row of every parent configuration from Python's own evaluation."""
    def on_model(pair):  # the generator's `b.c[1]` is this model's `acc[1].h` (same states)
        text, py = pair
        return text.replace("b.c[1]", "acc[1].h"), py.replace("b.c[1]", "acc[1].h")

    then_text, then_py = on_model(then_pair)
    rule = "rules:\n  r:\n    then: " + _quote(then_text) + f"\n    weight: {weight}\n"
    if if_pair is not None:
        if_text, if_py = on_model(if_pair)
        rule += "    if: " + _quote(if_text) + "\n"
    m = loader.parse(_MODEL_TEXT + rule, "p.yaml")
    r = m["rule.r"]
    mentioned = ([] if if_pair is None else C.variables(C.parse_condition(if_text))) + \
        C.variables(C.parse_condition(then_text))
    assert list(r.parents) == list(dict.fromkeys(mentioned))
    w = F(weight)
    expect = []
    for config in itertools.product(*(_MODEL_VARS[p] for p in r.parents)):
        v = dict(zip(r.parents, config))
        holds = (if_pair is not None and not eval(if_py, {}, {"v": v})) or eval(then_py, {}, {"v": v})  # noqa: S307
        expect.append((F(1), F(0)) if holds else (1 - w, w))
    assert r.cpt == tuple(expect)
    assert r.deterministic == (w == 1)


def _quote(text: str) -> str:
    """A YAML double-quoted scalar holding ``text``."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
