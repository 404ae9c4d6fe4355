"""Test oracles for the evaluators: random networks, flat network-polynomial circuits, brute force.

The flat network polynomial (one product per joint instantiation, summed) is an independent
construction of a correct circuit, so the evaluators can be tested without the compiler; brute-force
enumeration with exact Fractions gives P(e), posteriors, retracted marginals and the MPE.
"""
from __future__ import annotations

import itertools
import random
from fractions import Fraction

from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.model import Kind, Model, Variable


def random_row(rng: random.Random, card: int, zero_prob: float) -> tuple[Fraction, ...]:
    weights = [0 if rng.random() < zero_prob else rng.randint(1, 9) for _ in range(card)]
    if not any(weights):
        weights[rng.randrange(card)] = 1
    total = sum(weights)
    return tuple(Fraction(w, total) for w in weights)


def random_model(seed: int, n_vars: int = 5, max_card: int = 3, max_parents: int = 2,
                 zero_prob: float = 0.2, health: int = 2) -> Model:
    """A random network; the first ``health`` variables are HEALTH nodes, the rest SENSOR."""
    rng = random.Random(seed)
    variables: list[Variable] = []
    for i in range(n_vars):
        card = rng.randint(2, max_card)
        parents = tuple(rng.sample([v.name for v in variables], min(len(variables), rng.randint(0, max_parents))))
        rows = 1
        for p in parents:
            rows *= next(v for v in variables if v.name == p).card
        cpt = tuple(random_row(rng, card, zero_prob) for _ in range(rows))
        kind = Kind.HEALTH if i < health else Kind.SENSOR
        variables.append(Variable(f"V{i}", tuple(f"s{k}" for k in range(card)), parents, cpt, kind))
    return Model(tuple(variables), name=f"random{seed}").check()


def joint(model: Model):
    """Yield (assignment tuple of state indices, exact probability) over all instantiations."""
    names = model.names
    index = {n: i for i, n in enumerate(names)}
    for states in itertools.product(*(range(v.card) for v in model.variables)):
        p = Fraction(1)
        for i, v in enumerate(model.variables):
            row = 0
            for par in v.parents:
                row = row * model[par].card + states[index[par]]
            p *= v.cpt[row][states[i]]
            if p == 0:
                break
        yield states, p


def brute_force(model: Model, evidence: dict[int, int]):
    """Exact (P(e), posteriors[v][s], retracted[v][s]) by enumerating the joint."""
    pe = Fraction(0)
    n = len(model)
    with_x = [[Fraction(0)] * v.card for v in model.variables]       # P(x, e - X)
    for states, p in joint(model):
        if p == 0:
            continue
        bad = [v for v, s in evidence.items() if states[v] != s]
        if not bad:
            pe += p
        for v in range(n):
            if all(u == v for u in bad):
                with_x[v][states[v]] += p
    post = [[(with_x[v][s] if evidence.get(v, s) == s else Fraction(0)) / pe if pe else None
             for s in range(model.variables[v].card)] for v in range(n)]
    return pe, post, with_x


def brute_mpe(model: Model, evidence: dict[int, int], wanted: list[int]):
    """max over the wanted variables of P(wanted, e), and every assignment reaching it."""
    table: dict[tuple, Fraction] = {}
    for states, p in joint(model):
        if p and all(states[v] == s for v, s in evidence.items()):
            key = tuple(states[v] for v in wanted)
            table[key] = table.get(key, Fraction(0)) + p
    best = max(table.values(), default=Fraction(0))
    return best, {k for k, p in table.items() if p == best}


def polynomial_circuit(model: Model, max_vars: tuple[int, ...] = ()):
    """The flat network polynomial as a Circuit: sum over instantiations of products of lambdas and thetas.

    With ``max_vars``: max over those variables' states of the sum over the others (a max-product
    circuit with the sums below the maxima, as a constrained elimination order builds).
    """
    ops: list[int] = []
    kids: list[tuple[int, ...]] = []
    ind: dict[int, tuple[int, int]] = {}
    params: dict[int, tuple[Fraction, tuple]] = {}

    def node(op, children=()):
        ops.append(int(op))
        kids.append(tuple(children))
        return len(ops) - 1

    lam = {}
    for v, var in enumerate(model.variables):
        for s in range(var.card):
            lam[v, s] = node(Op.INDICATOR)
            ind[lam[v, s]] = (v, s)
    theta: dict[Fraction, int] = {}
    for v, var in enumerate(model.variables):
        for r, row in enumerate(var.cpt):
            for s, x in enumerate(row):
                if x not in theta:
                    theta[x] = node(Op.PARAM)
                    params[theta[x]] = (x, ())
                i = theta[x]
                params[i] = (x, params[i][1] + ((v, r, s),))
    index = {n: i for i, n in enumerate(model.names)}
    terms: dict[tuple, list[int]] = {}
    for states in itertools.product(*(range(v.card) for v in model.variables)):
        factors = []
        for v, var in enumerate(model.variables):
            row = 0
            for par in var.parents:
                row = row * model[par].card + states[index[par]]
            factors += [lam[v, states[v]], theta[var.cpt[row][states[v]]]]
        key = tuple(states[v] for v in max_vars)
        terms.setdefault(key, []).append(node(Op.MUL, factors))
    sums = [node(Op.ADD, t) for _, t in sorted(terms.items())]
    root = node(Op.MAX, sums) if max_vars else sums[0]
    names = model.names
    states = [v.states for v in model.variables]
    return make_circuit(ops, kids, ind, params, root, names, states).check()
