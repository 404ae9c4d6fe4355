"""XMLBIF and UAI readers (and writers) against pgmpy's writers and hand-made files; safety; fuzz."""
from __future__ import annotations

import gzip
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from oracles.networks import pgmpy_network
from iswhm_dsl import loader
from iswhm_dsl.errors import IswhmError, SpecError
from iswhm_dsl.grammar.formats import bif, uai, xmlbif
from iswhm_dsl.model import Kind
from oracles.fuzzing import mutants

HERE = Path(__file__).resolve().parents[1] / "fixtures" / "formats"
F = Fraction


def _pgmpy_model(name: str):
    from pgmpy.readwrite import BIFReader

    return BIFReader(string=gzip.open(pgmpy_network(name), "rt").read()).get_model()


def _as_float(var) -> np.ndarray:
    return np.array([[float(x) for x in row] for row in var.cpt])


# ---- XMLBIF -----------------------------------------------------------------------------------------
def test_xmlbif_fixture():
    m = loader.load(HERE / "small.xmlbif")
    assert m.name == "Small"
    assert m["A"].kind is Kind.HEALTH and m["B"].kind is None
    assert m["A"].attrs["xmlbif_properties"] == {"position": "(0, 0)"}
    assert m["B"].cpt == ((F(1, 10), F(1, 5), F(7, 10)), (F(1, 10), F(3, 10), F(3, 5)))
    assert m["B"].span.line == 13
    assert [(s.line, s.col) for s in m["B"].row_spans] == [(27, 5), (28, 5)]  # each row's first number


@pytest.mark.parametrize("name", ["asia", "alarm", "insurance", "hailfinder"])
def test_xmlbif_written_by_pgmpy_reads_like_pgmpy_reads_it(tmp_path, name):
    from pgmpy.readwrite import XMLBIFReader, XMLBIFWriter

    path = tmp_path / f"{name}.xml"
    XMLBIFWriter(_pgmpy_model(name)).write(str(path))
    ours = loader.load(path)
    reference = XMLBIFReader(str(path)).get_model()
    original = loader.load(pgmpy_network(name))
    assert sorted(ours.names) == sorted(reference.nodes())
    for var in ours:
        cpd = reference.get_cpds(var.name)
        assert list(cpd.variables[1:]) == list(var.parents)
        assert [str(s) for s in cpd.state_names[var.name]] == list(var.states)
        values = cpd.get_values().T
        np.testing.assert_allclose(_as_float(var), values / values.sum(axis=1, keepdims=True), rtol=0, atol=1e-12)
        np.testing.assert_allclose(_as_float(var), _as_float(original[var.name]), rtol=0, atol=1e-12)


def test_pgmpy_xmlbif_name_mangling_collision_is_reported(tmp_path):
    """pgmpy's XMLBIFWriter turns child's states '<7.5' and '>=7.5' both into '_7_5'; we say so."""
    from pgmpy.readwrite import XMLBIFWriter

    path = tmp_path / "child.xml"
    XMLBIFWriter(_pgmpy_model("child")).write(str(path))
    with pytest.raises(SpecError) as info:
        loader.load(path)
    assert info.value.code == "E201" and "_7_5" in str(info.value)


def test_xmlbif_round_trip_with_metadata():
    model = bif.parse((HERE / "quirks.bif").read_text(), "q.bif").check()
    from dataclasses import replace

    model = model.replace_variables([replace(v, kind=Kind.STATUS, instance="i<1>&") for v in model])
    again = xmlbif.parse(xmlbif.write(model), "q.xml").check()
    assert again == model


@pytest.mark.parametrize("doc", [
    '<?xml version="1.0"?><!DOCTYPE BIF [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;">]><BIF>&b;</BIF>',
    '<?xml version="1.0"?><!DOCTYPE BIF SYSTEM "file:///etc/passwd"><BIF/>',
    '<?xml version="1.0"?><!DOCTYPE BIF [<!ENTITY x SYSTEM "file:///etc/passwd">]><BIF>&x;</BIF>',
])
def test_xmlbif_refuses_doctype_and_entities(doc):
    with pytest.raises(SpecError) as info:
        xmlbif.parse(doc, "bomb.xml")
    assert info.value.code == "E303" and info.value.span.line == 1


@pytest.mark.parametrize("mutation, code, line", [
    (("</TABLE>\n</DEFINITION>\n</NETWORK>", "</TABLE>\n</NETWORK>"), "E303", 30),
    (("<FOR>B</FOR>", "<FOR>Q</FOR>"), "E305", 24),
    (("<GIVEN>A</GIVEN>", "<GIVEN>Z</GIVEN>"), "E305", 25),
    (("1.0E-1 0.3 0.6", "0.3 0.6"), "E306", 26),
    (("1.0E-1 0.3 0.6", "1.0E-1 0.3 six"), "E310", 28),
    (('<VARIABLE TYPE="nature">\n  <NAME>B', '<VARIABLE TYPE="decision">\n  <NAME>B'), "E311", 13),
    (("kind = HEALTH", "kind = GHOST"), "E312", 10),
    (("<TABLE>0.25 0.75</TABLE>", "<TABLE>0.25 0.70</TABLE>"), "E206", 21),
    (("<FOR>B</FOR>\n  <GIVEN>A</GIVEN>", "<FOR>A</FOR>"), "E307", 23),
])
def test_xmlbif_errors_have_codes_and_locations(mutation, code, line):
    text = (HERE / "small.xmlbif").read_text()
    assert mutation[0] in text
    with pytest.raises(SpecError) as info:
        xmlbif.parse(text.replace(*mutation), "s.xml").check()
    assert info.value.code == code, str(info.value)
    assert info.value.span.line == line, str(info.value)


# ---- UAI --------------------------------------------------------------------------------------------
def test_uai_fixture_standard_layout():
    m = loader.load(HERE / "small.uai")
    assert m.names == ["var_0", "var_1", "var_2"]
    assert m["var_2"].parents == ("var_1",) and m["var_2"].states == ("0", "1", "2")
    assert m["var_2"].cpt == ((F(21, 100), F(333, 1000), F(457, 1000)), (F(811, 1000), F(1, 1000), F(188, 1000)))
    assert [s.line for s in m["var_2"].row_spans] == [17, 18]
    assert m.warnings == ()


def _standard_uai_from_pgmpy(model) -> tuple[str, list[str]]:
    """A UAI file in the standard layout, built from pgmpy's arrays (independently of our writer)."""
    names = sorted(model.nodes())
    index = {n: i for i, n in enumerate(names)}
    cpds = {c.variable: c for c in model.get_cpds()}
    lines = ["BAYES", str(len(names)), " ".join(str(cpds[n].variable_card) for n in names), str(len(names))]
    tables = []
    for n in names:
        cpd = cpds[n]
        evidence = list(cpd.variables[1:])
        lines.append(" ".join(str(x) for x in [len(evidence) + 1] + [index[e] for e in evidence] + [index[n]]))
        values = cpd.get_values()  # (child, configurations with the first evidence slowest)
        flat = [repr(float(values[s, col])) for col in range(values.shape[1]) for s in range(values.shape[0])]
        tables += ["", str(len(flat)), " ".join(flat)]
    return "\n".join(lines + tables) + "\n", names


@pytest.mark.parametrize("name", ["asia", "alarm", "child", "insurance"])
def test_uai_standard_layout_matches_the_network(name):
    reference = _pgmpy_model(name)
    text, names = _standard_uai_from_pgmpy(reference)
    ours = uai.parse(text, f"{name}.uai").check()
    original = loader.load(pgmpy_network(name))
    assert not any(w.code == "W331" for w in ours.warnings)
    for i, n in enumerate(names):
        var, want = ours[f"var_{i}"], original[n]
        assert var.parents == tuple(f"var_{names.index(p)}" for p in want.parents)
        np.testing.assert_allclose(_as_float(var), _as_float(want), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["asia", "alarm", "sachs"])
def test_uai_written_by_pgmpy_is_read_in_its_layout_with_a_warning(tmp_path, name):
    from pgmpy.readwrite import UAIWriter

    reference = _pgmpy_model(name)
    path = tmp_path / f"{name}.uai"
    UAIWriter(reference).write(str(path))
    ours = loader.load(path)
    assert [w.code for w in ours.warnings][:1] == ["W331"]
    # pgmpy numbers variables in order of (cardinality as text, name)
    cards = {c.variable: str(c.variable_card) for c in reference.get_cpds()}
    names = [n for n, _ in sorted(cards.items(), key=lambda kv: (kv[1], kv[0]))]
    original = loader.load(pgmpy_network(name))
    for i, n in enumerate(names):
        var, want = ours[f"var_{i}"], original[n]
        assert var.parents == tuple(f"var_{names.index(p)}" for p in want.parents)
        np.testing.assert_allclose(_as_float(var), _as_float(want), rtol=0, atol=1e-12)


def test_uai_write_read_round_trip_up_to_names():
    model = loader.load(pgmpy_network("alarm"))
    again = uai.parse(uai.write(model), "a.uai").check()
    rename = {v.name: f"var_{i}" for i, v in enumerate(model)}
    for v, w in zip(model, again):
        assert w.parents == tuple(rename[p] for p in v.parents)
        assert w.cpt == v.cpt and w.card == v.card


@pytest.mark.parametrize("text, code, line", [
    ((HERE / "markov.uai").read_text(), "E311", 1),
    ("BAYESIAN\n1\n2\n1\n1 0\n2 0.5 0.5\n", "E304", 1),
    ("BAYES\n1\n2\n1\n1 0\n2 0.5 0.5 0.1\n", "E304", 6),
    ("BAYES\n1\n2\n1\n1 3\n2 0.5 0.5\n", "E304", 5),
    ("BAYES\n1\n2\n1\n2 0 0\n2 0.5 0.5\n", "E304", 5),
    ("BAYES\n1\n2\n1\n1 0\n3 0.5 0.5\n", "E306", 6),
    ("BAYES\n2\n2 2\n2\n1 0\n1 0\n2 0.5 0.5\n2 0.5 0.5\n", "E307", 6),
    ("BAYES\n2\n2 2\n1\n1 0\n2 0.5 0.5\n", "E308", 5),
    ("BAYES\n1\n2\n1\n1 0\n2 0.5 half\n", "E310", 6),
    ("BAYES\n1\n2\n1\n1 0\n2\n0.5 0.6\n", "E206", 7),
    ("BAYES\n1\n2\n1\n1 0\n2 0.5\n", "E304", 7),
])
def test_uai_errors_have_codes_and_locations(text, code, line):
    with pytest.raises(SpecError) as info:
        uai.parse(text, "u.uai").check()
    assert info.value.code == code, str(info.value)
    assert info.value.span.line == line, str(info.value)


def test_mutated_files_raise_only_iswhm_errors():
    model = bif.parse((HERE / "quirks.bif").read_text(), "q.bif")
    cases = [(xmlbif, (HERE / "small.xmlbif").read_text()), (xmlbif, xmlbif.write(model)),
             (uai, (HERE / "small.uai").read_text()), (uai, uai.write(model))]
    for k, (module, text) in enumerate(cases):
        for mutant in mutants(text, seed=200 + k, count=400):
            try:
                module.parse(mutant, "fuzz").check()
            except IswhmError:
                pass


def test_loader_saves_and_loads_every_writable_format(tmp_path):
    model = loader.load(HERE / "small.xmlbif")
    for ext in (".bif", ".net", ".xmlbif", ".xml"):
        loader.save(model, tmp_path / f"m{ext}")
        assert loader.load(tmp_path / f"m{ext}") == model
    loader.save(model, tmp_path / "m.uai")
    again = loader.load(tmp_path / "m.uai")
    assert [v.cpt for v in again] == [v.cpt for v in model]


@pytest.mark.slow
def test_many_more_mutants_of_every_format_raise_only_iswhm_errors():
    from iswhm_dsl.grammar.formats import net

    model = bif.parse((HERE / "quirks.bif").read_text(), "q.bif")
    cases = [(bif, bif.write(model)), (bif, (HERE / "quirks.bif").read_text()), (net, net.write(model)),
             (net, (HERE / "hugin_class.net").read_text()), (xmlbif, xmlbif.write(model)),
             (xmlbif, (HERE / "small.xmlbif").read_text()), (uai, uai.write(model))]
    for k, (module, text) in enumerate(cases):
        for mutant in mutants(text, seed=1000 + k, count=5000):
            try:
                module.parse(mutant, "fuzz").check()
            except IswhmError:
                pass


@pytest.mark.parametrize("name", ["asia", "alarm", "insurance"])
def test_our_xmlbif_output_reads_in_pgmpy(name):
    from pgmpy.readwrite import XMLBIFReader

    model = loader.load(pgmpy_network(name))
    reference = XMLBIFReader(string=xmlbif.write(model)).get_model()
    for var in model:
        cpd = reference.get_cpds(var.name)
        assert list(cpd.variables[1:]) == list(var.parents)
        assert [str(s) for s in cpd.state_names[var.name]] == list(var.states)
        values = cpd.get_values().T
        np.testing.assert_allclose(_as_float(var), values / values.sum(axis=1, keepdims=True), rtol=0, atol=1e-12)
