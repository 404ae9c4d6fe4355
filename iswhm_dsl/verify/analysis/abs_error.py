"""Absolute error bounds of the q formats over the C evaluator's operation sequence (docs/fixed-point.md).

**Absolute error (q formats; ProbLP).** For each intermediate x: M(x) >= max over evidence of the
exact value (exact arithmetic at all-ONE, rounded up) and e(x) >= |computed - exact| for every
evidence set. mul: e = Ma*eb + Mb*ea + ea*eb + 2^-(F+1) (``q-mul-round``), except that a factor that
is exactly 0 or ONE (an indicator, a parameter 0 or 1) makes the product exact; add: e = ea + eb
(``q-add-exact``); parameter: its exact conversion error (<= 2^-(F+1)). Posterior of slot x at
P(e) >= p: |P~ - P| <= (e_d + P*e_f)/(p - e_f) + 2^-(F+1) (``q-div-round``), with P <= 1.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.tables.emulate import FlatCircuit, mul_others, upward_fold
from iswhm_dsl.targets.q import FixedTarget
from iswhm_dsl.verify.analysis.dyadic import up

_IND, _PARAM, _ADD = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD)


@dataclass
class AbsErrors:
    """e_f bounds |f~ - P(e)|; e_d[node] bounds |d~ - df/dv| for every node; r_div the division rounding."""

    e_f: Fraction
    e_d: list[Fraction]
    r_div: Fraction


def _add_abs(a, b):
    """(M, e, exact01) of a sum (q addition is exact: the errors add)."""
    return (up(a[0] + b[0]), a[1] + b[1], False)


def _mul_abs(a, b, r):
    """(M, e, exact01) of a product from its operands' (M, e, exact01)."""
    Ma, ea, xa = a
    Mb, eb, xb = b
    if xa:
        return (Mb, eb, xb)
    if xb:
        return (Ma, ea, False)
    return (up(Ma * Mb), up(Ma * eb + Mb * ea + ea * eb + r), False)


def fixed_abs_errors(circuit: Circuit, target: FixedTarget, served=None) -> AbsErrors:
    plan = FlatCircuit(circuit, target, served)
    r = Fraction(1, 1 << (target.frac_bits + 1))
    n = plan.n
    val: list = [None] * n
    for i in range(n):
        o = plan.op[i]
        if o == _IND:
            val[i] = (Fraction(1), Fraction(0), True)
        elif o == _PARAM:
            theta = circuit.param_exact[i]
            conv = abs(target.to_fraction(plan.param[i]) - theta)
            val[i] = (up(theta), up(conv), theta in (0, 1))
        else:
            val[i] = upward_fold(plan.kids[i], val.__getitem__, _add_abs if o == _ADD else lambda a, b: _mul_abs(a, b, r))
    zero = (Fraction(0), Fraction(0), True)
    dv: list = [zero] * n
    count = [0] * n
    dv[plan.root] = (Fraction(1), Fraction(0), True)

    def accumulate(c: int, term) -> None:
        if count[c] == 0:
            dv[c] = term
        else:
            M, e, _ = dv[c]
            dv[c] = (up(M + term[0]), e + term[1], False)
        count[c] += 1

    for i in range(n - 1, -1, -1):
        pos = plan.need_pos[i]
        if not pos or dv[i][:2] == (0, 0):
            continue
        kids, di = plan.kids[i], dv[i]
        if plan.op[i] == _ADD or len(kids) == 1:
            for j in pos:
                accumulate(kids[j], di)
            continue
        for j, other in zip(pos, mul_others(kids, pos, val, lambda a, b: _mul_abs(a, b, r))):
            accumulate(kids[j], _mul_abs(di, other, r))
    return AbsErrors(val[plan.root][1], [x[1] for x in dv], r)


def q_posterior_bound(e_d: Fraction, e_f: Fraction, r_div: Fraction, p: Fraction) -> Fraction:
    """|P~ - P| for one slot when P(e) >= p (1 when p does not exceed e_f)."""
    if p <= e_f:
        return Fraction(1)
    return min(Fraction(1), up((e_d + e_f) / (p - e_f) + r_div))


def q_floor_for(e_d: Fraction, e_f: Fraction, r_div: Fraction, eps: Fraction) -> Fraction | None:
    """Smallest P(e) floor at which the slot's bound is <= eps (None when no floor <= 1 achieves it)."""
    if eps <= r_div:
        return None
    p = up(e_f + (e_d + e_f) / (eps - r_div))
    if p == 0:                      # an exact circuit (no rounding before the division): any P(e) > 0 works,
        p = Fraction(1, 2 ** 64)    # and the flag then fires for f = 0 only (floor_raw rounds up to 1)
    # The stated bound is itself rounded up (to 64 significant bits), which can put it a hair above
    # eps at exactly this floor; raise the floor a step at a time until the stated bound holds.
    for _ in range(64):
        if p + e_f > 1:
            return None
        if q_posterior_bound(e_d, e_f, r_div, p) <= eps:
            return p
        p = up(p + p / (1 << 60))
    return None
