"""Refuse a compile that cannot fit, in time proportional to the part of the model it looks at.

The compiler ranks many elimination orders (each a full greedy pass, quadratic in the cluster
width) before its own E401 check, which on a 60x60 grid takes minutes. This guard runs the two
cheap greedy orders (min-degree, min-fill) over the moral graph and stops each as soon as one
cluster's table, times 3 (its products and the sum out: the least the compiler's own per-step
prediction ``size * (factors + 2)`` can be), passes the limit. Only when both orders pass it is the
compile refused (E401 at the spec's path) — before any order is ranked or node built.
"""
from __future__ import annotations

import heapq

from iswhm_dsl.errors import CircuitError, Span


def _moral(model) -> list[set[int]]:
    adj: list[set[int]] = [set() for _ in model.variables]
    for v, var in enumerate(model.variables):
        fam = [model.index(p) for p in var.parents if p in model] + [v]
        for a in fam:
            adj[a].update(u for u in fam if u != a)
    return adj


def _score(kind: str, v: int, g: list[set[int]]) -> int:
    if kind == "min-degree":
        return len(g[v])
    nb = list(g[v])
    return sum(1 for i, a in enumerate(nb) for b in nb[i + 1:] if b not in g[a])


def first_oversized_step(model, kind: str, limit: int) -> tuple[int, int] | None:
    """(variable index, predicted cost) of the first step of the ``kind`` greedy order whose cost passes
    ``limit``, or None when the whole order stays within it."""
    cards = [v.card for v in model.variables]
    g = _moral(model)
    version = [0] * len(g)
    heap = [(_score(kind, v, g), v, 0) for v in range(len(g))]
    heapq.heapify(heap)
    done = [False] * len(g)
    while heap:
        _s, v, ver = heapq.heappop(heap)
        if done[v] or ver != version[v]:
            continue
        done[v] = True
        nb = g[v]
        size = cards[v]
        for u in nb:
            size *= cards[u]
            if 3 * size > limit:
                return v, 3 * size
        for u in nb:
            g[u].discard(v)
            g[u] |= nb
            g[u].discard(u)
        g[v] = set()
        for u in nb:       # only the neighbours are re-scored (lazy min-fill): cheap, and a guard needs no more
            if not done[u]:
                version[u] += 1
                heapq.heappush(heap, (_score(kind, u, g), u, version[u]))
    return None


def check_size(model, max_edges: int | None) -> None:
    """E401 (at the model's file) when both cheap elimination orders predict a step over ``max_edges``."""
    if max_edges is None or not model.variables:
        return
    found = []
    for kind in ("min-degree", "min-fill"):
        found.append(first_oversized_step(model, kind, max_edges))
        if found[-1] is None:
            return
    if all(found):
        v, cost = min(found, key=lambda f: f[1])
        raise CircuitError.at("E401", f"compile would need more than {cost:,} edges (eliminating "
                              f"{model.variables[v].name!r}), over --max-edges {max_edges:,}",
                              Span(model.source or "<model>"),
                              "try a different --heuristic; the graph may be too densely connected for an exact circuit: split it "
                              "or raise --max-edges")
