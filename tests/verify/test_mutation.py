"""Mutation test: random semantic mutations of compiled circuits must be rejected by the equivalence check.

"Changes the polynomial" is decided independently of the checker: exact rational evaluation of the
original and the mutant at several random rational indicator points (parameters at their exact
values). The equivalence check (sympy path and Schwartz-Zippel path) must reject >= 99 % of the
mutants that change the polynomial, and accept every mutant that does not (no false alarms) — except
that a mutant which keeps every value but moves a PARAM to another CPT entry's place may be rejected
as a relabelling (ISW503), when the polynomial with entries as symbols (also evaluated independently)
changes.
Seeded; about 300 mutants per path.
"""
from __future__ import annotations

import random
from fractions import Fraction as F

import pytest

from iswhm_dsl.ac import serialize
from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.ac.compiler import compile_circuit
from iswhm_dsl.verify.checks.equivalence import EquivalenceCheck
from iswhm_dsl.verify.context import VerifyContext, VerifyOptions

from oracles.verify_support import random_model

KINDS = ("param", "swap", "flip", "drop", "redirect", "duplicate")


def lists(c):
    ops = [int(o) for o in c.op]
    kids = [[int(k) for k in c.children_of(i)] for i in range(c.n_nodes)]
    ind = {i: (int(c.ind_var[i]), int(c.ind_state[i])) for i in range(c.n_nodes) if ops[i] == Op.INDICATOR}
    params = {i: (c.param_exact[i], c.param_entries[i]) for i in range(c.n_nodes) if ops[i] == Op.PARAM}
    return ops, kids, ind, params


def build(c, ops, kids, ind, params):
    return make_circuit(ops, [tuple(k) for k in kids], ind, params, c.root, c.var_names, c.var_states)


def mutate(c, rng: random.Random, kind: str):
    """One random mutation of the given kind (topological order kept), or None if none applies."""
    ops, kids, ind, params = lists(c)
    inner = [i for i in range(c.n_nodes) if ops[i] in (Op.ADD, Op.MUL)]
    if kind == "param":
        cands = [i for i in params if params[i][0] not in (0,)]
        if not cands:
            return None
        i = rng.choice(cands)
        x, ent = params[i]
        params[i] = (x * F(rng.choice([2, 3, 5]), rng.choice([7, 11])) if rng.random() < .5 else x + F(1, 97), ent)
    elif kind == "swap":            # swap two children across two different nodes
        for _ in range(50):
            a, b = rng.sample(inner, 2)
            i, j = rng.randrange(len(kids[a])), rng.randrange(len(kids[b]))
            x, y = kids[a][i], kids[b][j]
            if x != y and y < a and x < b:
                kids[a][i], kids[b][j] = y, x
                break
        else:
            return None
    elif kind == "flip":            # ADD <-> MUL
        i = rng.choice(inner)
        ops[i] = Op.MUL if ops[i] == Op.ADD else Op.ADD
    elif kind == "drop":            # drop a child (keeping at least one)
        cands = [i for i in inner if len(kids[i]) > 1]
        if not cands:
            return None
        i = rng.choice(cands)
        kids[i].pop(rng.randrange(len(kids[i])))
    elif kind == "redirect":        # point an edge at another earlier node
        i = rng.choice(inner)
        j = rng.randrange(len(kids[i]))
        if i < 2:
            return None
        kids[i][j] = rng.randrange(i)
    elif kind == "duplicate":       # a child appears twice
        i = rng.choice(inner)
        kids[i].append(rng.choice(kids[i]))
    return build(c, ops, kids, ind, params)


def value(c, lam) -> F:
    vals = []
    for i in range(c.n_nodes):
        o = c.op[i]
        if o == Op.INDICATOR:
            vals.append(lam[(int(c.ind_var[i]), int(c.ind_state[i]))])
        elif o == Op.PARAM:
            vals.append(c.param_exact[i])
        else:
            ks = [vals[int(k)] for k in c.children_of(i)]
            acc = ks[0]
            for x in ks[1:]:
                acc = acc * x if o == Op.MUL else acc + x
            vals.append(acc)
    return vals[c.root]


def labelled_value(c, lam, theta) -> F:
    """Exact value with every PARAM that stands for one CPT entry replaced by that entry's theta."""
    vals = []
    for i in range(c.n_nodes):
        o = c.op[i]
        if o == Op.INDICATOR:
            vals.append(lam[(int(c.ind_var[i]), int(c.ind_state[i]))])
        elif o == Op.PARAM:
            ent = c.param_entries[i]
            vals.append(theta[ent[0]] if len(ent) == 1 else c.param_exact[i])
        else:
            ks = [vals[int(k)] for k in c.children_of(i)]
            acc = ks[0]
            for x in ks[1:]:
                acc = acc * x if o == Op.MUL else acc + x
            vals.append(acc)
    return vals[c.root]


def changes_labels(a, b, rng, points=4) -> bool:
    """Does the mutant change the polynomial with CPT entries as symbols (a relabelling)?"""
    keys = [(v, s) for v, st in enumerate(a.var_states) for s in range(len(st))]
    entries = {e for c in (a, b) for ent in c.param_entries for e in ent}
    for _ in range(points):
        lam = {k: F(rng.randint(1, 10 ** 6), rng.randint(1, 10 ** 6)) for k in keys}
        theta = {e: F(rng.randint(1, 10 ** 6), rng.randint(1, 10 ** 6)) for e in entries}
        if labelled_value(a, lam, theta) != labelled_value(b, lam, theta):
            return True
    return False


def changes_polynomial(a, b, rng, points=6) -> bool:
    keys = [(v, s) for v, st in enumerate(a.var_states) for s in range(len(st))]
    for _ in range(points):
        lam = {k: F(rng.randint(1, 10 ** 6), rng.randint(1, 10 ** 6)) for k in keys}
        if value(a, lam) != value(b, lam):
            return True
    return False


def verdict(model, circuit, max_joint: int) -> list[str]:
    text = serialize.to_json(circuit)                 # check what would be shipped
    ctx = VerifyContext(model, VerifyOptions(max_joint=max_joint, seed=3), circuit=serialize.from_json(text, "<m>"))
    return [f.code for f in EquivalenceCheck().run(ctx)]


@pytest.mark.parametrize("max_joint", [2 ** 16, 1], ids=["sympy", "schwartz-zippel"])
def test_mutants_rejected(max_joint):
    rng = random.Random(2024)
    changed = caught = unchanged = false_alarms = 0
    per_kind: dict[str, list[int]] = {k: [0, 0] for k in KINDS}
    for m_seed in range(6):
        model = random_model(random.Random(m_seed), n=5, max_card=3)
        base = compile_circuit(model)
        for _ in range(50):
            kind = rng.choice(KINDS)
            mutant = mutate(base, rng, kind)
            if mutant is None:
                continue
            codes = verdict(model, mutant, max_joint)
            bad = codes != ["ISW500"]
            if changes_polynomial(base, mutant, rng):
                changed += 1
                caught += bad
                per_kind[kind][0] += 1
                per_kind[kind][1] += bad
            else:
                unchanged += 1
                # same values: the only legitimate objection is a relabelling (ISW503), and only if the
                # polynomial with entries as symbols really changed
                if bad and not (codes == ["ISW503"] and changes_labels(base, mutant, rng)):
                    false_alarms += 1
    assert changed >= 150, changed
    assert caught / changed >= 0.99, (caught, changed, per_kind)
    assert false_alarms == 0, (false_alarms, unchanged)
