"""The float evaluators (reference, levels, batch) against brute force, Darwiche's example and each other."""
from __future__ import annotations

import random
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from oracles.circuit_oracles import brute_force, brute_mpe, polynomial_circuit, random_model
from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.model import Model, Variable
from iswhm_dsl.infer import batch, evaluate, levels

F = Fraction


def darwiche_model() -> Model:
    """A -> B, A -> C from Darwiche's book (ch. 12): theta_a = .5, B = A, theta_c|a = .8, theta_c|~a = .2."""
    t = ("true", "false")
    a = Variable("A", t, (), ((F(1, 2), F(1, 2)),))
    b = Variable("B", t, ("A",), ((F(1), F(0)), (F(0), F(1))))
    c = Variable("C", t, ("A",), ((F(4, 5), F(1, 5)), (F(1, 5), F(4, 5))))
    return Model((a, b, c)).check()


def test_darwiche_worked_example():
    model = darwiche_model()
    circ = polynomial_circuit(model)
    lam = evaluate.evidence_lambda(circ, {0: 0, 2: 1})            # A = true, C = false
    val = evaluate.upward(circ, lam)
    d = evaluate.downward(circ, val)
    pe, post, retr = evaluate.marginals(circ, val, d)
    assert pe == pytest.approx(0.1, abs=1e-15)
    # df/dlambda_A = P(A, C=false): [false, true] = [0.4, 0.1] as in the book's figure
    assert retr[0][1] == pytest.approx(0.4, abs=1e-15)
    assert retr[0][0] == pytest.approx(0.1, abs=1e-15)
    assert retr[1] == pytest.approx([0.1, 0.0], abs=1e-15)         # P(B, e)
    assert retr[2] == pytest.approx([0.4, 0.1], abs=1e-15)         # P(C, A=true)
    assert post[0] == pytest.approx([1.0, 0.0]) and post[1] == pytest.approx([1.0, 0.0])


def _check_against_brute(model, circ, evidence, scheme="prefix"):
    pe_x, post_x, retr_x = brute_force(model, evidence)
    lam = evaluate.evidence_lambda(circ, evidence)
    val = evaluate.upward(circ, lam)
    d = evaluate.downward(circ, val, scheme)
    pe, post, retr = evaluate.marginals(circ, val, d)
    assert abs(pe - float(pe_x)) <= 1e-12
    for v in range(len(model)):
        assert np.allclose(retr[v], [float(x) for x in retr_x[v]], rtol=0, atol=1e-12)
        if pe_x:
            assert np.allclose(post[v], [float(x) for x in post_x[v]], rtol=0, atol=1e-12)
    return pe, post, retr


def _random_evidence(rng, model, k):
    chosen = rng.sample(range(len(model)), k)
    return {v: rng.randrange(model.variables[v].card) for v in chosen}


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("scheme", ["prefix", "zero-count"])
def test_reference_matches_brute_force(seed, scheme):
    model = random_model(seed, n_vars=5, zero_prob=0.25)
    circ = polynomial_circuit(model)
    rng = random.Random(seed)
    for k in range(0, 4):
        _check_against_brute(model, circ, _random_evidence(rng, model, k), scheme)


def test_zero_children_give_exact_derivatives():
    """Evidence that zeroes one and two children of a product: derivatives by finite differences."""
    # f = x * y * z + x * w  with x, y, z, w indicators of four binary variables (state 0)
    ops = [Op.INDICATOR] * 8 + [Op.MUL, Op.MUL, Op.ADD]
    kids = [()] * 8 + [(0, 2, 4), (0, 6), (8, 9)]
    ind = {i: (i // 2, i % 2) for i in range(8)}
    circ = make_circuit(ops, kids, ind, {}, 10, ["X", "Y", "Z", "W"], [("a", "b")] * 4)
    plan = levels.build_plan(circ)
    for lam_vals in ([1, 0, 0.5, 0, 0, 0, 2, 0], [1, 0, 0, 0, 0, 0, 2, 0], [0, 0, 3, 0, 0, 0, 0, 0]):
        lam = np.array(lam_vals + [1, 1, 1], dtype=float)
        val = evaluate.upward(circ, lam)
        f = lambda l: evaluate.upward(circ, l)[10]             # noqa: E731 - polynomial, so exact
        for scheme in ("prefix", "zero-count"):
            d = evaluate.downward(circ, val, scheme)
            for i in (0, 2, 4, 6):
                bumped = lam.copy()
                bumped[i] += 1.0                                   # f is linear in each lambda
                assert d[i] == f(bumped) - f(lam)
        x = plan.empty()
        x[:circ.n_nodes] = np.where(circ.op <= Op.PARAM, lam, 0.0)
        x[plan.param_nodes] = plan.param_values
        levels.upward(plan, x)
        assert np.array_equal(levels.downward(plan, x), evaluate.downward(circ, val))


def test_levels_and_batch_equal_reference():
    rng = random.Random(7)
    for seed in range(6):
        model = random_model(100 + seed, n_vars=6, max_parents=3)
        circ = polynomial_circuit(model)
        plan = levels.build_plan(circ)
        cases = [_random_evidence(rng, model, rng.randint(0, 3)) for _ in range(40)]
        observed = np.full((len(cases), len(model)), -1, dtype=np.int64)
        for k, ev in enumerate(cases):
            for v, s in ev.items():
                observed[k, v] = s
        res = batch.evaluate_batch(plan, observed, block=16)
        for k, ev in enumerate(cases):
            val = evaluate.upward(circ, evaluate.evidence_lambda(circ, ev))
            d = evaluate.downward(circ, val)
            f, lam, dl = levels.evaluate(plan, observed[k])
            assert f == pytest.approx(val[circ.root], abs=1e-14)
            assert np.allclose(dl, d[plan.col_nodes], rtol=0, atol=1e-14)
            assert res.evidence_probability[k] == pytest.approx(f, abs=1e-14)
            assert np.allclose(res.derivative[k], dl, rtol=0, atol=1e-14)
            assert np.allclose(res.lam[k], lam)


def test_batch_posterior_nan_when_evidence_impossible():
    model = darwiche_model()
    plan = levels.build_plan(polynomial_circuit(model))
    res = batch.evaluate_batch(plan, np.array([[0, 1, -1], [0, 0, -1]]))     # A=true, B=false: P = 0
    assert res.evidence_probability[0] == 0.0 and np.all(np.isnan(res.posterior[0]))
    assert np.allclose(res.posterior[1][plan.col_offsets[2]:], [0.8, 0.2])


@pytest.mark.parametrize("seed", range(8))
def test_mpe_backtracking_matches_brute_force(seed):
    model = random_model(200 + seed, n_vars=5, health=2, zero_prob=0.1)
    wanted = [0, 1]
    circ = polynomial_circuit(model, max_vars=tuple(wanted))
    plan = levels.build_plan(circ)
    rng = random.Random(seed)
    for k in range(4):
        ev = _random_evidence(rng, model, k % 3)
        best, argmaxes = brute_mpe(model, ev, wanted)
        if best == 0:
            continue
        val = evaluate.upward(circ, evaluate.evidence_lambda(circ, ev))
        assert val[circ.root] == pytest.approx(float(best), abs=1e-14)
        got = evaluate.mpe_assignment(circ, val, wanted)
        assert tuple(got[v] for v in wanted) in argmaxes
        observed = np.full(len(model), -1)
        for v, s in ev.items():
            observed[v] = s
        assert np.allclose(levels.max_value(plan, observed), val, rtol=0, atol=1e-15)


def test_downward_refuses_max_circuits():
    model = random_model(3, n_vars=3)
    circ = polynomial_circuit(model, max_vars=(0,))
    with pytest.raises(ValueError):
        evaluate.downward(circ, evaluate.upward(circ, np.ones(circ.n_nodes)))
    with pytest.raises(ValueError):
        plan = levels.build_plan(circ)
        levels.downward(plan, plan.empty())


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10**6), n=st.integers(1, 5), k=st.integers(0, 3))
def test_hypothesis_random_networks(seed, n, k):
    model = random_model(seed, n_vars=n, max_card=3, max_parents=2, zero_prob=0.3, health=min(n, 2))
    circ = polynomial_circuit(model)
    ev = _random_evidence(random.Random(seed), model, min(k, n))
    pe, _, retr = _check_against_brute(model, circ, ev)
    plan = levels.build_plan(circ)
    observed = np.full(len(model), -1)
    for v, s in ev.items():
        observed[v] = s
    f, _, dl = levels.evaluate(plan, observed)
    assert f == pytest.approx(pe, abs=1e-14)
    assert np.allclose(dl, np.concatenate(retr), rtol=0, atol=1e-14)
