"""Reference evaluator of the network polynomial over GF(p): plain variable elimination.

Written independently of the compiler (it does not import ``iswhm_dsl.ac.compiler``): the
network polynomial f(lambda, theta) = sum_x prod_i lambda_{x_i} theta_{x_i | u_i} (the paper's
Table 1) is evaluated at given field points by multiplying, per variable, the factor
lambda_i(x_i) * theta_i(x_i | u_i) and summing variables out in a greedy order (the cheapest of
min-degree, min-weight and min-fill, or the order the circuit file records if that is cheaper). Every
table carries a leading batch axis so all trials run in one elimination.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iswhm_dsl.model import Model


MAX_FACTOR = 1 << 22      # entries of the largest intermediate factor the reference accepts


class TooLarge(Exception):
    """An intermediate factor would exceed the size limit."""


@dataclass
class Factor:
    vars: tuple[int, ...]       # variable indices, one axis each after the batch axis
    table: np.ndarray           # shape (batch, card(vars[0]), ...)


def _moral(model: Model) -> list[set[int]]:
    idx = {v.name: i for i, v in enumerate(model.variables)}
    adj: list[set[int]] = [set() for _ in model.variables]
    for i, v in enumerate(model.variables):
        fam = [i] + [idx[p] for p in v.parents]
        for a in fam:
            adj[a].update(b for b in fam if b != a)
    return adj


def greedy_order(model: Model, heuristic: str) -> list[int]:
    """Greedy elimination order on the moral graph: ``degree``, ``weight`` (cluster size) or ``fill``."""
    adj = _moral(model)
    card = [v.card for v in model.variables]
    alive = set(range(len(card)))
    order = []
    while alive:
        def cost(x: int) -> tuple:
            size = card[x]
            for y in adj[x]:
                size *= card[y]
            if heuristic == "fill":
                nb = list(adj[x])
                fill = sum(1 for a in range(len(nb)) for b in range(a + 1, len(nb)) if nb[b] not in adj[nb[a]])
                return (fill, size, x)
            if heuristic == "weight":
                return (size, len(adj[x]), x)
            return (len(adj[x]), size, x)
        x = min(alive, key=cost)
        order.append(x)
        nb = adj[x]
        for a in nb:
            adj[a].discard(x)
            adj[a].update(b for b in nb if b != a)
        alive.discard(x)
        adj[x] = set()
    return order


def order_cost(model: Model, order: list[int]) -> tuple[int, int]:
    """(largest factor, total factor entries) that eliminating in ``order`` creates."""
    adj = _moral(model)
    card = [v.card for v in model.variables]
    biggest = total = 0
    for x in order:
        size = card[x]
        for y in adj[x]:
            size *= card[y]
        biggest = max(biggest, size)
        total += size
        nb = adj[x]
        for a in nb:
            adj[a].discard(x)
            adj[a].update(b for b in nb if b != a)
        adj[x] = set()
    return biggest, total


def elimination_order(model: Model, hints: tuple[list[int], ...] = ()) -> list[int]:
    """The cheapest of three greedy orders (min-degree, min-weight, min-fill) and any ``hints``.

    A hint may be the order the circuit file records: an order only schedules the sums, it cannot
    change the value VE computes, so using it keeps the reference independent of the compiler.
    """
    n = len(model.variables)
    candidates = [greedy_order(model, h) for h in ("degree", "weight", "fill")]
    candidates += [list(h) for h in hints if sorted(h) == list(range(n))]
    return min(candidates, key=lambda o: order_cost(model, o))


def _align(f: Factor, target: tuple[int, ...]) -> np.ndarray:
    """View of f's table with axes ordered as ``target`` (missing axes of size 1)."""
    perm = [0] + [1 + f.vars.index(v) for v in target if v in f.vars]
    t = f.table.transpose(perm)
    shape = [t.shape[0]]
    k = 1
    for v in target:
        if v in f.vars:
            shape.append(t.shape[k])
            k += 1
        else:
            shape.append(1)
    return t.reshape(shape)


def network_polynomial(model: Model, lam: list[np.ndarray], theta: list[np.ndarray], p: int, batch: int,
                       max_factor: int = MAX_FACTOR, order: list[int] | None = None) -> np.ndarray:
    """f(lambda, theta) over GF(p) for each point of the batch.

    ``lam[i]``: array (batch, card_i) of indicator values of variable i; ``theta[i]``: array
    (batch, rows_i, card_i) of its CPT entries. Returns an array (batch,) of field elements.
    """
    from iswhm_dsl.verify.analysis.field import arith

    ar = arith(p)
    lam = [np.asarray(a).astype(ar.dtype) for a in lam]
    theta = [np.asarray(t).astype(ar.dtype) for t in theta]
    idx = {v.name: i for i, v in enumerate(model.variables)}
    card = [v.card for v in model.variables]
    factors: list[Factor] = []
    for i, v in enumerate(model.variables):
        pa = tuple(idx[p_] for p_ in v.parents)
        shape = (batch,) + tuple(card[q] for q in pa) + (card[i],)
        t = ar.mul(theta[i].reshape(shape), lam[i].reshape((batch,) + (1,) * len(pa) + (card[i],)))
        factors.append(Factor(pa + (i,), t))
    for x in (order if order is not None else elimination_order(model)):
        touching = [f for f in factors if x in f.vars]
        if not touching:
            continue
        factors = [f for f in factors if x not in f.vars]
        scope = tuple(sorted({v for f in touching for v in f.vars}))
        size = 1
        for v in scope:
            size *= card[v]
        if size > max_factor:
            raise TooLarge(f"eliminating {model.variables[x].name!r} needs a factor of {size} entries "
                           f"(limit {max_factor})")
        prod = _align(touching[0], scope)
        for f in touching[1:]:
            prod = ar.mul(prod, _align(f, scope))
        prod = np.broadcast_to(prod, (batch,) + tuple(card[v] for v in scope))
        summed = ar.sum_axis(prod, 1 + scope.index(x))
        factors.append(Factor(tuple(v for v in scope if v != x), summed))
    out = np.ones(batch, dtype=ar.dtype)
    for f in factors:            # all scopes are empty now
        out = ar.mul(out, f.table.reshape(batch))
    return out
