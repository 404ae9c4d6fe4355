"""The .iswhm front-end: every construct against the YAML front-end's tree and Model (the oracle),
spans, syntax errors (E110 with line and column), and a byte-mutation fuzz."""
from __future__ import annotations

import random
import textwrap
from fractions import Fraction
from pathlib import Path

import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError, SpecError
from iswhm_dsl.grammar import iswhm_grammar, lark_spec, yaml_spec
from iswhm_dsl.grammar.document import DMap, DNode, DScalar, DSeq

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"


def plain(node: DNode):
    """A document tree without spans: mappings, lists and (text, quoted) pairs."""
    if isinstance(node, DMap):
        return {k: plain(v) for k, v in node.items.items()}
    if isinstance(node, DSeq):
        return [plain(v) for v in node.items]
    assert isinstance(node, DScalar)
    return (node.text, node.quoted)


def unquoted(node: DNode):
    """Like :func:`plain`, but scalars as bare text (for names whose quoting differs by syntax)."""
    if isinstance(node, DMap):
        return {k: unquoted(v) for k, v in node.items.items()}
    if isinstance(node, DSeq):
        return [unquoted(v) for v in node.items]
    return node.text


def doc(text: str, path: str = "t.iswhm"):
    return lark_spec.parse_doc(textwrap.dedent(text), path)


def ydoc(text: str, path: str = "t.yaml"):
    return yaml_spec.parse_doc(textwrap.dedent(text), path)


# ---- paired texts: each .iswhm construct next to the YAML it means ------------------------------
PAIRS = {
    "header": ("""
        iswhm 1
        model filesystem   # a comment
        // another comment
        description "a \\"small\\" model"
        tolerance 1e-9
        """, """
        iswhm: 1
        model: filesystem
        description: "a \\"small\\" model"
        tolerance: 1e-9
        """),
    "prior_and_keyed_cpt": ("""
        variable FS : STATUS { ok, full, error } prior [0.9, 0.05, 0.05]
        variable SE : SENSOR { er, ok } given FS {
            ok    : 0.01 0.99
            full  : [0.2, 0.8]
            error : 9/10 1/10
        }
        """, """
        variables:
          FS: {kind: STATUS, states: [ok, full, error], prior: [0.9, 0.05, 0.05]}
          SE:
            kind: SENSOR
            states: [er, ok]
            parents: [FS]
            cpt:
              ok: [0.01, 0.99]
              full: [0.2, 0.8]
              error: [9/10, 1/10]
        """),
    "wildcards_default_and_annotations": ("""
        variable A { on, off } prior 0.5 0.5
        variable B { x, y } prior [0.5, 0.5]
        variable C : behavior { holds, violated } given A, B
            description "two parents"
            instance rover.L_motor
            clamp holds
            deterministic
            cpt {
                on, *  : 1 0
                off, y : 0 1
                default: 1 0
            }
        """, """
        variables:
          A: {states: [on, off], prior: [0.5, 0.5]}
          B: {states: [x, y], prior: [0.5, 0.5]}
          C:
            kind: behavior
            states: [holds, violated]
            parents: [A, B]
            description: "two parents"
            instance: rover.L_motor
            clamp: holds
            deterministic: true
            cpt:
              "on, *": [1, 0]
              "off, y": [0, 1]
              default: [1, 0]
        """),
    "plain_rows_and_function": ("""
        variable A { on, off } prior [0.5, 0.5]
        variable B { go, stop } given A cpt [
            [0.9, 0.1]
            [0.2, 0.8],
        ]
        variable M : STATUS { moving, stopped } given A, B function {
            on, go  : moving
            default : stopped
        }
        """, """
        variables:
          A: {states: [on, off], prior: [0.5, 0.5]}
          B: {states: [go, stop], parents: [A], cpt: [[0.9, 0.1], [0.2, 0.8]]}
          M:
            kind: STATUS
            states: [moving, stopped]
            parents: [A, B]
            function: {"on, go": moving, default: stopped}
        """),
    "sensor_template": ("""
        variable U { ok, full } prior [0.9, 0.1]
        variable H : HEALTH { good, bad, worse } prior [0.9, 0.05, 0.05]
        variable S : SENSOR { hi, lo }
            sensor reads U health H noise 0.02
                   map { ok: lo, full: hi }
                   faulty { bad: stuck hi, default: uniform }
        variable T : SENSOR sensor reads U
        """, """
        variables:
          U: {states: [ok, full], prior: [0.9, 0.1]}
          H: {kind: HEALTH, states: [good, bad, worse], prior: [0.9, 0.05, 0.05]}
          S:
            kind: SENSOR
            states: [hi, lo]
            sensor:
              reads: U
              health: H
              noise: 0.02
              map: {ok: lo, full: hi}
              faulty: {bad: stuck hi, default: uniform}
          T: {kind: SENSOR, sensor: {reads: U}}
        """),
    "odd_names_quoted": ("""
        variable "3V-rail" { "a/b", "two-words", "12", "x,y", "default" } prior [0.2, 0.2, 0.2, 0.2, 0.2]
        variable "given" { "prior", "*" } given "3V-rail" cpt [[1, 0], [0, 1], [1/2, 1/2], [1, 0], [0, 1]]
        variable plain { prior, given } given "given" {
            "prior" : 1 0
            default : 0 1
        }
        """, """
        variables:
          3V-rail: {states: [a/b, two-words, "12", "x,y", "default"], prior: [0.2, 0.2, 0.2, 0.2, 0.2]}
          given: {states: [prior, "*"], parents: [3V-rail], cpt: [[1, 0], [0, 1], [1/2, 1/2], [1, 0], [0, 1]]}
          plain:
            states: [prior, given]
            parents: [given]
            cpt: {prior: [1, 0], default: [0, 1]}
        """),
    "modules_instances_rules": ("""
        model rover_part
        module tread(side, eps = 0.02, prior = [0.99, 0.01]) ports (cmd) {
            description "motor + tread of one side"
            variable health : HEALTH { ok, bad }
                description "health of the ${side} tread"
                prior ${prior}
            variable turning : STATUS { yes, no } given cmd, health function {
                fwd, ok : "yes"
                default : "no"
            }
            variable rotation : SENSOR sensor reads turning noise ${eps}
            rule turns weight 0.9 : if cmd == fwd then rotation == "yes"
        }
        module pair ports (cmd) {
            instance left = tread(side = left) ports (cmd = cmd)
            instance right description "the right one" = tread(side = right, eps = 0.05) ports (cmd = cmd)
            rule agree : left.rotation == "yes" or not (right.rotation == "yes")
        }
        variable Cmd : CMD { fwd, stop } prior [0.5, 0.5]
        instance drive = pair() ports (cmd = Cmd) count 2
        rule fwd_turns weight 0.8 description "a commanded drive turns" :
            if Cmd == fwd and drive[0].left.turning != "no" then drive[1].right.rotation == "yes"
        """, """
        model: rover_part
        modules:
          tread:
            description: "motor + tread of one side"
            params: {side: null, eps: 0.02, prior: [0.99, 0.01]}
            ports: [cmd]
            variables:
              health:
                kind: HEALTH
                states: [ok, bad]
                prior: ${prior}
                description: "health of the ${side} tread"
              turning:
                kind: STATUS
                states: ["yes", "no"]
                parents: [cmd, health]
                function: {"fwd, ok": "yes", default: "no"}
              rotation:
                kind: SENSOR
                sensor: {reads: turning, noise: "${eps}"}
            rules:
              turns: {weight: 0.9, if: "cmd == fwd", then: 'rotation == "yes"'}
          pair:
            ports: [cmd]
            instances:
              left: {module: tread, args: {side: left}, ports: {cmd: cmd}}
              right:
                description: "the right one"
                module: tread
                args: {side: right, eps: 0.05}
                ports: {cmd: cmd}
            rules:
              agree: {then: 'left.rotation == "yes" or not (right.rotation == "yes")'}
        variables:
          Cmd: {kind: CMD, states: [fwd, stop], prior: [0.5, 0.5]}
        instances:
          drive: {module: pair, ports: {cmd: Cmd}, count: 3}
        rules:
          fwd_turns:
            weight: 0.8
            description: "a commanded drive turns"
            if: 'Cmd == fwd and drive[0].left.turning != "no"'
            then: 'drive[1].right.rotation == "yes"'
        """.replace("count: 3", "count: 2")),
    "substitutions": ("""
        module m(p, table, rows, n = 2) ports (u) {
            variable a { x, y } given u cpt ${table}
            variable b { x, y } given u cpt [ ${rows}, [0.5, 0.5] ]
            variable c { x, y } given u { * : ${p} }
            variable d { x, y } given u { * : [${n}] }
            variable "e_${n}" { x, y } prior [${n}, 0]
        }
        """, """
        modules:
          m:
            params: {p: null, table: null, rows: null, n: 2}
            ports: [u]
            variables:
              a: {states: [x, y], parents: [u], cpt: "${table}"}
              b: {states: [x, y], parents: [u], cpt: ["${rows}", [0.5, 0.5]]}
              c: {states: [x, y], parents: [u], cpt: {"*": "${p}"}}
              d: {states: [x, y], parents: [u], cpt: {"*": ["${n}"]}}
              "e_${n}": {states: [x, y], prior: ["${n}", 0]}
        """),
    "whole_value_parameters": ("""
        module m(s, t, d = false, m = {x: y, y: x}, f = {bad: "stuck x"}) ports (u) {
            variable a states ${s} given u deterministic ${d} function { default : x }
            variable b : SENSOR states ${s} sensor ${t}
            variable c { x, y } given u deterministic false { default : 1 0 }
            variable h { ok, bad } prior [0.9, 0.1]
            variable e { x, y } sensor reads u health h map ${m} faulty ${f}
        }
        """, """
        modules:
          m:
            params: {s: null, t: null, d: false, m: {x: y, y: x}, f: {bad: stuck x}}
            ports: [u]
            variables:
              a: {states: "${s}", parents: [u], function: {default: x}, deterministic: "${d}"}
              b: {kind: SENSOR, states: "${s}", sensor: "${t}"}
              c: {states: [x, y], parents: [u], deterministic: false, cpt: {default: [1, 0]}}
              h: {states: [ok, bad], prior: [0.9, 0.1]}
              e: {states: [x, y], sensor: {reads: u, health: h, map: "${m}", faulty: "${f}"}}
        """),
    "imports": ("""
        import "lib/sensor_lib.yaml" as lib
        import "../other/x.iswhm" as other
        """, """
        import:
          lib: "lib/sensor_lib.yaml"
          other: "../other/x.iswhm"
        """),
}

# The YAML side quotes a few scalars that are bare words in .iswhm (or the reverse); compare those
# pairs by text only.
TEXT_ONLY = {"odd_names_quoted", "modules_instances_rules", "substitutions", "sensor_template",
             "whole_value_parameters"}


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_iswhm_tree_equals_yaml_tree(name):
    iswhm_text, yaml_text = PAIRS[name]
    ours, theirs = doc(iswhm_text), ydoc(yaml_text)
    if name in TEXT_ONLY:
        assert unquoted(ours) == unquoted(theirs)
    else:
        assert plain(ours) == plain(theirs)


MODEL_PAIRS = ["prior_and_keyed_cpt", "wildcards_default_and_annotations", "plain_rows_and_function",
               "sensor_template", "odd_names_quoted", "modules_instances_rules"]


@pytest.mark.parametrize("name", MODEL_PAIRS)
def test_iswhm_model_equals_yaml_model(name):
    iswhm_text, yaml_text = PAIRS[name]
    ours = loader.parse(textwrap.dedent(iswhm_text), "t.iswhm")
    theirs = loader.parse(textwrap.dedent(yaml_text), "t.yaml")
    assert ours == theirs
    assert len(ours) > 0
    assert [v.description for v in ours] == [v.description for v in theirs]
    assert [v.attrs.get("rule") for v in ours] == [v.attrs.get("rule") for v in theirs]


def test_whole_value_parameters_expand():
    text = textwrap.dedent(PAIRS["whole_value_parameters"][0]) + textwrap.dedent("""
        variable U { x, y } prior [0.5, 0.5]
        instance i = m(s = [x, y], t = {reads: u, noise: 0.1}) ports (u = U)
        """)
    m = loader.parse(text, "w.iswhm")
    assert m["i.a"].states == ("x", "y") and not m["i.a"].deterministic
    assert m["i.b"].parents == ("U",) and m["i.b"].cpt[0] == (Fraction(9, 10), Fraction(1, 10))
    assert not m["i.c"].deterministic
    # rows (U, h): (x, ok) (x, bad) (y, ok) (y, bad); x is reported as y, y as x, a bad sensor sticks at x
    assert m["i.e"].cpt == ((0, 1), (1, 0), (1, 0), (1, 0))


def test_modules_expand_as_the_contract_says():
    m = loader.parse(textwrap.dedent(PAIRS["modules_instances_rules"][0]), "t.iswhm")
    names = m.names
    assert "drive[0].left.health" in names and "drive[1].right.rotation" in names
    assert m["drive[1].right.health"].instance == "drive[1].right"
    assert m["drive[0].left.health"].description == "health of the left tread"
    assert m["drive[0].right.rotation"].parents == ("drive[0].right.turning",)
    rule = m["rule.fwd_turns"]
    assert rule.parents == ("Cmd", "drive[0].left.turning", "drive[1].right.rotation")
    assert rule.clamp == "holds" and not rule.deterministic
    assert m["drive[0].rule.agree"].deterministic


def test_shipped_filesystem_iswhm_equals_yaml():
    iswhm_path, yaml_path = SPECS / "examples" / "filesystem.iswhm", SPECS / "examples" / "filesystem.yaml"
    ours = lark_spec.parse_doc(iswhm_path.read_text(), str(iswhm_path))
    theirs = yaml_spec.parse_doc(yaml_path.read_text(), str(yaml_path))
    assert plain(ours) == plain(theirs)
    m1 = loader.parse(iswhm_path.read_text(), str(iswhm_path))
    m2 = loader.parse(yaml_path.read_text(), str(yaml_path))
    assert m1 == m2 and m1.name == m2.name == "filesystem"
    assert [v.description for v in m1] == [v.description for v in m2]
    assert m1["SF"].states == ("he", "le", "e") and m1["SE"].parents == ("FS",)


# ---- imports across the two syntaxes ------------------------------------------------------------
LIB_YAML = """\
modules:
  probe:
    params: {eps: 0.1}
    ports: [watched]
    variables:
      health: {kind: HEALTH, states: [ok, bad], prior: [0.95, 0.05]}
      reading:
        kind: SENSOR
        sensor: {reads: watched, health: health, noise: "${eps}", faulty: {bad: uniform}}
"""
LIB_ISWHM = """\
module probe(eps = 0.1) ports (watched) {
    variable health : HEALTH { ok, bad } prior [0.95, 0.05]
    variable reading : SENSOR sensor reads watched health health noise ${eps} faulty { bad: uniform }
}
"""
MAIN_ISWHM = """\
model probes
import "{lib}" as lib
variable U : STATUS { up, down } prior [0.8, 0.2]
instance p = lib.probe(eps = 0.05) ports (watched = U) count 2
"""
MAIN_YAML = """\
model: probes
import: {lib: "{lib}"}
variables:
  U: {kind: STATUS, states: [up, down], prior: [0.8, 0.2]}
instances:
  p: {module: lib.probe, args: {eps: 0.05}, ports: {watched: U}, count: 2}
"""


def test_imports_work_across_syntaxes(tmp_path):
    (tmp_path / "libs").mkdir()
    (tmp_path / "libs" / "probe.yaml").write_text(LIB_YAML)
    (tmp_path / "libs" / "probe.iswhm").write_text(LIB_ISWHM)
    models = {}
    for main_ext, main in ((".iswhm", MAIN_ISWHM), (".yaml", MAIN_YAML)):
        for lib_ext in (".yaml", ".iswhm"):
            path = tmp_path / f"main_{lib_ext[1:]}{main_ext}"
            text = main.replace("{lib}", f"libs/probe{lib_ext}")
            path.write_text(text)
            models[(main_ext, lib_ext)] = loader.parse(text, str(path))
    first = models[(".yaml", ".yaml")]
    assert len(first) == 5 and first["p[1].reading"].parents == ("U", "p[1].health")
    for key, m in models.items():
        assert m == first, key


# ---- spans ---------------------------------------------------------------------------------------
def test_spans_point_at_the_source():
    text = "model m\nvariable FS : STATUS { ok, full }\n    prior [0.5,\n 0.5]\n"
    d = lark_spec.parse_doc(text, "spans.iswhm")
    fs = d.items["variables"].items["FS"]
    assert d.items["variables"].key_span("FS").line == 2 and d.items["variables"].key_span("FS").col == 10
    prior = fs.items["prior"]
    assert (prior.span.line, prior.span.col, prior.span.end_line) == (3, 11, 4)
    second = prior.items[1]
    assert (second.span.path, second.span.line, second.span.col) == ("spans.iswhm", 4, 2)
    assert fs.items["states"].items[1].span.col == 28


def _scalars(node: DNode):
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, DScalar):
            yield n
        else:
            stack.extend(n.items.values() if isinstance(n, DMap) else n.items)


def test_every_scalar_span_starts_at_its_token():
    for source in (SPECS / "rover" / "rover.yaml", SPECS / "examples" / "modules_demo.yaml"):
        text = lark_spec.write(loader.load(source))
        lines = text.split("\n")
        seen = 0
        for scalar in _scalars(lark_spec.parse_doc(text, "w.iswhm")):
            if scalar.text == "true" and not scalar.quoted:
                continue  # `deterministic` alone: the span is the keyword
            at = lines[scalar.span.line - 1][scalar.span.col - 1:]
            assert at.startswith('"' if scalar.quoted else scalar.text), (scalar, at)
            seen += 1
        assert seen > 100


def test_cpt_key_span_is_reported_by_the_elaborator():
    text = "variable A { on, off } prior [0.5, 0.5]\nvariable B { x } given A {\n  on : 1\n  of : 1\n}\n"
    with pytest.raises(SpecError) as info:
        loader.parse(text, "k.iswhm")
    assert info.value.code == "E159"
    assert (info.value.span.line, info.value.span.col) == (4, 3)


def test_grammar_has_no_lalr_conflicts():
    """lark resolves shift/reduce conflicts silently (as shift) and only logs them in debug mode."""
    import io
    import logging

    from lark import Lark, logger

    buf, old_level = io.StringIO(), logger.level
    handler = logging.StreamHandler(buf)
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)
    try:
        Lark(iswhm_grammar.GRAMMAR_PATH.read_text(encoding="utf-8"), parser="lalr", debug=True)
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old_level)
    assert "conflict" not in buf.getvalue().lower()
    assert "unused" not in buf.getvalue().lower()


def test_keywords_are_names_where_a_name_is_expected():
    d = doc("variable variable : kind { prior, given, cpt, rule } prior [0.25, 0.25, 0.25, 0.25]\n")
    var = d.items["variables"].items["variable"]
    assert unquoted(var) == {"kind": "kind", "states": ["prior", "given", "cpt", "rule"],
                             "prior": ["0.25", "0.25", "0.25", "0.25"]}


def test_string_escapes():
    d = doc(r'description "q\" b\\ n\n t\t u\u00e9 U\U0001F600 x\x41 s\/"')
    assert d.items["description"].text == 'q" b\\ n\n t\t u\u00e9 U\U0001F600 xA s/'


def test_rows_hold_numbers_only():
    d = doc('variable A { x, y } prior [1/2, 0.5e0]')
    row = d.items["variables"].items["A"].items["prior"]
    assert [(s.text, s.quoted) for s in row] == [("1/2", False), ("0.5e0", False)]
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc('variable A { x, y } prior ["0.5", 0.5]', "q.iswhm")
    assert info.value.code == "E110" and "a number" in str(info.value)


def test_conditions_become_condition_text():
    d = doc(r"""
        rule r : if not (A == "x y" or B != q) and C == "say \"hi\"" then D == on
        rule s : "A == x"
        """)
    rules = d.items["rules"]
    assert rules.items["r"].items["if"].text == """not (A == "x y" or B != q) and C == 'say "hi"'"""
    assert rules.items["r"].items["then"].text == "D == on"
    assert rules.items["s"].items["then"].text == "A == x" and "if" not in rules.items["s"]


def test_condition_errors_point_into_the_iswhm_source():
    text = "variable A { on, off } prior [0.5, 0.5]\nrule r weight 0.5 : if A ==  on then   Qq == x\n"
    with pytest.raises(SpecError) as info:
        loader.parse(text, "c.iswhm")
    assert info.value.code == "E171" and (info.value.span.line, info.value.span.col) == (2, 40)
    multi = "variable A { on, off } prior [0.5, 0.5]\nrule r : A == on or  # why\n  A == of\n"
    with pytest.raises(SpecError) as info:
        loader.parse(multi, "c.iswhm")
    assert info.value.code == "E171" and info.value.span.line == 2


def test_rule_semantics_from_bare_conditions():
    m = loader.parse(textwrap.dedent("""
        variable A { "x/y", z } prior [0.5, 0.5]
        variable B { on, off } prior [0.5, 0.5]
        rule r weight 0.75 : if not (A == "x/y") then B == on
        """), "r.iswhm")
    rule = m["rule.r"]
    assert rule.parents == ("A", "B") and rule.states == ("holds", "violated")
    # rows in product order: (x/y, on) (x/y, off) (z, on) (z, off); only (z, off) violates
    assert [r[0] for r in rule.cpt] == [1, 1, 1, 0.25]


# ---- syntax errors: E110 with line and column ---------------------------------------------------
ERRORS = [
    # (text, line, col, words the message must contain)
    ("variable X { a, b", 1, 18, ["end of file"]),
    ("variable A { a } prior [1]\nvariable X { a } given A {\n  a : 1\n", 3, 8, ["end of file", "'}'"]),
    ("module m {\n  variable x { a } prior [1]\n\n  \n", 2, 29, ["end of file"]),
    ("variable X { a } prior [0.5 @ 0.5]", 1, 29, ["'@'"]),
    ('variable X { "a, b }\n', 1, 14, ["not closed"]),
    ("variable X { a, b }\nvariable Y { c } prior [1]\n", 2, 1, ["'variable'"]),
    ("variable X { 3V } prior [1]", 1, 14, ["character"]),
    ('variable X { a } prior "1"', 1, 24, ["string"]),
    ("rule r : if A == x", 1, 19, ["end of file", "'then'"]),
    ("instance a m()", 1, 12, ["name 'm'", "'='"]),
    ("model", 1, 6, ["end of file", "a name"]),
    ("variable A { a, b } given B {\n  a : 0.5, 0.5\n}", 2, 10, ["','"]),
    ("variable A { a } prior [1] description \"late\"", 1, 28, ["'description'"]),
]


@pytest.mark.parametrize("text,line,col,words", ERRORS)
def test_syntax_errors_are_e110_with_position(text, line, col, words):
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc(text, "bad.iswhm")
    err = info.value
    assert err.code == "E110"
    assert (err.span.path, err.span.line, err.span.col) == ("bad.iswhm", line, col)
    for w in words:
        assert w in err.diagnostics[0].message
    assert "^" in err.diagnostics[0].message  # the caret context
    assert str(err).startswith(f"bad.iswhm:{line}:{col}: error[E110]")


def test_misplaced_annotation_gets_a_hint():
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc('variable A { a } prior [1]\n    description "late"\n', "h.iswhm")
    assert info.value.code == "E110" and "before its prior/cpt/function/sensor" in info.value.diagnostics[0].hint
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc('variable A { a } prior [1]\ntolerance 0.001\n', "h.iswhm")
    assert info.value.span.line == 2 and "header statements" in info.value.diagnostics[0].hint


def test_misplaced_instance_annotation_gets_a_hint():
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc("variable A { a } prior [1]\n    instance L_motor\nvariable B { b } prior [1]\n", "h.iswhm")
    assert info.value.code == "E110" and info.value.span.line == 3
    assert "instance NAME = MODULE" in info.value.diagnostics[0].hint


def test_bad_escape_is_e111():
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc('description "a \\q b"', "e.iswhm")
    assert info.value.code == "E111" and info.value.span.col == 13


def test_deep_nesting_is_e112_not_a_recursion_error():
    text = "instance i = m(x = " + "[" * 5000 + "]" * 5000 + ")"
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc(text, "deep.iswhm")
    assert info.value.code == "E112"
    cond = "rule r : " + "(" * 3000 + "A == x" + ")" * 3000
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc(cond, "deep.iswhm")
    assert info.value.code == "E112"


def test_condition_state_with_both_quotes_is_e113():
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc('rule r : A == "it\'s \\"x\\""', "c.iswhm")
    assert info.value.code == "E113"


def test_duplicates_are_e105_with_the_first_place():
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc("variable A { a } prior [1]\n\nvariable A { b } prior [1]\n", "d.iswhm")
    assert info.value.code == "E105" and info.value.span.line == 3 and "line 1" in str(info.value)
    with pytest.raises(SpecError) as info:
        lark_spec.parse_doc("variable A { a } prior [1]\nvariable B { a } given A { a : 1\n a : 1 }", "d.iswhm")
    assert info.value.code == "E105" and info.value.span.line == 3


def test_empty_text_is_an_empty_document_and_elaboration_reports_it():
    assert lark_spec.parse_doc("  # nothing\n", "e.iswhm").items == {}
    with pytest.raises(SpecError) as info:
        loader.parse("", "e.iswhm")
    assert info.value.code == "E104"


# ---- fuzz: mutated text only ever raises IswhmError -------------------------------------------
_INTERESTING = b'{}[]():,="#*/\\$\n 0.5x-+_'


def _mutate(data: bytes, rng: random.Random) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(4)
        pos = rng.randrange(len(buf) + 1)
        if op == 0 and buf:
            del buf[min(pos, len(buf) - 1)]
        elif op == 1:
            buf.insert(pos, rng.choice(_INTERESTING))
        elif op == 2 and buf:
            buf[min(pos, len(buf) - 1)] = rng.randrange(256)
        else:  # duplicate or cut a slice
            end = min(len(buf), pos + rng.randint(1, 40))
            if rng.random() < 0.5:
                buf[pos:pos] = buf[pos:end]
            else:
                del buf[pos:end]
    return bytes(buf)


def test_byte_mutation_fuzz_only_raises_iswhm_errors(tmp_path):
    seeds = [(SPECS / "examples" / "filesystem.iswhm").read_bytes(),
             textwrap.dedent(PAIRS["modules_instances_rules"][0]).encode(),
             textwrap.dedent(PAIRS["sensor_template"][0]).encode(),
             textwrap.dedent(PAIRS["wildcards_default_and_annotations"][0]).encode()]
    rng = random.Random(20240611)
    path = str(tmp_path / "fuzz.iswhm")
    outcomes = {"model": 0, "error": 0}
    for i in range(1500):
        text = _mutate(seeds[i % len(seeds)], rng).decode("utf-8", errors="replace")
        try:
            loader.parse(text, path)
            outcomes["model"] += 1
        except IswhmError as exc:
            assert exc.code.startswith("E") and exc.diagnostics
            outcomes["error"] += 1
    assert outcomes["model"] > 0 and outcomes["error"] > 0


_SOUP = ["variable", "module", "instance", "rule", "given", "prior", "cpt", "function", "sensor", "reads",
         "health", "noise", "map", "faulty", "stuck", "uniform", "default", "ports", "count", "weight", "if",
         "then", "and", "or", "not", "description", "clamp", "deterministic", "import", "as", "model",
         "{", "}", "[", "]", "(", ")", ":", ",", "=", "==", "!=", "*", "A", "B", "x", "y", "0.5", "1/2",
         "1", "${p}", '"q"', "\n"]


def test_token_soup_fuzz_only_raises_iswhm_errors(tmp_path):
    rng = random.Random(7)
    path = str(tmp_path / "soup.iswhm")
    codes = set()
    for _ in range(1500):
        text = " ".join(rng.choice(_SOUP) for _ in range(rng.randint(1, 30))).replace("\\n", "\n")
        try:
            loader.parse(text, path)
        except IswhmError as exc:
            codes.add(exc.code)
    assert "E110" in codes  # the point: nothing but IswhmError ever escapes


# ---- the user documentation's examples are real ---------------------------------------------------
def _doc_blocks() -> list[tuple[str, str]]:
    """(language, text) of every fenced block of docs/spec-format-iswhm.md, in order."""
    blocks, lang, lines = [], None, []
    for line in (ROOT / "docs" / "spec-format-iswhm.md").read_text(encoding="utf-8").split("\n"):
        if line.startswith("```"):
            if lang is None:
                lang, lines = line[3:].strip(), []
            else:
                blocks.append((lang, "\n".join(lines)))
                lang = None
        elif lang is not None:
            lines.append(line)
    return blocks


def test_documentation_examples_parse_and_match_their_yaml():
    blocks = _doc_blocks()
    iswhm_blocks = [text for lang, text in blocks if lang == "iswhm"]
    assert len(iswhm_blocks) >= 6
    for text in iswhm_blocks:
        lark_spec.parse_doc(text, "doc.iswhm")
    pairs = 0
    for (lang_a, a), (lang_b, b) in zip(blocks, blocks[1:]):
        if (lang_a, lang_b) != ("iswhm", "yaml"):
            continue
        ours, theirs = lark_spec.parse_doc(a, "doc.iswhm"), yaml_spec.parse_doc(b, "doc.yaml")
        section = "modules" if "modules" in theirs else "variables"
        expected = theirs.items[section] if section in theirs else theirs
        assert unquoted(ours.items[section]) == unquoted(expected)
        pairs += 1
    assert pairs >= 4


def test_documentation_python_examples_run(monkeypatch):
    import doctest

    monkeypatch.chdir(ROOT)
    parser, runner = doctest.DocTestParser(), doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    examples = [text for lang, text in _doc_blocks() if lang == "python"]
    assert examples
    for i, text in enumerate(examples):
        runner.run(parser.get_doctest(text, {}, f"doc-example-{i}", "spec-format-iswhm.md", 0))
    result = runner.summarize(verbose=False)
    assert result.attempted >= 5 and result.failed == 0


def test_documented_modules_example_equals_the_yaml_spec():
    blocks = [text for lang, text in _doc_blocks() if lang == "iswhm"]
    library = next(b for b in blocks if "module checked_sensor" in b)
    main = next(b for b in blocks if "model modules_demo" in b)
    lib_yaml = SPECS / "examples" / "lib" / "sensor_lib.yaml"
    assert unquoted(lark_spec.parse_doc(library, "lib.iswhm")) == \
        unquoted(yaml_spec.parse_doc(lib_yaml.read_text(encoding="utf-8"), str(lib_yaml)))
    demo_yaml = SPECS / "examples" / "modules_demo.yaml"
    ours = loader.parse(main, str(SPECS / "examples" / "modules_demo.iswhm"))
    theirs = loader.parse(demo_yaml.read_text(encoding="utf-8"), str(demo_yaml))
    assert ours == theirs and len(ours) == 17
    assert [v.description for v in ours] == [v.description for v in theirs]
