"""Hand-made models and circuits for the verifier's tests (independent of the compiler).

``naive_circuit`` builds the network polynomial literally, one MUL per joint instantiation (a row of
the paper's Table 1) under one ADD: smooth, decomposable and obviously right, so verifier tests do
not depend on the compiler being correct.
"""
from __future__ import annotations

import itertools
import random
from fractions import Fraction as F

from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.model import Kind, Model, Variable


def figure1_model() -> Model:
    """The paper's Figure 1: file-system status FS with sensors SE (error) and SF (utilisation)."""
    fs = Variable("FS", ("ok", "f", "e"), (), ((F(9, 10), F(1, 20), F(1, 20)),), Kind.STATUS)
    se = Variable("SE", ("er", "ok"), ("FS",), ((F(1, 100), F(99, 100)), (F(3, 10), F(7, 10)), (F(9, 10), F(1, 10))),
                  Kind.SENSOR)
    sf = Variable("SF", ("he", "le", "e"), ("FS",),
                  ((F(1, 2), F(2, 5), F(1, 10)), (F(4, 5), F(1, 10), F(1, 10)), (F(1, 10), F(1, 10), F(4, 5))),
                  Kind.SENSOR)
    return Model((fs, se, sf), "figure1")


def naive_circuit(model: Model, share_equal: bool = False):
    """Sum over the joint of products of indicators and parameters (zero terms dropped, ones kept)."""
    names = [v.name for v in model.variables]
    idx = {n: i for i, n in enumerate(names)}
    ops, kids, ind, params = [], [], {}, {}
    lam = {}
    for v, var in enumerate(model.variables):
        for s in range(var.card):
            lam[(v, s)] = len(ops)
            ind[len(ops)] = (v, s)
            ops.append(Op.INDICATOR)
            kids.append(())
    theta = {}
    by_value: dict = {}
    for v, var in enumerate(model.variables):
        for r, row in enumerate(var.cpt):
            for s, x in enumerate(row):
                if share_equal and x in by_value:
                    node = by_value[x]
                    val, ent = params[node]
                    params[node] = (val, ent + ((v, r, s),))
                    theta[(v, r, s)] = node
                    continue
                theta[(v, r, s)] = len(ops)
                by_value[x] = len(ops)
                params[len(ops)] = (x, ((v, r, s),))
                ops.append(Op.PARAM)
                kids.append(())
    terms = []
    cards = [v.card for v in model.variables]
    for x in itertools.product(*(range(c) for c in cards)):
        factors, zero = [], False
        for v, var in enumerate(model.variables):
            row = 0
            for p in var.parents:
                row = row * cards[idx[p]] + x[idx[p]]
            if var.cpt[row][x[v]] == 0:
                zero = True
                break
            factors += [lam[(v, x[v])], theta[(v, row, x[v])]]
        if zero:
            continue
        terms.append(len(ops))
        ops.append(Op.MUL)
        kids.append(tuple(factors))
    ops.append(Op.ADD)
    kids.append(tuple(terms))
    return make_circuit(ops, kids, ind, params, len(ops) - 1, names, [v.states for v in model.variables])


def random_model(rng: random.Random, n: int = 5, max_card: int = 3, max_parents: int = 2,
                 zeros: bool = False) -> Model:
    """A random small network with exact rational CPTs (denominators up to 12); with ``zeros`` some
    entries are 0 and some rows deterministic (what the compiler prunes and folds)."""
    variables = []
    for i in range(n):
        card = rng.randint(2, max_card)
        parents = tuple(sorted(rng.sample([v.name for v in variables], min(len(variables), rng.randint(0, max_parents)))))
        rows = 1
        for p in parents:
            rows *= next(v.card for v in variables if v.name == p)
        cpt = []
        for _ in range(rows):
            w = [rng.randint(1, 6) for _ in range(card)]
            if zeros and rng.random() < 0.4:
                w = [x if rng.random() < 0.5 else 0 for x in w]
                if not any(w):
                    w[rng.randrange(card)] = 1
            total = sum(w)
            cpt.append(tuple(F(x, total) for x in w))
        variables.append(Variable(f"X{i}", tuple(f"s{j}" for j in range(card)), parents, tuple(cpt)))
    return Model(tuple(variables), "random")
