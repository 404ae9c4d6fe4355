"""The network polynomial and the circuit polynomial as exact sympy polynomials (the paper's Table 1).

``sum_x prod_i lambda_{x_i} theta_{x_i|u_i}``: one term per instantiation x of all variables (a row of
Table 1). Indicators are always symbols; CPT entries are symbols ("theta mode") or their exact values
("value mode"). Polynomials use sympy's sparse ring over QQ, so building and comparing them is an
exact expansion. Which entries may be symbols is decided by :func:`free_entries`.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.model import Model


def lambda_name(var: str, state: str) -> str:
    return f"lambda[{var}={state}]"


def theta_name(model: Model, v: int, row: int, s: int) -> str:
    var = model.variables[v]
    given = ""
    if var.parents:
        cfg = list(itertools.islice(model.parent_configs(var), row, row + 1))[0]
        given = "|" + ",".join(f"{p}={x}" for p, x in zip(var.parents, cfg))
    return f"theta[{var.name}={var.states[s]}{given}]"


def joint_size(model: Model) -> int:
    size = 1
    for v in model.variables:
        size *= v.card
    return size


def free_entries(circuit, model: Model) -> set[tuple[int, int, int]]:
    """CPT entries that can be independent symbols on both sides.

    An entry is free when at least one PARAM node stands for it and every PARAM node that stands for
    it stands for it alone (a node shared by several equal entries forces their exact value).
    Entries no PARAM stands for (pruned zeros, folded ones) keep their exact value.
    """
    from iswhm_dsl.ac.circuit import Op

    alone: dict[tuple[int, int, int], bool] = {}
    for i in np.flatnonzero(circuit.op == Op.PARAM):
        entries = circuit.param_entries[int(i)]
        for e in entries:
            alone[e] = alone.get(e, True) and len(entries) == 1
    valid = set()
    for (v, r, s), ok in alone.items():
        if ok and 0 <= v < len(model.variables) and 0 <= r < len(model.variables[v].cpt) \
                and 0 <= s < model.variables[v].card:
            valid.add((v, r, s))
    return valid


@dataclass
class Ring:
    """A sympy polynomial ring over QQ with one generator per indicator and per free entry."""

    ring: object
    lam: dict[tuple[int, int], int]            # (var, state) -> generator index
    theta: dict[tuple[int, int, int], int]     # free entry -> generator index

    @classmethod
    def build(cls, model: Model, free: set[tuple[int, int, int]]) -> "Ring":
        from sympy import QQ
        from sympy.polys.rings import ring

        names, lam, theta = [], {}, {}
        for v, var in enumerate(model.variables):
            for s, st in enumerate(var.states):
                lam[(v, s)] = len(names)
                names.append(lambda_name(var.name, st))
        for e in sorted(free):
            theta[e] = len(names)
            names.append(theta_name(model, *e))
        R = ring(names, QQ)[0] if names else None
        return cls(R, lam, theta)

    def gen(self, k: int):
        return self.ring.gens[k]

    def const(self, x: Fraction):
        from sympy import QQ

        x = Fraction(x)
        return self.ring(QQ(x.numerator, x.denominator))


def network_poly(model: Model, R: Ring):
    """The network polynomial as a ring element: one monomial per joint instantiation (Table 1 row).

    The joint is enumerated depth-first in variable order (an explicit stack, no recursion) with the
    exponent vector and the product of exact coefficients kept incrementally along the path.
    """
    from sympy import QQ

    n_gens = len(R.ring.gens)
    variables = model.variables
    n = len(variables)
    cards = [v.card for v in variables]
    idx = {v.name: i for i, v in enumerate(variables)}
    parents = [[idx[p] for p in v.parents] for v in variables]
    if n == 0:
        return R.ring(1)
    terms: dict[tuple[int, ...], object] = {}
    exps = [0] * n_gens
    x = [0] * n
    coeff = [Fraction(1)] * (n + 1)          # coeff[i]: product of the fixed entries of variables < i
    added: list[tuple[int, ...]] = [()] * n   # generator indices variable i added to exps
    stack = [(0, s) for s in reversed(range(cards[0]))]
    while stack:
        i, s = stack.pop()
        for k in range(i, n):                 # undo what variables >= i added on the previous path
            for g in added[k]:
                exps[g] -= 1
            added[k] = ()
        x[i] = s
        var = variables[i]
        row = 0
        for q in parents[i]:
            row = row * cards[q] + x[q]
        gens = [R.lam[(i, s)]]
        c = coeff[i]
        e = (i, row, s)
        if e in R.theta:
            gens.append(R.theta[e])
        else:
            c = c * var.cpt[row][s]
        if c == 0:
            continue
        for g in gens:
            exps[g] += 1
        added[i] = tuple(gens)
        coeff[i + 1] = c
        if i + 1 < n:
            stack.extend((i + 1, t) for t in reversed(range(cards[i + 1])))
        else:
            key = tuple(exps)
            q = QQ(c.numerator, c.denominator)
            terms[key] = terms[key] + q if key in terms else q
    return R.ring.from_dict(terms) if terms else R.ring(0)


class TooManyTerms(Exception):
    """A node's expansion exceeded the term cap (the exact path gives up; identity testing takes over)."""


def circuit_poly(circuit, R: Ring, term_cap: int):
    """The circuit's polynomial, expanded bottom-up in topological order (no recursion).

    PARAM nodes standing for one free entry become that entry's symbol; others their exact value.
    """
    from iswhm_dsl.ac.circuit import Op
    from iswhm_dsl.tables.emulate import upward_fold

    n = circuit.n_nodes
    offs, ch = circuit.offsets.tolist(), circuit.children.tolist()
    ops = circuit.op.tolist()
    IND, PAR, ADD, MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)
    uses = [0] * n
    for k in ch:
        uses[k] += 1
    vals: list = [None] * n
    for i in range(n):
        o = ops[i]
        if o == IND:
            vals[i] = R.gen(R.lam[(int(circuit.ind_var[i]), int(circuit.ind_state[i]))])
            continue
        if o == PAR:
            ent = circuit.param_entries[i]
            if len(ent) == 1 and ent[0] in R.theta:
                vals[i] = R.gen(R.theta[ent[0]])
            else:
                vals[i] = R.const(circuit.param_exact[i])
            continue
        kids = ch[offs[i]:offs[i + 1]]
        if o not in (ADD, MUL):
            raise ValueError(f"node {i}: {Op(o).name} cannot be expanded as a polynomial")

        def step(a, b, i=i, o=o):
            out = a * b if o == MUL else a + b
            if len(out) > term_cap:
                raise TooManyTerms(f"node {i} expands to more than {term_cap} terms")
            return out

        vals[i] = upward_fold(kids, vals.__getitem__, step)
        for k in kids:
            uses[k] -= 1
            if uses[k] == 0 and k != circuit.root:
                vals[k] = None
    return vals[circuit.root]


def decode_monomial(model: Model, R: Ring, monom: tuple[int, ...]) -> str:
    """Human text for a monomial: the joint instantiation its indicators spell, plus its thetas."""
    by_gen = {k: key for key, k in R.lam.items()}
    parts = []
    for k, e in enumerate(monom):
        if e and k in by_gen:
            v, s = by_gen[k]
            var = model.variables[v]
            parts.append(f"{var.name}={var.states[s]}" + (f"^{e}" if e > 1 else ""))
    th = {k: key for key, k in R.theta.items()}
    extra = [theta_name(model, *th[k]) + (f"^{e}" if e > 1 else "") for k, e in enumerate(monom) if e and k in th]
    return ", ".join(parts) + ("; " + " ".join(extra) if extra else "")


def table1_rows(model: Model):
    """Table 1 of the paper for any model: (instantiation dict, sympy term with theta symbols)."""
    import sympy

    cards = [v.card for v in model.variables]
    idx = {v.name: i for i, v in enumerate(model.variables)}
    out = []
    for x in itertools.product(*(range(c) for c in cards)):
        term = sympy.Integer(1)
        for v, var in enumerate(model.variables):
            row = 0
            for p in var.parents:
                row = row * cards[idx[p]] + x[idx[p]]
            term *= sympy.Symbol(lambda_name(var.name, var.states[x[v]])) * sympy.Symbol(theta_name(model, v, row, x[v]))
        out.append(({var.name: var.states[x[v]] for v, var in enumerate(model.variables)}, term))
    return out
