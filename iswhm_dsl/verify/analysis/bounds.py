"""Error bounds of the runtime targets over the contract's exact operation sequence (docs/fixed-point.md).

Three analyses, each a walk over the circuit in the order the generated C executes (upward left
folds; downward prefix/suffix products; posterior division):

**Ranges (q formats).** Every parameter is >= 0, every indicator is 0 or ONE, and every operation of
the sequence is monotone non-decreasing in each operand: integer add, and the rounded product
``(a*b + 2^(F-1)) >> F`` (z3 lemmas ``product-monotone`` and ``q-mul-monotone``). The downward pass
only adds and multiplies values of the upward pass and of its own earlier results, so it is monotone
in lambda too. Hence every intermediate (each fold accumulator, prefix, suffix, product term and
derivative accumulator) is largest at lambda = all ONE, and smallest at 0. :func:`fixed_ranges` runs
the sequence once at all-ONE with unbounded integers and records each maximum; if all are below 2^W
no operation wraps at any evidence (``q-add-exact``, ``q-mul-fits``), so the C words hold exactly
these unbounded values — that is the no-overflow proof. ISW601 names the first node where it fails.

The absolute error of the q formats is :mod:`iswhm_dsl.verify.analysis.abs_error`, the relative error of
float32 and bfp32 :mod:`iswhm_dsl.verify.analysis.relative_error`; :func:`analyse` combines them per target.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field
from fractions import Fraction

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.tables.emulate import FlatCircuit, mul_others, upward_fold
from iswhm_dsl.targets.base import Target
from iswhm_dsl.targets.q import FixedTarget
from iswhm_dsl.verify.analysis.abs_error import fixed_abs_errors, q_floor_for, q_posterior_bound
from iswhm_dsl.verify.analysis.dyadic import up
from iswhm_dsl.verify.analysis.relative_error import (
    RelCounts,
    relative_counts,
    relative_posterior_bound,
    underflow_extra,
    underflow_floor,
    underflow_free,
)

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)
DEFAULT_EPS = Fraction(1, 100)       # posterior error the floor is chosen for when none is requested


# ---- ranges --------------------------------------------------------------------------------------
@dataclass
class Overflow:
    node: int
    where: str         # "upward" | "downward"
    value: int         # the raw intermediate, unbounded
    limit: int         # 2^W - 1


@dataclass
class FixedRanges:
    """Max raw intermediate per node in each pass (at lambda = all ONE), and where the word overflows."""

    up_hi: list[int]
    down_hi: list[int]
    f_hi: int
    overflows: list[Overflow]

    @property
    def max_raw(self) -> int:
        return max(max(self.up_hi), max(self.down_hi))


def fixed_ranges(circuit: Circuit, target: FixedTarget, served=None) -> FixedRanges:
    """Run the sequence at all-ONE in unbounded integers, recording every intermediate's maximum (the
    downward pass pruned to the derivatives of ``served``, as the generated C runs it)."""
    plan = FlatCircuit(circuit, target, served)
    F, one = target.frac_bits, 1 << target.frac_bits
    h = 1 << (F - 1)
    mul = lambda a, b: (a * b + h) >> F  # noqa: E731
    n = plan.n
    v = [0] * n
    up_hi = [0] * n
    for i in range(n):
        o = plan.op[i]
        if o == _IND:
            v[i] = one
        elif o == _PARAM:
            v[i] = plan.param[i]
        else:
            kids, steps = plan.kids[i], []
            f = operator.add if o == _ADD else mul
            v[i] = upward_fold(kids, v.__getitem__, lambda a, b: _record(steps, f(a, b)))
            top = max([v[kids[0]]] + steps)
        up_hi[i] = v[i] if o < _ADD else top
    d = [0] * n
    d[plan.root] = one
    down_hi = [0] * n
    for i in range(n - 1, -1, -1):
        pos = plan.need_pos[i]
        if not pos or d[i] == 0:
            continue
        kids, di, top = plan.kids[i], d[i], 0
        k = len(kids)
        if plan.op[i] == _ADD or k == 1:
            for j in pos:
                c = kids[j]
                d[c] += di
                top = max(top, d[c])
        else:
            inter = []                       # every prefix, suffix and other_j the pruned folds form
            others = mul_others(kids, pos, v, lambda a, b: _record(inter, mul(a, b)))
            top = max([0] + inter + [v[kids[0]], v[kids[-1]]])
            for j, other in zip(pos, others):
                c = kids[j]
                term = mul(di, other)
                d[c] += term
                top = max(top, other, term, d[c])
        down_hi[i] = top
    limit = target.mask
    over = [Overflow(i, "upward", up_hi[i], limit) for i in range(n) if up_hi[i] > limit]
    over += [Overflow(i, "downward", down_hi[i], limit) for i in range(n) if down_hi[i] > limit]
    over.sort(key=lambda o: (o.node, o.where))
    return FixedRanges(up_hi, down_hi, v[plan.root], over)


def largest_safe_frac_bits(circuit: Circuit, target: FixedTarget, served=None) -> int | None:
    """The largest fractional-bit count, at most ``target``'s, whose ranges do not overflow the word
    (None when even one fractional bit overflows)."""
    for F in range(target.frac_bits, 0, -1):
        t = FixedTarget(word_bits=target.word_bits, frac_bits=F, base=target.base)
        if not fixed_ranges(circuit, t, served).overflows:
            return F
    return None


def widest_safe_target(circuit: Circuit, target: Target, served=None) -> Target:
    """A q ``target`` with the most fractional bits (at most its own) that do not overflow ``circuit``:
    what a bare ``q15`` / ``q31`` means to ``iswhm tables`` and the simulator. Other targets, and a q
    target that no count fits (the bounds check then reports ISW601), come back unchanged."""
    if not target.exact_add:
        return target
    F = largest_safe_frac_bits(circuit, target, served)
    if F is None or F == target.frac_bits:
        return target
    return FixedTarget(word_bits=target.word_bits, frac_bits=F, base=target.base)


def _record(seen: list, x):
    seen.append(x)
    return x


# ---- per target ----------------------------------------------------------------------------------
@dataclass
class SlotBound:
    var: int
    state: int
    node: int
    bound: Fraction             # at the certificate floor (q formats) or for every evidence (others)
    p_min: Fraction | None      # q formats: smallest floor at which eps holds (None: not achievable)


@dataclass
class TargetBounds:
    """Everything the bounds check reports for one target."""

    target: Target
    slots: list[SlotBound]
    eps: Fraction | None = None
    floor: Fraction | None = None          # certified P(e) floor (q formats)
    floor_raw: int = 0                     # runtime flag threshold: f~ < floor_raw means below floor
    e_f: Fraction | None = None
    ranges: FixedRanges | None = None
    counts: RelCounts | None = None
    underflow_ok: bool = True
    achievable: bool = True
    notes: list[str] = field(default_factory=list)

    def var_bound(self, var: int) -> Fraction:
        return max(s.bound for s in self.slots if s.var == var)

    def var_p_min(self, var: int) -> Fraction | None:
        ps = [s.p_min for s in self.slots if s.var == var]
        return None if any(p is None for p in ps) else max(ps)

    def certificate(self, var_names) -> dict:
        """What a certificate states for this target: per variable the bound and p_min, the floor.

        Exact values are "p/q" strings (rounded up where they are bounds), floats alongside for humans.
        """
        t = self.target
        out = {"target": t.name, "kind": t.kind, "word_bits": t.word_bits,
               "frac_bits": getattr(t, "frac_bits", None), "posteriors": {}}
        if t.absolute_errors:
            out.update(floor=str(self.floor), floor_float=float(self.floor), floor_raw=self.floor_raw,
                       e_f=str(self.e_f), overflow=bool(self.ranges and self.ranges.overflows))
        else:
            out.update(floor=None if self.floor is None else str(self.floor), every_evidence_set=self.underflow_ok)
        for v in sorted({s.var for s in self.slots}):
            p = self.var_p_min(v)
            b = self.var_bound(v)
            out["posteriors"][var_names[v]] = {"bound": str(b), "bound_float": float(b),
                                               "p_min": None if p is None else str(p)}
        return out


DERIVATIVES = ("health", "all")


def served_of(variables, derivatives: str):
    """The variables whose derivatives a build computes (None: all), from its ``--derivatives`` mode."""
    if derivatives not in DERIVATIVES:
        raise ValueError(f"derivatives must be one of {DERIVATIVES}, not {derivatives!r}")
    return list(variables) if derivatives == "health" else None


def slot_nodes(circuit: Circuit, variables) -> list[tuple[int, int, int]]:
    return [(v, s, circuit.indicator(v, s)) for v in variables for s in range(len(circuit.var_states[v]))]


def analyse(circuit: Circuit, target: Target, variables, eps: Fraction | None = None,
            floor: Fraction | None = None, derivatives: str = "health") -> TargetBounds:
    """Bounds of every posterior of ``variables`` (indices) on ``target``.

    q formats: with ``floor`` the bound at that floor; otherwise the floor is the smallest at which
    every slot meets ``eps`` (default :data:`DEFAULT_EPS`), and each slot's bound is given there.
    float32/bfp32: the bound for every evidence set (``eps``/``floor`` only feed the verdict).
    ``derivatives`` is the build's downward pass: "health" (pruned to the derivatives of ``variables``)
    or "all" (every variable's); the ranges (overflow) and error walks cover exactly its operations.
    """
    slots = slot_nodes(circuit, variables)
    served = served_of(variables, derivatives)
    if target.absolute_errors:
        ranges = fixed_ranges(circuit, target, served)
        errs = fixed_abs_errors(circuit, target, served)
        want = Fraction(eps) if eps is not None else DEFAULT_EPS
        p_mins = [q_floor_for(errs.e_d[x], errs.e_f, errs.r_div, want) for _, _, x in slots]
        achievable = all(p is not None for p in p_mins)
        if floor is not None:
            cert = Fraction(floor)
        elif achievable:
            cert = max(p_mins, default=Fraction(0))
        else:
            cert = Fraction(1)
        out = [SlotBound(v, s, x, q_posterior_bound(errs.e_d[x], errs.e_f, errs.r_div, cert), p)
               for (v, s, x), p in zip(slots, p_mins)]
        floor_raw = min(math.ceil((cert + errs.e_f) * (1 << target.frac_bits)), target.mask)
        tb = TargetBounds(target, out, eps, cert, floor_raw, errs.e_f, ranges=ranges, achievable=achievable)
        if floor is not None and eps is not None:
            tb.achievable = all(s.bound <= want for s in out)
        return tb
    counts = relative_counts(circuit, target, served)
    rel = [relative_posterior_bound(target, counts.k_d[x], counts.k_f) for _, _, x in slots]
    ok = underflow_free(target, counts)
    if ok:
        out = [SlotBound(v, s, x, r, None) for (v, s, x), r in zip(slots, rel)]
        tb = TargetBounds(target, out, eps, None, 0, counts=counts, underflow_ok=True)
    else:
        # float32 below the normal range: the bound needs a (tiny) floor; at the default one the
        # underflow terms add at most 1/1024 of the relative bound
        p_mins = [underflow_floor(target, counts, x, r / 1024) for (_, _, x), r in zip(slots, rel)]
        cert = Fraction(floor) if floor is not None else max(p_mins, default=Fraction(0))
        out = [SlotBound(v, s, x, min(Fraction(1), up(r + underflow_extra(target, counts, x, cert))), p)
               for (v, s, x), r, p in zip(slots, rel, p_mins)]
        raw = target.floor_raw_of(cert) if target.has_floor else 0     # float32: the runtime flags f < cert
        tb = TargetBounds(target, out, eps, cert, raw, counts=counts, underflow_ok=False)
    if eps is not None:
        tb.achievable = all(s.bound <= Fraction(eps) for s in out)
    return tb


def choose_frac_bits(circuit: Circuit, base: FixedTarget, variables, eps: Fraction,
                     floor: Fraction | None, derivatives: str = "health") -> tuple[TargetBounds | None, TargetBounds | None]:
    """(fewest-F analysis meeting eps, the best analysis seen) for the word of ``base``.

    With a floor: the fewest F with no overflow whose bound at the floor is <= eps. Without one the
    smallest floor is wanted, which the largest F without overflow gives; that F is returned.
    """
    best = None
    order = range(1, base.word_bits) if floor is not None else range(base.word_bits - 1, 0, -1)
    for F in order:
        t = FixedTarget(word_bits=base.word_bits, frac_bits=F, base=base.base)
        tb = analyse(circuit, t, variables, eps, floor, derivatives)
        if tb.ranges.overflows:
            continue
        if best is None or max(s.bound for s in tb.slots) < max(s.bound for s in best.slots):
            best = tb
        if tb.achievable:
            return tb, best
        if floor is None:
            return None, best
    return None, best


def as_float(x) -> float | None:
    return None if x is None else float(x)


def describe_floor(tb: TargetBounds) -> str:
    return f"P(e) >= {float(tb.floor):.3g} (runtime flag: f < {tb.floor_raw} raw)"


__all__ = ["DEFAULT_EPS", "FixedRanges", "Overflow", "SlotBound", "TargetBounds", "analyse", "choose_frac_bits",
           "fixed_ranges", "largest_safe_frac_bits", "served_of", "widest_safe_target"]
