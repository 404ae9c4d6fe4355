"""Every network pgmpy ships loads; CPTs agree with pgmpy's BIFReader; BIF and .net round trips are exact."""
from __future__ import annotations

import gzip

import numpy as np
import pytest

from oracles.networks import pgmpy_bif_networks, pgmpy_network
from iswhm_dsl import loader
from iswhm_dsl.grammar.formats import bif, net
from iswhm_dsl.model import Model

ALL = pgmpy_bif_networks()
COMPARED = ["asia", "cancer", "earthquake", "survey", "sachs", "alarm", "child", "insurance", "hailfinder",
            "water", "mildew", "hepar2", "win95pts", "barley"]
# Round trips of these take more than a second or two each; they run with `pytest -m slow`.
LARGEST = {"diabetes", "mildew", "barley", "pathfinder", "munin", "munin2", "munin3", "munin4"}


_cache: dict[str, Model] = {}


def ours(name: str) -> Model:
    """Our model of a pgmpy network; the small and medium ones are kept for the next test."""
    if name in _cache:
        return _cache[name]
    model = loader.load(pgmpy_network(name))
    if name not in LARGEST:  # the largest take hundreds of MB as exact Fractions with spans
        _cache[name] = model
    return model


def _slow_if_large(names):
    return [pytest.param(n, marks=pytest.mark.slow) if n in LARGEST else n for n in names]


def test_pgmpy_ships_the_networks_we_expect():
    assert set(COMPARED) <= set(ALL)


@pytest.mark.parametrize("name", ALL)
def test_every_pgmpy_network_loads(name):
    model = ours(name)
    assert len(model) > 0
    assert model.problems() == []
    # rows off only by rounding were renormalised, and each such row is reported
    assert all(w.code == "W211" for w in model.warnings)


def _pgmpy_rows(cpd) -> tuple[list[str], list[list[float]]]:
    """pgmpy's CPD as (evidence, rows): rows per evidence configuration, first evidence slowest."""
    values = np.asarray(cpd.get_values(), dtype=np.float64)  # (child card, product of evidence cards)
    values = values / values.sum(axis=0, keepdims=True)      # we renormalise rounding exactly; so does this
    return list(cpd.variables[1:]), values.T.tolist()


# pgmpy itself needs 5-15 s to read mildew and barley, so those two comparisons run with -m slow.
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in ("mildew", "barley") else n
                                  for n in COMPARED])
def test_cpts_match_pgmpy_bifreader(name):
    from pgmpy.readwrite import BIFReader

    path = pgmpy_network(name)
    model = ours(name)
    reference = BIFReader(string=gzip.open(path, "rt").read()).get_model()
    assert sorted(reference.nodes()) == sorted(model.names)
    for var in model:
        cpd = reference.get_cpds(var.name)
        assert list(cpd.state_names[var.name]) == list(var.states)
        evidence, rows = _pgmpy_rows(cpd)
        assert evidence == list(var.parents)
        for p in evidence:
            assert list(cpd.state_names[p]) == list(model[p].states)
        assert len(rows) == len(var.cpt)
        ours_float = np.array([[float(x) for x in row] for row in var.cpt])
        np.testing.assert_allclose(ours_float, np.array(rows), rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", _slow_if_large(ALL))
def test_bif_write_read_round_trip_is_exact(name):
    model = ours(name)
    text = bif.write(model)
    again = bif.parse(text, f"{name}.bif").check()
    assert again == model
    # renormalised rows are written with their source text, so re-reading renormalises them again
    # to the identical rows, and every value stays a plain decimal that other tools read
    assert len(again.warnings) == len(model.warnings)
    values = [line.rsplit(")", 1)[-1] if line.lstrip().startswith("(") else line
              for line in text.splitlines() if line.lstrip().startswith(("(", "table"))]
    assert not any("/" in v for v in values)
    assert bif.write(again) == text


@pytest.mark.parametrize("name", _slow_if_large(ALL))
def test_net_write_read_round_trip_is_exact(name):
    model = ours(name)
    again = net.parse(net.write(model), f"{name}.net").check()
    assert again == model


@pytest.mark.parametrize("name", ["asia", "alarm", "child", "insurance"])
def test_our_net_output_reads_in_pgmpy(name):
    from pgmpy.readwrite import NETReader

    model = ours(name)
    reference = NETReader(string=net.write(model)).get_model()
    for var in model:
        cpd = reference.get_cpds(var.name)
        evidence, rows = _pgmpy_rows(cpd)
        # states a peer cannot take as written (child's "Asy/Patch") get peer identifiers, the real names
        # travel in iswhm_states; so compare them by position
        peer_states = [str(s) for s in cpd.state_names[var.name]]
        assert len(peer_states) == len(var.states)
        assert all(p == s or not s.isidentifier() for p, s in zip(peer_states, var.states))
        assert evidence == list(var.parents)
        np.testing.assert_allclose(np.array([[float(x) for x in row] for row in var.cpt]), np.array(rows),
                                   rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", ["asia", "alarm", "sachs"])
def test_pgmpy_net_output_reads_in_ours(name):
    from pgmpy.readwrite import BIFReader, NETWriter

    reference = BIFReader(string=gzip.open(pgmpy_network(name), "rt").read()).get_model()
    model = net.parse(str(NETWriter(reference)), f"{name}.net").check()
    original = ours(name)
    assert sorted(model.names) == sorted(original.names)
    for var in model:
        want = original[var.name]
        assert var.states == want.states and var.parents == want.parents
        # pgmpy's NETWriter rounds to 8 decimals (sachs has 10), hence the looser tolerance here
        np.testing.assert_allclose(np.array([[float(x) for x in r] for r in var.cpt]),
                                   np.array([[float(x) for x in r] for r in want.cpt]), rtol=0, atol=1e-7)


# ---- cross-format: YAML -> BIF -> .net -> YAML (the YAML reader/writer is another module's) ----------
def _yaml():
    return pytest.importorskip("iswhm_dsl.grammar.yaml_spec")


def _yaml_bif_net_yaml(model: Model) -> tuple[Model, Model]:
    yaml_spec = _yaml()
    start = loader.parse(yaml_spec.write(model), "start.yaml").check()
    via_bif = bif.parse(bif.write(start), "x.bif").check()
    via_net = net.parse(net.write(via_bif), "x.net").check()
    return start, loader.parse(yaml_spec.write(via_net), "end.yaml").check()


@pytest.mark.parametrize("name", ["asia", "alarm", "child"])
def test_yaml_bif_net_yaml_preserves_pgmpy_networks(name):
    start, end = _yaml_bif_net_yaml(ours(name))
    assert start == ours(name)
    assert end == start


@pytest.mark.parametrize("spec", ["specs/rover/rover.yaml", "specs/examples/modules_demo.yaml",
                                  "specs/examples/filesystem.yaml"])
def test_yaml_bif_net_yaml_preserves_kinds_instances_and_clamps(spec):
    from oracles.networks import ROOT

    path = ROOT / spec
    if not path.exists():
        pytest.skip(f"{spec} is not in this checkout")
    model = loader.load(path)
    start, end = _yaml_bif_net_yaml(model)
    assert end == start == model
    assert any(v.kind is not None for v in end)
    assert [(v.kind, v.instance, v.clamp, v.deterministic, v.description) for v in end] == \
           [(v.kind, v.instance, v.clamp, v.deterministic, v.description) for v in model]
