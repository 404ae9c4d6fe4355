"""Independent oracles for compiler tests: exact up/down passes, brute-force joints, random networks.

Deliberately naive (dicts and Fractions, one node at a time) so they share nothing with the
compiler or the runtime evaluators they check.
"""
from __future__ import annotations

import itertools
from fractions import Fraction

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.model import Model, Variable


def indicator_values(circuit: Circuit, evidence: dict[int, int]) -> dict[tuple[int, int], Fraction]:
    """lambda(e): 1 for states consistent with the evidence (var index -> state index), else 0."""
    return {(v, s): Fraction(int(v not in evidence or evidence[v] == s))
            for v, states in enumerate(circuit.var_states) for s in range(len(states))}


def exact_values(circuit: Circuit, lam: dict[tuple[int, int], Fraction]) -> list[Fraction]:
    """Value of every node in exact arithmetic (forward loop over the topological order)."""
    vals: list[Fraction] = []
    for i in range(circuit.n_nodes):
        op = int(circuit.op[i])
        kids = [vals[c] for c in circuit.children_of(i).tolist()]
        if op == Op.INDICATOR:
            vals.append(lam[(int(circuit.ind_var[i]), int(circuit.ind_state[i]))])
        elif op == Op.PARAM:
            vals.append(circuit.param_exact[i])
        elif op == Op.ADD:
            vals.append(sum(kids, Fraction(0)))
        elif op == Op.MUL:
            p = Fraction(1)
            for k in kids:
                p *= k
            vals.append(p)
        else:
            vals.append(max(kids))
    return vals


def exact_value(circuit: Circuit, evidence: dict[int, int]) -> Fraction:
    return exact_values(circuit, indicator_values(circuit, evidence))[circuit.root]


def exact_derivatives(circuit: Circuit, evidence: dict[int, int]) -> dict[tuple[int, int], Fraction]:
    """d f / d lambda for every indicator, by a reversed loop (reverse mode, no division)."""
    lam = indicator_values(circuit, evidence)
    vals = exact_values(circuit, lam)
    grad = [Fraction(0)] * circuit.n_nodes
    grad[circuit.root] = Fraction(1)
    for i in reversed(range(circuit.n_nodes)):
        op = int(circuit.op[i])
        kids = circuit.children_of(i).tolist()
        if op == Op.ADD:
            for c in kids:
                grad[c] += grad[i]
        elif op == Op.MUL:
            for k, c in enumerate(kids):
                others = Fraction(1)
                for j, d in enumerate(kids):
                    if j != k:
                        others *= vals[d]
                grad[c] += grad[i] * others
    return {(int(circuit.ind_var[i]), int(circuit.ind_state[i])): grad[i]
            for i in range(circuit.n_nodes) if circuit.op[i] == Op.INDICATOR}


def joint_table(model: Model) -> dict[tuple[int, ...], Fraction]:
    """Every full assignment (state indices in model order) with its exact probability."""
    index = {v.name: i for i, v in enumerate(model.variables)}
    out = {}
    for assign in itertools.product(*(range(v.card) for v in model.variables)):
        p = Fraction(1)
        for i, v in enumerate(model.variables):
            row = 0
            for parent in v.parents:
                row = row * model[parent].card + assign[index[parent]]
            p *= v.cpt[row][assign[i]]
        out[assign] = p
    return out


def brute_probability(joint, evidence: dict[int, int]) -> Fraction:
    return sum((p for a, p in joint.items() if all(a[v] == s for v, s in evidence.items())), Fraction(0))


def brute_max(joint, evidence: dict[int, int], max_vars: list[int]) -> Fraction:
    """max over max_vars of the sum over the other variables of the joint, given evidence (MAP)."""
    best: dict[tuple[int, ...], Fraction] = {}
    for a, p in joint.items():
        if all(a[v] == s for v, s in evidence.items()):
            key = tuple(a[v] for v in max_vars)
            best[key] = best.get(key, Fraction(0)) + p
    return max(best.values(), default=Fraction(0))


def chain(*specs) -> Model:
    """Model from (name, states, parents, rows) tuples with rows given as strings or numbers."""
    variables = []
    for name, states, parents, rows in specs:
        cpt = tuple(tuple(Fraction(x) for x in row) for row in rows)
        variables.append(Variable(name, tuple(states), tuple(parents), cpt))
    return Model(tuple(variables)).check()


def random_model(draw, st, max_vars: int = 6, max_card: int = 3, max_parents: int = 3) -> Model:
    """A random valid network drawn with hypothesis: zeros, ones and repeated rows are common."""
    n = draw(st.integers(1, max_vars))
    cards = [draw(st.integers(1, max_card)) for _ in range(n)]
    variables = []
    for i in range(n):
        parents = draw(st.lists(st.integers(0, i - 1), max_size=min(i, max_parents), unique=True)) if i else []
        rows = []
        n_rows = 1
        for p in parents:
            n_rows *= cards[p]
        for r in range(n_rows):
            if rows and draw(st.integers(0, 3)) == 0:
                rows.append(rows[draw(st.integers(0, len(rows) - 1))])   # repeated row: local structure
                continue
            kind = draw(st.integers(0, 4))
            if kind == 0:  # deterministic row
                hot = draw(st.integers(0, cards[i] - 1))
                rows.append(tuple(Fraction(int(s == hot)) for s in range(cards[i])))
            else:
                weights = [draw(st.integers(0 if kind == 1 else 1, 4)) for _ in range(cards[i])]
                if sum(weights) == 0:
                    weights[0] = 1
                total = sum(weights)
                rows.append(tuple(Fraction(w, total) for w in weights))
        variables.append(Variable(f"X{i}", tuple(f"s{k}" for k in range(cards[i])),
                                  tuple(f"X{p}" for p in parents), tuple(rows)))
    return Model(tuple(variables)).check()
