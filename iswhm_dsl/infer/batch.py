"""Many evidence sets at once: the level passes of :mod:`levels` on value arrays of shape rows x B.

Cases are processed in blocks of ``block`` columns so the working set stays in cache; the results
are plain arrays (one row per case, one column per (variable, state) in model order), which is what
makes 10^5 cases per second reachable — building a dict per case would cost more than the passes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iswhm_dsl.infer import levels
from iswhm_dsl.infer.levels import Plan

DEFAULT_BLOCK = 64
WORK_ELEMENTS = 16 * 1024 * 1024      # cap on rows x block of one value array (128 MiB of float64)


@dataclass(frozen=True)
class BatchArrays:
    """P(e) per case (N,), and lambda / df/dlambda / posterior per case and column (N, columns)."""

    evidence_probability: np.ndarray
    lam: np.ndarray
    derivative: np.ndarray

    @property
    def posterior(self) -> np.ndarray:
        """lambda * df/dlambda / P(e); NaN rows where P(e) = 0."""
        f = self.evidence_probability[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(f > 0, self.lam * self.derivative / np.where(f > 0, f, 1.0), np.nan)


def evaluate_batch(plan: Plan, observed: np.ndarray, block: int = DEFAULT_BLOCK) -> BatchArrays:
    """All posteriors for ``observed`` (N, n_vars) state indices (-1 = unobserved)."""
    observed = np.asarray(observed, dtype=np.int64)
    n_cases = observed.shape[0]
    block = max(1, min(block, WORK_ELEMENTS // max(plan.rows, 1)))
    cols = plan.col_nodes
    pe = np.empty(n_cases, dtype=np.float64)
    lam = np.empty((n_cases, cols.size), dtype=np.float64)
    der = np.empty((n_cases, cols.size), dtype=np.float64)
    x = plan.empty(block)
    d = np.empty((plan.n, block), dtype=np.float64)
    scratch = np.empty((plan.wide_child.size, block), dtype=np.float64)
    for lo in range(0, n_cases, block):
        hi = min(lo + block, n_cases)
        chunk = observed[lo:hi]
        if hi - lo < block:
            chunk = np.vstack([chunk, np.full((block - (hi - lo), observed.shape[1]), -1, dtype=np.int64)])
        levels.set_indicators(plan, x, chunk)
        levels.upward(plan, x)
        levels.downward(plan, x, d, scratch)
        pe[lo:hi] = x[plan.root, : hi - lo]
        lam[lo:hi] = x[cols, : hi - lo].T
        der[lo:hi] = d[cols, : hi - lo].T
    return BatchArrays(pe, lam, der)
