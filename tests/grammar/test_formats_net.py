"""Hugin .net reader and writer: class/net forms, comments, nesting, metadata attributes, errors, fuzz."""
from __future__ import annotations

import re
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError, SpecError
from iswhm_dsl.grammar.formats import bif, net
from iswhm_dsl.model import Kind, Model, Variable
from oracles.fuzzing import mutants

HERE = Path(__file__).resolve().parents[1] / "fixtures" / "formats"
F = Fraction

SIMPLE = """net
{
}
node A
{
    states = ("a0" "a1");
}
node B
{
    states = ("b0" "b1" "b2");
}
potential (A)
{
    data = (0.3 0.7);
}
potential (B | A)
{
    data = ((0.1 0.2 0.7)
            (0.5 0.25 0.25));
}
"""


def _parse(text: str, path: str = "t.net") -> Model:
    return net.parse(text, path).check()


def test_simple_net():
    m = _parse(SIMPLE)
    assert m.names == ["A", "B"]
    assert m["B"].parents == ("A",)
    assert m["B"].cpt == ((F(1, 10), F(1, 5), F(7, 10)), (F(1, 2), F(1, 4), F(1, 4)))
    assert [s.line for s in m["B"].row_spans] == [18, 19]
    assert all(v.kind is None for v in m)


def test_hugin_class_fixture_with_comments_numbered_states_and_empty_parent_list():
    m = loader.load(HERE / "hugin_class.net")
    assert m.name == "Sprinkler"
    assert m.names == ["Rain", "Sprinkler", "Wet"]
    assert m["Rain"].attrs["label"] == "It rains"
    assert m["Wet"].states == ("0", "1", "2")
    assert m["Wet"].parents == ("Sprinkler", "Rain")
    # first parent slowest, child fastest; the data's parentheses structure does not matter
    assert m["Wet"].cpt == ((F(1, 100), F(9, 100), F(9, 10)), (F(1, 10), F(1, 5), F(7, 10)),
                            (F(1, 5), F(3, 10), F(1, 2)), (F(1, 100), F(99, 100), F(0)))


def test_hugin_class_fixture_agrees_with_pgmpy_netreader():
    from pgmpy.readwrite import NETReader

    text = (HERE / "hugin_class.net").read_text()
    m = net.parse(text, "h.net").check()
    plain = text.replace("class Sprinkler\n{", "net\n{\n}\n")[:-2]  # pgmpy reads only the net form
    plain = plain.replace("    inputs = ();\n    outputs = ();\n    node_size = (80 40);   % layout only\n", "")
    plain = re.sub(r"%[^\n]*", "", plain)  # pgmpy's reader does not strip comments
    plain = plain.replace("discrete node", "node").replace("state_values = (0 1 2)", 'states = ("0" "1" "2")')
    reference = NETReader(string=plain).get_model()
    for var in m:
        cpd = reference.get_cpds(var.name)
        assert list(cpd.variables[1:]) == list(var.parents)
        np.testing.assert_allclose(np.array([[float(x) for x in r] for r in var.cpt]), cpd.get_values().T,
                                   rtol=0, atol=1e-15)


def test_crlf_and_percent_comments():
    commented = SIMPLE.replace("(0.3 0.7);", "(0.3 % first\n 0.7); % second").replace("\n", "\r\n")
    assert _parse(commented) == _parse(SIMPLE)


def test_metadata_and_non_identifier_names_round_trip():
    model = Model((
        Variable("L_motor.health", ("ok", "worn", "failed"), (), ((F(9, 10), F(9, 100), F(1, 100)),),
                 kind=Kind.HEALTH, instance="L_motor", description='says "hi"'),
        Variable("acc[2]", ("lo", "hi"), ("L_motor.health",), ((F(1), F(0)), (F(1, 3), F(2, 3)),
                                                                 (F(1, 2), F(1, 2))), kind=Kind.SENSOR),
        Variable("acc_2_", ("on", "off"), ("acc[2]",), ((F(1, 4), F(3, 4)), (F(0), F(1))),
                 kind=Kind.BEHAVIOR, clamp="off", deterministic=True),
    ), name="m")
    text = net.write(model)
    assert 'iswhm_kind = "HEALTH";' in text
    ids = net.identifiers(model)
    assert len(set(ids.values())) == 3 and all(i.replace("_", "a").isalnum() for i in ids.values())
    again = _parse(text)
    assert again == model
    assert [v.description for v in again] == [v.description for v in model]
    assert net.write(again) == text


def test_cross_format_bif_net_round_trip_keeps_kinds():
    model = _parse(SIMPLE)
    from dataclasses import replace

    model = model.replace_variables([replace(model["A"], kind=Kind.CMD), model["B"]])
    assert net.parse(net.write(bif.parse(bif.write(model), "x.bif")), "x.net") == model


@pytest.mark.parametrize("text, code, line", [
    (SIMPLE.replace('states = ("a0" "a1");', 'states = ("a0" "a1")'), "E302", 7),
    (SIMPLE.replace("node A", "nod A"), "E302", 4),
    (SIMPLE.replace('("a0" "a1")', '("a0 "a1")'), "E302", 6),
    (SIMPLE.replace("potential (B | A)", "potential (B | Z)"), "E305", 16),
    (SIMPLE.replace("(0.5 0.25 0.25)", "(0.5 0.5)"), "E306", 18),
    (SIMPLE + "potential (A)\n{\n data = (0.5 0.5);\n}\n", "E307", 21),
    (SIMPLE + "node A\n{\n states = (\"x\");\n}\n", "E307", 21),
    (SIMPLE.replace("potential (A)\n{\n    data = (0.3 0.7);\n}\n", ""), "E308", 4),
    (SIMPLE.replace("0.25 0.25", "0.25 x"), "E310", 18),
    (SIMPLE.replace("node B", "continuous node B"), "E311", 8),
    (SIMPLE.replace("node B", "decision B"), "E311", 8),
    (SIMPLE.replace("data = (0.3 0.7);", "model_data = (Normal (0, 1));"), "E311", 12),
    (SIMPLE.replace('states = ("a0" "a1");', 'states = ("a0" "a1");\n    iswhm_kind = "WIZARD";'), "E312", 7),
    (SIMPLE.replace("(0.5 0.25 0.25)", "(0.5 0.25 0.2)"), "E206", 19),
])
def test_errors_have_codes_and_locations(text, code, line):
    with pytest.raises(SpecError) as info:
        _parse(text)
    err = info.value
    assert err.code == code, str(err)
    assert err.span.path == "t.net" and err.span.line == line, str(err)


def test_mutated_files_raise_only_iswhm_errors():
    seeds = [SIMPLE, (HERE / "hugin_class.net").read_text(), net.write(_parse(SIMPLE))]
    for k, text in enumerate(seeds):
        for mutant in mutants(text, seed=100 + k, count=400):
            try:
                net.parse(mutant, "fuzz.net").check()
            except IswhmError:
                pass
