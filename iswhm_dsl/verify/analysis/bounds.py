"""Error bounds of the runtime targets over the contract's exact operation sequence (contracts/fixedpoint.md).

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

**Absolute error (q formats; ProbLP).** For each intermediate x: M(x) >= max over evidence of the
exact value (exact arithmetic at all-ONE, rounded up) and e(x) >= |computed - exact| for every
evidence set. mul: e = Ma*eb + Mb*ea + ea*eb + 2^-(F+1) (``q-mul-round``), except that a factor that
is exactly 0 or ONE (an indicator, a parameter 0 or 1) makes the product exact; add: e = ea + eb
(``q-add-exact``); parameter: its exact conversion error (<= 2^-(F+1)). Posterior of slot x at
P(e) >= p: |P~ - P| <= (e_d + P*e_f)/(p - e_f) + 2^-(F+1) (``q-div-round``), with P <= 1.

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
from iswhm_dsl.tables.emulate import Plan, mul_others
from iswhm_dsl.targets.base import Target
from iswhm_dsl.targets.q import FixedTarget

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)
DEFAULT_EPS = Fraction(1, 100)       # posterior error the floor is chosen for when none is requested


def up(x: Fraction, bits: int = 64) -> Fraction:
    """The smallest dyadic with ``bits`` significant bits that is >= x (keeps bound arithmetic small)."""
    x = Fraction(x)
    if x <= 0:
        return x
    n, d = x.numerator, x.denominator
    if d & (d - 1) == 0 and n.bit_length() <= bits:
        return x
    k = bits - (n.bit_length() - d.bit_length())
    if k >= 0:
        q = -((-n << k) // d)
        return Fraction(q, 1 << k)
    q = -((-n) // (d << -k))
    return Fraction(q << -k)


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
    plan = Plan(circuit, target, served)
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
            kids = plan.kids[i]
            acc = v[kids[0]]
            top = acc
            for c in kids[1:]:
                acc = acc + v[c] if o == _ADD else mul(acc, v[c])
                top = max(top, acc)
            v[i] = acc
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
    if target.kind != "fixed":
        return target
    F = largest_safe_frac_bits(circuit, target, served)
    if F is None or F == target.frac_bits:
        return target
    return FixedTarget(word_bits=target.word_bits, frac_bits=F, base=target.base)


def _record(seen: list, x):
    seen.append(x)
    return x


# ---- absolute error (q formats) ------------------------------------------------------------------
@dataclass
class AbsErrors:
    """e_f bounds |f~ - P(e)|; e_d[node] bounds |d~ - df/dv| for every node; r_div the division rounding."""

    e_f: Fraction
    e_d: list[Fraction]
    r_div: Fraction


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
    plan = Plan(circuit, target, served)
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
            kids = plan.kids[i]
            acc = val[kids[0]]
            for c in kids[1:]:
                b = val[c]
                acc = (up(acc[0] + b[0]), acc[1] + b[1], False) if o == _ADD else _mul_abs(acc, b, r)
            val[i] = acc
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


# ---- relative error (float32, bfp32) -------------------------------------------------------------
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


FLOAT32_ETA = Fraction(1, 2 ** 150)      # half the smallest subnormal: absolute rounding below the normal range


def relative_counts(circuit: Circuit, target: Target, served=None) -> RelCounts:
    """Rounding counts (and, for float32, absolute underflow terms) of every intermediate.

    Each record is (k, exact01, log2 lower bound of a nonzero exact value, M, a): the computed value
    is exact * rho + alpha with rho in [(1-u)^k, (1+u)^k] and |alpha| <= a, M >= the exact value.
    Below float32's normal range an operation rounds with an absolute error <= 2^-150 (``a``); bfp32
    has no such range inside its exponent bounds (a = 0).
    """
    plan = Plan(circuit, target, served)
    u = target.unit_roundoff_add
    eta = FLOAT32_ETA if target.kind == "float" else Fraction(0)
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
            kids = plan.kids[i]
            acc = val[kids[0]]
            for c in kids[1:]:
                acc = add(acc, val[c], i) if o == _ADD else mul(acc, val[c], i)
            val[i] = acc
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
    return up((a_d + R * a_f) / den * (1 + u) + FLOAT32_ETA)


def underflow_floor(target: Target, counts: RelCounts, node: int, budget: Fraction) -> Fraction:
    """Smallest P(e) at which :func:`underflow_extra` is <= ``budget`` (> 2^-150)."""
    u = target.unit_roundoff
    k_d, k_f = counts.k_d[node], counts.k_f
    R = (1 + u) ** k_d / (1 - u) ** k_f
    a_d, a_f = counts.a_d[node], counts.a_f
    return up(((a_d + R * a_f) * (1 + u) / (budget - FLOAT32_ETA) + a_f) / (1 - u) ** k_f)


def relative_posterior_bound(target: Target, k_d: int, k_f: int) -> Fraction:
    """|P~ - P| for every evidence set with P(e) > 0 (P <= 1), including the division's rounding."""
    u = target.unit_roundoff_add
    hi = (1 + u) ** k_d / (1 - u) ** k_f
    lo = (1 - u) ** k_d / (1 + u) ** k_f
    if target.kind == "bfp":
        lo = lo * (1 - Fraction(1, 1 << 31))          # truncating division, then Q1.31 rounding
        rel = max(hi - 1, 1 - lo)
        return min(Fraction(1), up(rel + Fraction(1, 1 << 32)))
    hi, lo = hi * (1 + u), lo * (1 - u)                 # float32 division rounds once
    return min(Fraction(1), up(max(hi - 1, 1 - lo)))


FLOAT32_MIN_NORMAL_LOG2 = -126
BFP_MIN_EXPONENT = -(1 << 30)        # ea + eb must stay inside int32


def underflow_free(target: Target, counts: RelCounts) -> bool:
    """Whether every nonzero intermediate stays in the range where the relative model holds."""
    if target.kind == "float":
        return counts.min_log2 >= FLOAT32_MIN_NORMAL_LOG2
    return counts.min_log2 - 33 >= BFP_MIN_EXPONENT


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
        if t.kind == "fixed":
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
    if target.kind == "fixed":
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


__all__ = ["AbsErrors", "DEFAULT_EPS", "FixedRanges", "Overflow", "RelCounts", "SlotBound", "TargetBounds",
           "analyse", "choose_frac_bits", "fixed_abs_errors", "fixed_ranges", "q_floor_for", "q_posterior_bound",
           "relative_counts", "relative_posterior_bound", "up"]


def __getattr__(name: str):
    """The pipeline plug-in lives in bounds_check (imported lazily: it imports this module)."""
    if name == "BoundsCheck":
        from iswhm_dsl.verify.checks.bounds import BoundsCheck

        return BoundsCheck
    raise AttributeError(name)
