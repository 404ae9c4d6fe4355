"""Equivalence check: sympy path and Schwartz-Zippel path each accept right circuits and reject wrong
ones; the network polynomial of Figure 1 is the paper's Table 1; the field reference evaluator
agrees with brute-force enumeration."""
from __future__ import annotations

import itertools
import random
from fractions import Fraction as F

import numpy as np
import pytest
import sympy

from iswhm_dsl.ac import serialize
from iswhm_dsl.ac.circuit import Op
from iswhm_dsl.verify.analysis import field, field_ve, polynomial
from iswhm_dsl.verify.checks.equivalence import EquivalenceCheck
from iswhm_dsl.verify.context import VerifyContext, VerifyOptions

from oracles.verify_support import figure1_model, naive_circuit, random_model


def run(model, circuit, **opts):
    ctx = VerifyContext(model, VerifyOptions(**opts), circuit=circuit)
    assert ctx.circuit() is not None, ctx.circuit_findings()
    findings = EquivalenceCheck().run(ctx)
    return [f.code for f in findings], ctx.facts["equivalence"]


def with_param(circuit, node, value):
    """The same circuit with one PARAM node's exact value replaced (entries kept)."""
    exact = list(circuit.param_exact)
    exact[node] = F(value)
    pv = circuit.param_value.copy()
    pv[node] = float(value)
    return type(circuit)(circuit.op, circuit.offsets, circuit.children, circuit.ind_var, circuit.ind_state, pv,
                         tuple(exact), circuit.param_entries, circuit.root, circuit.var_names, circuit.var_states)


def first_param(circuit):
    return next(i for i in range(circuit.n_nodes) if circuit.op[i] == Op.PARAM and circuit.param_exact[i] not in (0, 1))


# ---- the paper's Table 1 ---------------------------------------------------------------------------
def lam(v, s):
    return sympy.Symbol(polynomial.lambda_name(v, s))


def theta(model, var, state, given=None):
    v = model.index(var)
    row = 0 if given is None else model[model[var].parents[0]].states.index(given)
    return sympy.Symbol(polynomial.theta_name(model, v, row, model[var].states.index(state)))


def test_figure1_network_polynomial_is_table1():
    m = figure1_model()
    # The rows the paper prints (Table 1), in its notation: lambda_fs lambda_se lambda_sf theta_se|fs theta_fs theta_sf|fs
    printed = [("ok", "er", "he"), ("ok", "er", "le"), ("ok", "er", "e"), ("ok", "ok", "he"), ("ok", "ok", "le"),
               ("ok", "ok", "e"), ("f", "er", "he"), ("f", "er", "le"), ("f", "er", "e"), ("f", "ok", "he"),
               ("f", "ok", "le"), ("f", "ok", "e"), ("e", "er", "he")]
    rows = polynomial.table1_rows(m)
    assert len(rows) == 3 * 2 * 3
    for k, (fs, se, sf) in enumerate(printed):
        want = (lam("FS", fs) * lam("SE", se) * lam("SF", sf) * theta(m, "SE", se, fs) * theta(m, "FS", fs)
                * theta(m, "SF", sf, fs))
        assert rows[k][0] == {"FS": fs, "SE": se, "SF": sf}
        assert sympy.expand(rows[k][1] - want) == 0
    # the circuit's polynomial with thetas as symbols is exactly the sum of those rows
    c = naive_circuit(m)
    free = polynomial.free_entries(c, m)
    assert len(free) == 3 + 6 + 9
    R = polynomial.Ring.build(m, free)
    got = polynomial.circuit_poly(c, R, 10_000)
    assert R.ring.from_expr(sum(t for _, t in rows)) == got
    assert polynomial.network_poly(m, R) == got


def test_figure1_values_at_evidence():
    """With exact thetas, lambda(e) gives P(e): P(SE=er, SF=he) by hand from the CPTs."""
    m = figure1_model()
    R = polynomial.Ring.build(m, set())
    p = polynomial.network_poly(m, R)
    gens = R.ring.gens
    point = [1] * len(gens)
    for v, var in enumerate(m.variables):
        for s, st in enumerate(var.states):
            if (var.name == "SE" and st != "er") or (var.name == "SF" and st != "he"):
                point[R.lam[(v, s)]] = 0
    want = sum(m["FS"].cpt[0][i] * m["SE"].cpt[i][0] * m["SF"].cpt[i][0] for i in range(3))
    assert p(*point) == want


# ---- both paths accept right, reject wrong ----------------------------------------------------------
@pytest.mark.parametrize("max_joint", [2 ** 16, 1], ids=["sympy", "schwartz-zippel"])
def test_right_circuit_accepted(max_joint):
    m = figure1_model()
    for c in (naive_circuit(m), naive_circuit(m, share_equal=True)):
        codes, facts = run(m, c, max_joint=max_joint)
        assert codes == ["ISW500"], codes
        assert facts["equivalent"] is True
        assert facts["method"] == ("sympy" if max_joint > 1 else "schwartz-zippel")


@pytest.mark.parametrize("max_joint,code", [(2 ** 16, "ISW501"), (1, "ISW502")], ids=["sympy", "schwartz-zippel"])
def test_changed_parameter_rejected(max_joint, code):
    m = figure1_model()
    c = naive_circuit(m)
    i = first_param(c)
    codes, facts = run(m, with_param(c, i, c.param_exact[i] + F(1, 1000)), max_joint=max_joint)
    assert code in codes and facts["equivalent"] is False


@pytest.mark.parametrize("max_joint", [2 ** 16, 1], ids=["sympy", "schwartz-zippel"])
def test_mislabelled_equal_parameters_rejected_in_theta_mode(max_joint):
    """FS=f and FS=e both have prior 1/20: swapping their labels keeps every value, only theta mode sees it."""
    m = figure1_model()
    c = naive_circuit(m)
    a, b = [i for i in range(c.n_nodes) if c.op[i] == Op.PARAM and c.param_entries[i][0][0] == 0
            and c.param_exact[i] == F(1, 20)]
    entries = list(c.param_entries)
    entries[a], entries[b] = entries[b], entries[a]
    bad = type(c)(c.op, c.offsets, c.children, c.ind_var, c.ind_state, c.param_value, c.param_exact,
                  tuple(entries), c.root, c.var_names, c.var_states)
    codes, _ = run(m, bad, max_joint=max_joint)
    assert codes == ["ISW503"]


def test_schwartz_zippel_reports_bound():
    m = figure1_model()
    _, facts = run(m, naive_circuit(m), max_joint=1, trials=5)
    p = 2 ** 61 - 1
    assert facts["theta_degree"] == 2 * len(m.variables)
    assert facts["value_degree"] == len(m.variables)
    assert facts["error_probability"] == pytest.approx((6 / p) ** 5)


@pytest.mark.parametrize("seed", range(6))
def test_compiled_random_models_accepted_on_both_paths(seed):
    from iswhm_dsl.ac.compiler import compile_circuit

    m = random_model(random.Random(seed), n=6)
    text = serialize.to_json(compile_circuit(m))
    c = serialize.from_json(text, "<test>")
    for max_joint in (2 ** 16, 1):
        codes, _ = run(m, c, max_joint=max_joint)
        assert codes == ["ISW500"], (seed, max_joint, codes)


# ---- the reference evaluator against brute force ---------------------------------------------------
@pytest.mark.parametrize("seed", range(5))
def test_field_ve_equals_enumeration(seed):
    rng = random.Random(100 + seed)
    m = random_model(rng, n=5)
    p = field.P61
    k = 2
    lam = [np.array([[rng.randrange(p) for _ in range(v.card)] for _ in range(k)], dtype=object) for v in m.variables]
    th = [np.array([[[rng.randrange(p) for _ in range(v.card)] for _ in v.cpt] for _ in range(k)], dtype=object)
          for v in m.variables]
    got = field_ve.network_polynomial(m, lam, th, p, k)
    idx = {v.name: i for i, v in enumerate(m.variables)}
    for t in range(k):
        total = 0
        for x in itertools.product(*(range(v.card) for v in m.variables)):
            term = 1
            for i, v in enumerate(m.variables):
                row = 0
                for q in v.parents:
                    row = row * m.variables[idx[q]].card + x[idx[q]]
                term = term * lam[i][t, x[i]] * th[i][t, row, x[i]] % p
            total = (total + term) % p
        assert int(got[t]) == total


def test_to_field_is_a_homomorphism():
    p = field.P61
    a, b = F(3, 7), F(11, 13)
    assert field.to_field(a * b, p) == field.to_field(a, p) * field.to_field(b, p) % p
    assert field.to_field(a + b, p) == (field.to_field(a, p) + field.to_field(b, p)) % p


# ---- field arithmetic ----------------------------------------------------------------------------------
def test_m61_matches_python_ints():
    from iswhm_dsl.verify.analysis import m61

    rng = random.Random(11)
    p = m61.P
    a = [rng.randrange(p) for _ in range(2000)] + [p - 1, 0, 1, p - 2, 2 ** 31, 2 ** 31 - 1]
    b = [rng.randrange(p) for _ in range(2000)] + [p - 1, p - 1, p - 1, p - 2, 2 ** 31, 2 ** 60]
    A, B = np.array(a, dtype=np.uint64), np.array(b, dtype=np.uint64)
    assert [int(x) for x in m61.mul(A, B)] == [x * y % p for x, y in zip(a, b)]
    assert [int(x) for x in m61.add(A, B)] == [(x + y) % p for x, y in zip(a, b)]
    X = np.array([[rng.randrange(p) for _ in range(13)] for _ in range(4)], dtype=np.uint64)
    assert [int(x) for x in m61.sum_axis(X, 1)] == [sum(int(v) for v in row) % p for row in X]
    counts = np.array([3, 1, 9])
    starts = np.array([0, 3, 4])
    Y = np.array([[rng.randrange(p)] for _ in range(13)], dtype=np.uint64)
    got = m61.reduceat_add(Y, starts, counts)
    assert [int(g[0]) for g in got] == [sum(int(Y[s + k, 0]) for k in range(c)) % p for s, c in zip(starts, counts)]


def test_field_circuit_evaluation_equals_exact_values():
    """evaluate_circuit over GF(p) is the image of the exact rational value, for both field kinds."""
    from iswhm_dsl.ac.compiler import compile_circuit

    rng = random.Random(12)
    m = random_model(rng, n=5)
    c = compile_circuit(m)
    evid = [{v: rng.randrange(m.variables[v].card) for v in rng.sample(range(5), rng.randint(0, 5))}
            for _ in range(20)]
    brute = []
    for e in evid:
        total = F(0)
        idx = {v.name: i for i, v in enumerate(m.variables)}
        for x in itertools.product(*(range(v.card) for v in m.variables)):
            if any(x[v] != s for v, s in e.items()):
                continue
            t = F(1)
            for i, v in enumerate(m.variables):
                row = 0
                for q in v.parents:
                    row = row * m.variables[idx[q]].card + x[idx[q]]
                t *= v.cpt[row][x[i]]
            total += t
        brute.append(total)
    for p in (field.P61, field.P31):
        leaf = [None] * c.n_nodes
        for i in range(c.n_nodes):
            if c.op[i] == Op.INDICATOR:
                v, s = int(c.ind_var[i]), int(c.ind_state[i])
                leaf[i] = np.array([1 if e.get(v, s) == s else 0 for e in evid], dtype=field.dtype_for(p))
            elif c.op[i] == Op.PARAM:
                leaf[i] = field.to_field(c.param_exact[i], p)
        got = field.evaluate_circuit(c, leaf, p, len(evid))
        assert [int(g) for g in got] == [field.to_field(b, p) for b in brute]


def test_support_is_exact_positivity():
    """Bit-parallel OR/AND positivity equals P(e) > 0 by enumeration, on a model with zeros."""
    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.model import Variable

    a = Variable("A", ("x", "y", "z"), (), ((F(1, 2), F(1, 2), F(0)),))
    b = Variable("B", ("u", "v"), ("A",), ((F(1), F(0)), (F(1, 3), F(2, 3)), (F(0), F(1))))
    c_ = Variable("C", ("p", "q"), ("B",), ((F(0), F(1)), (F(1, 4), F(3, 4))))
    from iswhm_dsl.model import Model

    m = Model((a, b, c_))
    circ = compile_circuit(m)
    evid = [dict(zip((0, 1, 2), x)) for x in itertools.product(range(3), range(2), range(2))]
    evid += [{0: s} for s in range(3)] + [{1: s} for s in range(2)] + [{2: s} for s in range(2)] + [{}] * 50
    leaf, words = field.pack_evidence(circ, 3, evid)
    got = field.unpack(field.evaluate_support(circ, leaf, words), len(evid))
    for e, g in zip(evid, got):
        total = F(0)
        for x in itertools.product(range(3), range(2), range(2)):
            if all(x[v] == s for v, s in e.items()):
                total += a.cpt[0][x[0]] * b.cpt[x[0]][x[1]] * c_.cpt[x[1]][x[2]]
        assert bool(g) == (total > 0), e


@pytest.mark.parametrize("name", ["asia", "cancer", "earthquake", "survey"])
def test_pgmpy_networks_both_paths(name):
    """Compiled circuits of pgmpy's small networks pass on the sympy and the Schwartz-Zippel path."""
    from oracles.networks import pgmpy_network
    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.loader import load

    m = load(pgmpy_network(name))
    c = serialize.from_json(serialize.to_json(compile_circuit(m)), "<test>")
    assert polynomial.joint_size(m) <= 2 ** 16
    assert run(m, c)[0] == ["ISW500"]
    codes, facts = run(m, c, max_joint=1)
    assert codes == ["ISW500"] and facts["method"] == "schwartz-zippel"
    i = first_param(c)
    assert run(m, with_param(c, i, c.param_exact[i] / 2))[0] == ["ISW501"]
    assert run(m, with_param(c, i, c.param_exact[i] / 2), max_joint=1)[0] == ["ISW502"]


@pytest.mark.parametrize("seed", range(8))
def test_no_false_alarms_on_pruned_and_folded_circuits(seed):
    """Zeros and deterministic rows (pruned and folded by the compiler) pass structure and both
    equivalence paths; the same circuit with one parameter changed does not."""
    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.verify.checks.structure import StructureCheck

    m = random_model(random.Random(500 + seed), n=7, zeros=True)
    c = serialize.from_json(serialize.to_json(compile_circuit(m)), "<test>")
    ctx = VerifyContext(m, VerifyOptions(), circuit=c)
    assert [f.code for f in StructureCheck().run(ctx) if f.severity != "note"] == []
    for max_joint in (2 ** 16, 1):
        assert run(m, c, max_joint=max_joint)[0] == ["ISW500"]
    i = first_param(c)
    assert run(m, with_param(c, i, c.param_exact[i] * 2 / 3), max_joint=1)[0] == ["ISW502"]
