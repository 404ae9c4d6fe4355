"""Relative error bounds of float32 and bfp32 over the C evaluator's operation sequence (docs/fixed-point.md).

**Relative error (float32, bfp32).** Each rounding multiplies by (1 + delta), |delta| <= u; a count k
per intermediate (mul: ka + kb + 1, add: max(ka, kb) + 1, an exact 0/ONE factor adds none) bounds the
computed value within [(1-u)^k, (1+u)^k] times the exact one. The posterior ratio then lies in
[(1-u)^kd / (1+u)^kf, (1+u)^kd / (1-u)^kf] times P, plus the division's rounding. That holds for every
evidence set, with no floor, provided no result underflows: :func:`relative_counts` also propagates a
lower bound on every nonzero exact value (mul: product, add: minimum) and checks the float32 normal
range (and the bfp32 exponent range). When float32 can underflow, every operation also gets an
absolute error <= 2^-150 (half the smallest subnormal), propagated like ProbLP's absolute rule, and
the posterior bound then needs a floor: the P(e) at which those terms add <= 1/1024 of the relative
bound (about 1e-35 on the rover). The float32 runtime flags f below that floor (``floor_raw``: the bits
of the least binary32 value >= it), so no posterior outside the bound goes unflagged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.tables.emulate import FlatCircuit, mul_others, upward_fold
from iswhm_dsl.targets.base import Target
from iswhm_dsl.verify.analysis.dyadic import up

_IND, _PARAM, _ADD = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD)


@dataclass
class RelCounts:
    """Rounding counts of f and of every node's derivative; the smallest log2 of a computed nonzero."""

    k_f: int
    k_d: list[int]
    min_log2: float                 # lower bound on log2 of every nonzero intermediate (computed)
    min_log2_node: int
    u: Fraction
    a_f: Fraction = Fraction(0)     # float32: absolute (underflow) error bound of f
    a_d: list = field(default_factory=list)   # ... and of every node's derivative


def relative_counts(circuit: Circuit, target: Target, served=None) -> RelCounts:
    """Rounding counts (and, for float32, absolute underflow terms) of every intermediate.

    Each record is (k, exact01, log2 lower bound of a nonzero exact value, M, a): the computed value
    is exact * rho + alpha with rho in [(1-u)^k, (1+u)^k] and |alpha| <= a, M >= the exact value.
    Below float32's normal range an operation rounds with an absolute error <= 2^-150 (``a``); bfp32
    has no such range inside its exponent bounds (a = 0).
    """
    plan = FlatCircuit(circuit, target, served)
    u = target.unit_roundoff_add
    eta = target.subnormal_abs_error
    shrink = math.log2(1 - float(u)) * (1 + 1e-9)        # log2(1-u), rounded down
    n = plan.n
    worst = [math.inf, -1]
    grow: dict[int, Fraction] = {}

    def g(k: int) -> Fraction:
        if k not in grow:
            grow[k] = up((1 + u) ** k)
        return grow[k]

    def seen(node, rec):
        k, lg = rec[0], rec[2]
        if lg is not None:
            low = lg + k * shrink - 1e-9
            if low < worst[0]:
                worst[0], worst[1] = low, node

    def mul(a, b, node):
        ka, xa, la, Ma, aa = a
        kb, xb, lb, Mb, ab = b
        lg = None if la is None or lb is None else la + lb
        if xa:
            return (kb, xb, lg, Mb, ab)
        if xb:
            return (ka, False, lg, Ma, aa)
        alpha = Fraction(0)
        if eta:
            alpha = up((Ma * g(ka) * ab + Mb * g(kb) * aa + aa * ab) * (1 + u) + eta)
        out = (ka + kb + 1, False, lg, up(Ma * Mb), alpha)
        seen(node, out)
        return out

    def add(a, b, node):
        lg = min((x for x in (a[2], b[2]) if x is not None), default=None)
        alpha = up((a[4] + b[4]) * (1 + u) + eta) if eta else Fraction(0)
        out = (max(a[0], b[0]) + 1, False, lg, up(a[3] + b[3]), alpha)
        seen(node, out)
        return out

    val: list = [None] * n
    for i in range(n):
        o = plan.op[i]
        if o == _IND:
            val[i] = (0, True, 0.0, Fraction(1), Fraction(0))
        elif o == _PARAM:
            theta = circuit.param_exact[i]
            exact = target.to_fraction(plan.param[i]) == theta
            alpha = eta if 0 < theta < Fraction(2) ** -126 else Fraction(0)
            val[i] = (0 if exact else 1, theta in (0, 1), math.log2(theta) if theta > 0 else None, up(theta), alpha)
            seen(i, val[i])
        else:
            val[i] = upward_fold(plan.kids[i], val.__getitem__,
                                 lambda a, b, i=i, o=o: add(a, b, i) if o == _ADD else mul(a, b, i))
    dv: list = [None] * n
    dv[plan.root] = (0, True, 0.0, Fraction(1), Fraction(0))

    def accumulate(c, term, node):
        dv[c] = term if dv[c] is None else add(dv[c], term, node)

    for i in range(n - 1, -1, -1):
        pos = plan.need_pos[i]
        if not pos or dv[i] is None:
            continue
        kids, di = plan.kids[i], dv[i]
        if plan.op[i] == _ADD or len(kids) == 1:
            for j in pos:
                accumulate(kids[j], di, i)
            continue
        for j, other in zip(pos, mul_others(kids, pos, val, lambda a, b, i=i: mul(a, b, i))):
            accumulate(kids[j], mul(di, other, i), i)
    k_d = [x[0] if x is not None else 0 for x in dv]
    a_d = [x[4] if x is not None else Fraction(0) for x in dv]
    return RelCounts(val[plan.root][0], k_d, worst[0], worst[1], u, val[plan.root][4], a_d)


def underflow_extra(target: Target, counts: RelCounts, node: int, p: Fraction) -> Fraction:
    """float32: the posterior error the absolute (underflow) terms add when P(e) >= p."""
    u = target.unit_roundoff
    k_d, k_f = counts.k_d[node], counts.k_f
    a_d, a_f = counts.a_d[node], counts.a_f
    R = (1 + u) ** k_d / (1 - u) ** k_f
    den = p * (1 - u) ** k_f - a_f
    if den <= 0:
        return Fraction(1)
    return up((a_d + R * a_f) / den * (1 + u) + target.subnormal_abs_error)


def underflow_floor(target: Target, counts: RelCounts, node: int, budget: Fraction) -> Fraction:
    """Smallest P(e) at which :func:`underflow_extra` is <= ``budget`` (> 2^-150)."""
    u = target.unit_roundoff
    k_d, k_f = counts.k_d[node], counts.k_f
    R = (1 + u) ** k_d / (1 - u) ** k_f
    a_d, a_f = counts.a_d[node], counts.a_f
    return up(((a_d + R * a_f) * (1 + u) / (budget - target.subnormal_abs_error) + a_f) / (1 - u) ** k_f)


def relative_posterior_bound(target: Target, k_d: int, k_f: int) -> Fraction:
    """|P~ - P| for every evidence set with P(e) > 0 (P <= 1), including the division's rounding."""
    u = target.unit_roundoff_add
    hi = (1 + u) ** k_d / (1 - u) ** k_f
    lo = (1 - u) ** k_d / (1 + u) ** k_f
    if target.division_truncates:
        lo = lo * (1 - Fraction(1, 1 << 31))          # truncating division, then Q1.31 rounding
        rel = max(hi - 1, 1 - lo)
        return min(Fraction(1), up(rel + Fraction(1, 1 << 32)))
    hi, lo = hi * (1 + u), lo * (1 - u)                 # float32 division rounds once
    return min(Fraction(1), up(max(hi - 1, 1 - lo)))


def underflow_free(target: Target, counts: RelCounts) -> bool:
    """Whether every nonzero intermediate stays in the range where the relative model holds."""
    return counts.min_log2 >= target.min_normal_log2
