"""Conversions to and from pgmpy and pyAgrum (iswhm_dsl.grammar.interop), compared entry by entry.
Oracles: the original Model's exact CPTs; pgmpy's own BIF reader for the alarm network (read by
both tools independently); pgmpy's and pyAgrum's own exact inference against our circuit."""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import pytest

from oracles.circuit_oracles import random_model
from iswhm_dsl.grammar import interop
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load

ROOT = Path(__file__).resolve().parents[2]
SPECS = [ROOT / "specs" / "rover" / "rover.yaml", ROOT / "specs" / "examples" / "filesystem.yaml",
         ROOT / "specs" / "examples" / "eps" / "eps.yaml"]


def _same_entries(a, b) -> None:
    assert [v.name for v in a.variables] == [v.name for v in b.variables]
    for va in a.variables:
        vb = b[va.name]
        assert (vb.states, vb.parents, vb.kind, vb.clamp, vb.deterministic, vb.instance) == \
               (va.states, va.parents, va.kind, va.clamp, va.deterministic, va.instance), va.name
        assert len(vb.cpt) == len(va.cpt)
        for ra, rb in zip(va.cpt, vb.cpt):
            for x, y in zip(ra, rb, strict=True):
                assert isinstance(y, Fraction) and x == y, (va.name, x, y)


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: p.stem)
def test_pgmpy_round_trip_keeps_every_cpt_entry(spec):
    pytest.importorskip("pgmpy")
    model = load(spec)
    net = interop.to_pgmpy(model)
    assert net.check_model()
    _same_entries(model, interop.from_pgmpy(net))


@pytest.mark.parametrize("spec", SPECS, ids=lambda p: p.stem)
def test_pyagrum_round_trip_keeps_every_cpt_entry(spec):
    pytest.importorskip("pyagrum")
    model = load(spec)
    _same_entries(model, interop.from_pyagrum(interop.to_pyagrum(model)))


def test_pgmpy_read_alarm_equals_our_bif_reader():
    pytest.importorskip("pgmpy")
    from pgmpy.readwrite import BIFReader
    from oracles.networks import pgmpy_network
    import gzip, tempfile, os

    path = pgmpy_network("alarm")
    with tempfile.TemporaryDirectory() as d:
        plain = os.path.join(d, "alarm.bif")
        with open(plain, "wb") as f:
            f.write(gzip.decompress(path.read_bytes()))
        ours = load(plain)
        theirs = interop.from_pgmpy(BIFReader(plain).get_model())
    for var in ours.variables:
        other = theirs[var.name]
        assert set(other.parents) == set(var.parents) and other.states == var.states
        # pgmpy may order parents differently: compare by parent assignment
        mine = dict(zip(ours.parent_configs(var), var.cpt))
        order = [other.parents.index(p) for p in var.parents]
        for config, row in zip(theirs.parent_configs(other), other.cpt):
            key = tuple(config[i] for i in order)
            assert all(abs(float(a) - float(b)) <= 1e-12 for a, b in zip(mine[key], row)), var.name


@pytest.mark.parametrize("seed", range(3))
def test_posteriors_agree_with_the_libraries_inference(seed):
    model = random_model(4000 + seed, n_vars=6, max_parents=2, zero_prob=0.0)
    ev = {model.variables[0].name: model.variables[0].states[0]}
    ours = compile_model(model).query(ev, backend="numpy").posteriors
    if pytest.importorskip("pgmpy"):
        from pgmpy.inference import VariableElimination

        ve = VariableElimination(interop.to_pgmpy(model))
        for var in model.variables[1:]:
            q = ve.query([var.name], evidence=ev, show_progress=False)
            for state in var.states:
                assert abs(q.get_value(**{var.name: state}) - ours[var.name][state]) <= 1e-9
    try:
        import pyagrum as gum
    except ImportError:
        return
    ie = gum.LazyPropagation(interop.to_pyagrum(model))
    ie.setEvidence(ev)
    ie.makeInference()
    for var in model.variables[1:]:
        post = ie.posterior(var.name)
        for j, state in enumerate(var.states):
            assert abs(post[{var.name: state}] - ours[var.name][state]) <= 1e-9


def test_missing_package_is_a_located_error_not_a_traceback(monkeypatch):
    import builtins
    from iswhm_dsl.errors import IswhmError

    model = load(SPECS[1])
    real = builtins.__import__

    def no_pgmpy(name, *a, **k):
        if name.startswith("pgmpy"):
            raise ImportError(name)
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pgmpy)
    import importlib
    real_module = importlib.import_module
    monkeypatch.setattr(importlib, "import_module",
                        lambda n, *a: no_pgmpy(n) if n.startswith("pgmpy") else real_module(n, *a))
    with pytest.raises(IswhmError) as info:
        interop.to_pgmpy(model)
    assert info.value.code == "E010" and "pip install pgmpy" in info.value.format()
