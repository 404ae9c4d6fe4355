"""Soft (virtual) evidence: a likelihood per state of a variable instead of one observed state.

A likelihood vector ``[l_1, ..., l_k]`` on X multiplies the joint by ``l(x)`` (pgmpy's virtual
evidence: a virtual child of X observed, with P(child | x) proportional to ``l(x)``). In the circuit
it is simply the value of X's indicators: lambda_x = l(x) instead of 0/1, so one upward and one
downward pass give P(e) = sum_x P(x, e) l(x), every posterior (lambda * df/dlambda / f, X's own
included) and the retracted marginals P(x, e - X) as for hard evidence.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np

from iswhm_dsl.errors import IswhmError


def likelihoods(model, soft: Mapping[str, Sequence], observed: np.ndarray) -> dict[int, np.ndarray]:
    """Variable index -> likelihood array, validated (E460): one finite number >= 0 per state, not
    all zero, on a variable that is neither clamped nor observed."""
    out = {}
    for name, values in soft.items():
        if name not in model:
            raise IswhmError.at("E450", f"unknown variable {name!r} in the evidence")
        var = model[name]
        v = model.index(name)
        try:
            w = np.array([float(x) for x in values], dtype=np.float64)
        except (TypeError, ValueError):
            raise IswhmError.at("E460", f"soft evidence on {name!r} must be numbers, found {list(values)!r}") from None
        if len(w) != var.card:
            raise IswhmError.at("E460", f"soft evidence on {name!r} has {len(w)} numbers for {var.card} states",
                                hint="one likelihood per state: " + ", ".join(var.states))
        if not all(math.isfinite(x) and x >= 0 for x in w) or not w.any():
            raise IswhmError.at("E460", f"soft evidence on {name!r} must be finite numbers >= 0, not all 0")
        if observed[v] >= 0:
            raise IswhmError.at("E460", f"{name!r} is clamped to {var.states[int(observed[v])]!r}: it cannot "
                                "also take soft evidence")
        out[v] = w
    return out


def evaluate_soft(plan, observed: np.ndarray,
                  weights: Mapping[int, np.ndarray]) -> tuple[float, np.ndarray, np.ndarray]:
    """As :func:`iswhm_dsl.infer.levels.evaluate`, with the indicators of the ``weights``' variables
    set to their likelihoods."""
    from iswhm_dsl.infer.levels import downward, set_indicators, upward

    x = plan.empty()
    set_indicators(plan, x, np.asarray(observed, dtype=np.int64))
    for v, w in weights.items():
        x[plan.col_nodes[plan.col_offsets[v]:plan.col_offsets[v + 1]]] = w
    upward(plan, x)
    d = downward(plan, x)
    return float(x[plan.root]), x[plan.col_nodes], d[plan.col_nodes]
