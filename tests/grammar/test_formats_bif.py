"""BIF reader and writer: exact numbers, quirks of real files, metadata round trips, located errors, fuzz."""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError, SpecError
from iswhm_dsl.grammar.formats import bif
from iswhm_dsl.grammar.formats._common import number_or_none
from iswhm_dsl.model import Kind, Model, Variable
from oracles.fuzzing import mutants

HERE = Path(__file__).resolve().parents[1] / "fixtures" / "formats"
F = Fraction


def _parse(text: str, path: str = "t.bif") -> Model:
    return bif.parse(text, path).check()


def _error(text: str) -> SpecError:
    with pytest.raises(SpecError) as info:
        _parse(text)
    return info.value


SIMPLE = """network n {
}
variable A {
  type discrete [ 2 ] { a0, a1 };
}
variable B {
  type discrete [ 2 ] { b0, b1 };
}
probability ( A ) {
  table 0.3, 0.7;
}
probability ( B | A ) {
  (a0) 0.1, 0.9;
  (a1) 0.6, 0.4;
}
"""


@pytest.mark.parametrize("text, value", [
    ("0.1", F(1, 10)), ("1.0E-2", F(1, 100)), ("1e-5", F(1, 100000)), (".5", F(1, 2)), ("5.", F(5)),
    ("0.3333333", F(3333333, 10**7)), ("+2.5e+1", F(25)), ("-0.25", F(-1, 4)), ("1/3", F(1, 3)), ("0", F(0)),
    ("12E0", F(12)), ("0.000001", F(1, 10**6)),
])
def test_numbers_are_read_exactly_from_their_text(text, value):
    assert number_or_none(text) == value
    # and never through float: 0.1 as a float is not 1/10
    assert number_or_none("0.1") != Fraction(0.1)


@pytest.mark.parametrize("text", ["1e999999", "abc", "1..2", "1/0", "e5", "", "1e", "0x10", "\u0663"])
def test_non_numbers_and_absurd_exponents_are_refused(text):
    assert number_or_none(text) is None


def test_simple_network_structure_and_values():
    m = _parse(SIMPLE)
    assert m.name == "n"
    assert m.names == ["A", "B"]
    assert m["B"].parents == ("A",)
    assert m["A"].cpt == ((F(3, 10), F(7, 10)),)
    assert m["B"].cpt == ((F(1, 10), F(9, 10)), (F(3, 5), F(2, 5)))
    assert all(v.kind is None for v in m)  # foreign files carry no kinds
    assert m.warnings == ()


def test_spans_point_at_variables_and_rows():
    m = _parse(SIMPLE, "x.bif")
    assert (m["A"].span.line, m["A"].span.col) == (3, 10)
    assert [(s.line, s.col) for s in m["B"].row_spans] == [(13, 3), (14, 3)]
    assert m["A"].row_spans[0].line == 10


def test_quirks_fixture_quoted_names_slash_states_comments_and_default():
    m = loader.load(HERE / "quirks.bif")
    assert m.name == "Quirky Net"
    assert m.names == ["Dog_Problem", "Light", "hear"]
    assert m["Dog_Problem"].states == ("yes_please", "no")
    assert m["Light"].states == ("on/off", "1.0E-2", "<5")
    assert [w.code for w in m.warnings] == ["W330", "W330"]
    assert m["Dog_Problem"].cpt == ((F(1, 2), F(1, 2)),)
    assert m["Light"].cpt[1] == (F(1, 100), F(49, 100), F(1, 2))
    hear = dict(zip(m.parent_configs(m["hear"]), m["hear"].cpt))
    # explicit rows override the default whether they come before it or after it
    assert hear[("on/off", "no")] == (F(1, 4), F(3, 4))
    assert hear[("<5", "yes_please")] == (F(1, 10**5), F(99999, 10**5))
    others = [row for key, row in hear.items() if key not in {("on/off", "no"), ("<5", "yes_please")}]
    assert others == [(F(1, 2), F(1, 2))] * 4
    assert m["Light"].attrs["bif_properties"] == {"position": "(10, 20)"}


def test_explicit_rows_override_default_regardless_of_order():
    after = SIMPLE.replace("(a0) 0.1, 0.9;\n  (a1) 0.6, 0.4;", "default 0.5, 0.5;\n  (a1) 0.6, 0.4;")
    before = SIMPLE.replace("(a0) 0.1, 0.9;\n  (a1) 0.6, 0.4;", "(a1) 0.6, 0.4;\n  default 0.5, 0.5;")
    assert _parse(after)["B"].cpt == _parse(before)["B"].cpt == ((F(1, 2), F(1, 2)), (F(3, 5), F(2, 5)))


def test_table_with_parents_lists_the_child_slowest_like_pgmpy():
    from pgmpy.readwrite import BIFReader

    path = HERE / "table_parents.bif"
    ours = loader.load(path)["C"]
    cpd = BIFReader(str(path)).get_model().get_cpds("C")
    values = cpd.get_values()  # (child states, parent configurations with the first parent slowest)
    assert list(cpd.variables[1:]) == list(ours.parents)
    assert [[float(x) for x in row] for row in ours.cpt] == [list(col) for col in values.T]


def test_crlf_and_stray_carriage_returns_are_white_space():
    assert _parse(SIMPLE.replace("\n", "\r\n")) == _parse(SIMPLE)
    assert _parse(SIMPLE.replace(" {", "\r {")) == _parse(SIMPLE)


def test_comments_anywhere_and_separators_optional():
    text = SIMPLE.replace("{ a0, a1 }", "{ a0 /* first */ a1 // second\n }").replace("(a1) 0.6, 0.4;",
                                                                                  "(a1) 0.6 0.4; // no commas")
    text = text.replace("probability ( B | A )", "probability ( B A )")  # old form without '|'
    assert _parse(text) == _parse(SIMPLE)


JAVABAYES = """// Bayesian network in the BIF 0.15 dialect JavaBayes writes
network "Unknown" { //2 variables and 2 probability distributions
}
variable  "A" { //2 values
	type discrete[2] {  "yes"  "no" };
	property "position = (52, 73)" ;
	property "kind = HEALTH" ;
}
variable  "B" { //2 values
	type discrete[2] {  "yes"  "no" };
}
probability (  "A" ) { //1 variable(s) and 2 values
	table 0.3 0.7 ;
}
probability (  "B"  "A" ) { //2 variable(s) and 4 values
	table 0.1 0.6 0.9 0.4 ;
}
"""


def test_javabayes_dialect_quoted_properties_and_old_header():
    m = _parse(JAVABAYES)
    assert m.name == "Unknown" and m.names == ["A", "B"]
    assert m["A"].kind is Kind.HEALTH
    assert m["A"].attrs["bif_properties"] == {"position": "(52, 73)"}
    assert m["B"].parents == ("A",)
    assert m["B"].cpt == ((F(1, 10), F(9, 10)), (F(3, 5), F(2, 5)))  # child slowest in the table
    from pgmpy.readwrite import BIFReader

    cpd = BIFReader(string=JAVABAYES).get_model().get_cpds("B")  # the oracle for the table layout
    assert [[float(x) for x in row] for row in m["B"].cpt] == cpd.get_values().T.tolist()


def test_declared_cpts_beyond_the_size_limit_are_refused_before_allocation():
    parents = [f"P{i}" for i in range(23)]
    text = "network big {\n}\n" + "".join(
        f"variable {p} {{\n  type discrete [ 2 ] {{ a, b }};\n}}\n" for p in parents + ["X"])
    text += "".join(f"probability ( {p} ) {{\n  table 0.5, 0.5;\n}}\n" for p in parents)
    text += f"probability ( X | {', '.join(parents)} ) {{\n  default 0.5, 0.5;\n}}\n"
    err = _error(text)
    assert err.code == "E313" and "X" in str(err)


def test_rows_off_by_rounding_are_renormalised_exactly_with_a_warning():
    text = SIMPLE.replace("0.3, 0.7", "0.3333333, 0.6666666")
    m = _parse(text)
    assert [w.code for w in m.warnings] == ["W211"]
    assert m.warnings[0].span.line == 10
    assert sum(m["A"].cpt[0]) == 1
    assert m["A"].cpt[0] == (F(3333333, 9999999), F(6666666, 9999999))
    # written with the source decimals, so other tools can read it and we re-read the same rows
    assert "0.3333333, 0.6666666" in bif.write(m)
    assert _parse(bif.write(m)) == m


def test_rows_further_off_are_refused_at_their_line():
    err = _error(SIMPLE.replace("(a1) 0.6, 0.4;", "(a1) 0.6, 0.41;"))
    assert err.code == "E206"
    assert (err.span.path, err.span.line) == ("t.bif", 14)


def _kinds_model() -> Model:
    return Model((
        Variable("acc[2].health", ("ok", "bad"), (), ((F(99, 100), F(1, 100)),), kind=Kind.HEALTH,
                 instance="acc[2]", description='the "accelerometer"; axis 2\nsecond line'),
        Variable("Cmd", ("go", "stop"), (), ((F(1, 3), F(2, 3)),), kind=Kind.CMD),
        Variable("rule", ("fired", "quiet"), ("acc[2].health", "Cmd"),
                 ((F(1), F(0)), (F(0), F(1)), (F(1, 2), F(1, 2)), (F(1, 8), F(7, 8))),
                 kind=Kind.BEHAVIOR, clamp="quiet", deterministic=True),
        Variable("plain", ('a,b{c}"', "z"), (), ((F(1, 2), F(1, 2)),)),
    ), name="rover model")


def test_our_metadata_round_trip_through_property_lines():
    model = _kinds_model()
    text = bif.write(model)
    assert "property kind = HEALTH;" in text
    again = bif.parse(text, "k.bif")
    assert again == model  # names, kinds, instance, clamp, deterministic, states, parents, exact CPTs
    assert again.name == "rover model"
    assert [v.description for v in again] == [v.description for v in model]
    assert again["plain"].states == ('a,b{c}"', "z")  # quoted with escapes where the name needs it
    assert again.check() is again
    assert bif.write(again) == text  # deterministic


def test_loader_saves_and_loads_bif(tmp_path):
    model = _parse(SIMPLE)
    loader.save(model, tmp_path / "m.bif")
    assert loader.load(tmp_path / "m.bif") == model


@pytest.mark.parametrize("text, code, line", [
    (SIMPLE.replace("table 0.3, 0.7;", "table 0.3, 0.7"), "E301", 11),
    (SIMPLE.replace("variable B {", "variable B C {"), "E301", 6),
    (SIMPLE.replace("network n {\n}", "netwrk n {\n}"), "E301", 1),
    (SIMPLE + 'variable "unterminated {\n', "E301", 16),
    (SIMPLE + "/* never closed", "E301", 16),
    (SIMPLE.replace("probability ( B | A )", "probability ( B | Z )"), "E305", 12),
    (SIMPLE + "probability ( Q ) {\n table 1;\n}\n", "E305", 16),
    (SIMPLE.replace("(a1) 0.6, 0.4;", "(a1) 0.6, 0.3, 0.1;"), "E306", 14),
    (SIMPLE.replace("table 0.3, 0.7;", "table 1;"), "E306", 10),
    (SIMPLE.replace("[ 2 ] { a0, a1 }", "[ 3 ] { a0, a1 }"), "E306", 4),
    (SIMPLE.replace("(a1) 0.6, 0.4;", "(a1, a0) 0.6, 0.4;"), "E306", 14),
    (SIMPLE.replace("(a1) 0.6, 0.4;", "(a0) 0.6, 0.4;"), "E307", 14),
    (SIMPLE + "variable A {\n  type discrete [ 1 ] { x };\n}\n", "E307", 16),
    (SIMPLE + "probability ( A ) {\n  table 0.5, 0.5;\n}\n", "E307", 16),
    (SIMPLE.replace("table 0.3, 0.7;", "table 0.3, 0.7;\n  table 0.3, 0.7;"), "E307", 11),
    (SIMPLE.replace("(a1) 0.6, 0.4;", ""), "E308", 12),
    (SIMPLE + "variable Z {\n  type discrete [ 1 ] { x };\n}\n", "E308", 16),
    (SIMPLE.replace("(a1) 0.6, 0.4;", "(a2) 0.6, 0.4;"), "E309", 14),
    (SIMPLE.replace("0.6, 0.4", "0.6, zero"), "E310", 14),
    (SIMPLE.replace("0.6, 0.4", "0.6, 1e99999"), "E310", 14),
    (SIMPLE.replace("type discrete [ 2 ] { b0, b1 }", "type continuous"), "E311", 7),
    (SIMPLE.replace("{ b0, b1 };", "{ b0, b1 };\n  property kind = WIZARD;"), "E312", 8),
    (SIMPLE.replace("0.6, 0.4", "1.2, -0.2"), "E205", 14),
])
def test_errors_have_codes_and_locations(text, code, line):
    err = _error(text)
    assert err.code == code, str(err)
    assert err.span is not None and err.span.path == "t.bif"
    assert err.span.line == line, str(err)
    assert str(err).startswith(f"t.bif:{line}:")


def test_mutated_files_raise_only_iswhm_errors():
    seeds = [SIMPLE, (HERE / "quirks.bif").read_text(), bif.write(_kinds_model())]
    for k, text in enumerate(seeds):
        for mutant in mutants(text, seed=k, count=400):
            try:
                bif.parse(mutant, "fuzz.bif").check()
            except IswhmError:
                pass


def test_ratios_are_written_as_float_decimals_peers_read_with_the_exact_value_in_iswhm_exact():
    """The export contract: every cell is the shortest decimal of its float (what pgmpy and pyAgrum
    read), a cell whose decimal is not its exact value (1/3) is listed in ``iswhm_exact``, and iswhm
    reads its own file back exactly. ``decimal_digits`` still rounds to that many digits instead."""
    from pgmpy.readwrite import BIFReader

    model = _kinds_model()
    text = bif.write(model)
    assert "1/3, 2/3" not in text
    assert "table 0.3333333333333333, 0.6666666666666666;" in text  # repr(float(1/3)), not p/q
    assert 'property iswhm_exact = "0:0:1/3 0:1:2/3";' in text
    again = bif.parse(text, "e.bif").check()
    assert again == model and again["Cmd"].cpt == ((F(1, 3), F(2, 3)),)  # exact, not merely close
    assert not again.warnings
    # pgmpy reads the decimals: the float of every cell, to the last bit
    reference = BIFReader(string=text).get_model()
    assert reference.get_cpds("Cmd").get_values().ravel().tolist() == [1 / 3, 2 / 3]
    # the old option: rounded decimals without iswhm_exact, read back close (rows renormalised)
    rounded = bif.write(model, decimal_digits=17)
    assert "0.33333333333333333, 0.66666666666666667" in rounded and "iswhm_exact" not in rounded
    close = bif.parse(rounded, "d.bif").check()
    assert all(w.code == "W211" for w in close.warnings)
    assert abs(close["Cmd"].cpt[0][0] - F(1, 3)) < F(1, 10**16)
    assert [v.name for v, w in zip(close, model) if v != w] == ["Cmd"]
