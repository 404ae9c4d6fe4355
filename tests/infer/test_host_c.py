"""The generated-C host back end: equal to NumPy to 1e-12, cached by hash, generic kernel, fallback."""
from __future__ import annotations

import random

import numpy as np
import pytest

from oracles.circuit_oracles import polynomial_circuit, random_model
from oracles.networks import pgmpy_network
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.infer import batch, host_c, levels

needs_cc = pytest.mark.skipif(host_c.find_compiler() is None, reason="no C compiler")


def _observed(rng, model, n_cases):
    obs = np.full((n_cases, len(model)), -1, dtype=np.int64)
    for k in range(n_cases):
        for v in rng.sample(range(len(model)), rng.randint(0, min(4, len(model)))):
            obs[k, v] = rng.randrange(model.variables[v].card)
    return obs


def _agree(circuit, obs, kernel):
    plan = levels.build_plan(circuit)
    for row in obs:
        f, lam, dl = levels.evaluate(plan, row)
        f2, lam2, dl2 = kernel.query(row)
        assert abs(f - f2) <= 1e-12 and np.array_equal(lam, lam2)
        assert np.allclose(dl, dl2, rtol=0, atol=1e-12)
    pe, lam, der = kernel.query_batch(obs)
    ref = batch.evaluate_batch(plan, obs)
    assert np.allclose(pe, ref.evidence_probability, rtol=0, atol=1e-12)
    assert np.array_equal(lam, ref.lam)
    assert np.allclose(der, ref.derivative, rtol=0, atol=1e-12)


@needs_cc
def test_c_equals_numpy_on_compiled_random_networks():
    rng = random.Random(1)
    for seed in range(4):
        model = random_model(300 + seed, n_vars=7, max_parents=3, zero_prob=0.2)
        circuit = compile_model(model).circuit
        plan = levels.build_plan(circuit)
        kernel = host_c.load_kernel(circuit, plan.col_nodes)
        _agree(circuit, _observed(rng, model, 70), kernel)     # 70 cases: several blocks and a tail


@needs_cc
def test_c_equals_numpy_on_alarm_and_generic_kernel(monkeypatch):
    from iswhm_dsl.loader import load

    model = load(pgmpy_network("alarm"))
    circuit = compile_model(model).circuit
    plan = levels.build_plan(circuit)
    obs = _observed(random.Random(2), model, 40)
    embedded = host_c.load_kernel(circuit, plan.col_nodes)
    assert embedded.embedded
    _agree(circuit, obs, embedded)
    monkeypatch.setattr(host_c, "EMBED_MAX_EDGES", 0)          # as for a circuit too big to embed
    generic = host_c.load_kernel(circuit, plan.col_nodes)
    assert not generic.embedded
    _agree(circuit, obs, generic)


@needs_cc
def test_zero_children_and_wide_products_in_c():
    ops = [Op.INDICATOR] * 8 + [Op.MUL, Op.MUL, Op.ADD]
    kids = [()] * 8 + [(0, 2, 4), (0, 6), (8, 9)]
    ind = {i: (i // 2, i % 2) for i in range(8)}
    circ = make_circuit(ops, kids, ind, {}, 10, ["X", "Y", "Z", "W"], [("a", "b")] * 4)
    plan = levels.build_plan(circ)
    kernel = host_c.load_kernel(circ, plan.col_nodes)
    obs = np.array([[-1, -1, -1, -1], [-1, 1, -1, -1], [-1, 1, 1, -1], [1, 1, 1, 1], [0, 1, 0, 1]])
    _agree(circ, obs, kernel)
    # f = x y z + x w; with Y = b (lambda_y = 0): df/dlambda_y = x z = 1, df/dlambda_x = w = 1
    f, lam, dl = kernel.query(obs[1])
    assert f == 1.0 and dl[plan.col_offsets[1]] == 1.0 and dl[0] == 1.0


@needs_cc
def test_max_circuit_values_in_c():
    model = random_model(9, n_vars=5, health=2)
    circ = polynomial_circuit(model, max_vars=(0, 1))
    plan = levels.build_plan(circ)
    kernel = host_c.load_kernel(circ, plan.col_nodes)
    for row in _observed(random.Random(4), model, 10):
        assert np.allclose(kernel.values(row), levels.max_value(plan, row), rtol=0, atol=1e-15)


@needs_cc
def test_generated_source_is_cached_by_hash(tmp_path, monkeypatch):
    monkeypatch.setenv("ISWHM_CACHE_DIR", str(tmp_path))
    model = random_model(12, n_vars=4)
    circuit = compile_model(model).circuit
    cols = levels.build_plan(circuit).col_nodes
    source = host_c.generate_source(circuit, cols)
    assert "static const" in source and "malloc" not in source
    first = host_c.build(source)
    stamp = first.stat().st_mtime_ns
    again = host_c.build(host_c.generate_source(circuit, cols))
    assert again == first and again.stat().st_mtime_ns == stamp
    other = compile_model(random_model(13, n_vars=4)).circuit
    second = host_c.build(host_c.generate_source(other, levels.build_plan(other).col_nodes))
    assert second != first
    assert sorted(p.name for p in tmp_path.glob("*.so")) == sorted([first.name, second.name])


def test_missing_compiler_falls_back_to_numpy(monkeypatch, tmp_path):
    monkeypatch.setenv("ISWHM_CC", str(tmp_path / "no-such-gcc"))
    monkeypatch.setenv("ISWHM_CACHE_DIR", str(tmp_path / "cache"))
    assert host_c.find_compiler() is None
    model = random_model(14, n_vars=4)
    circuit = compile_model(model).circuit
    with pytest.raises(host_c.HostCUnavailable):
        host_c.load_kernel(circuit, levels.build_plan(circuit).col_nodes)
    cm = compile_model(model)
    r = cm.query({"V0": "s0"})
    assert r.backend == "numpy"
    assert cm.backend_for("auto") == "numpy"
    with pytest.raises(IswhmError) as info:
        cm.query({"V0": "s0"}, backend="c")
    assert info.value.code == "E455" and "no C compiler" in info.value.format()
    assert len(cm.query_batch([{"V0": "s0"}, {}])) == 2


@needs_cc
def test_broken_compiler_is_reported(monkeypatch, tmp_path):
    fake = tmp_path / "fakecc"
    fake.write_text("#!/bin/sh\necho 'fakecc: internal error' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv("ISWHM_CC", str(fake))
    monkeypatch.setenv("ISWHM_CACHE_DIR", str(tmp_path / "cache"))
    cm = compile_model(random_model(15, n_vars=3))
    assert cm.query({}).backend == "numpy"
    with pytest.raises(IswhmError) as info:
        cm.query({}, backend="c")
    assert "internal error" in info.value.format()
