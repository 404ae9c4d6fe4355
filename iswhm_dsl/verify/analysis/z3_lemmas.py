"""z3 certificates of the per-operation facts the error bounds rest on (encode -> solve -> report).

Each lemma is built in a fresh ``z3.Context()``, its negation is checked, and the answer is one of
three results: ``proved`` (unsat), ``counterexample`` (sat, with the model) or ``unknown`` (timeout or
incomplete theory). Only ``proved`` counts; ``unknown`` is never reported as proved.

What is proved, for a q format with word W and F fractional bits (bit-vectors of the widths the
generated C uses; ``h = 2^(F-1)``):

* ``q-mul-product-exact``: for all W-bit a, b the 2W-bit product of the zero-extended operands does
  not overflow (it is the exact integer product).
* ``q-mul-round``: for every 2W-bit p <= (2^W-1)^2, ``p + h`` does not wrap and ``r = (p + h) >> F``
  satisfies ``|r * 2^F - p| <= 2^(F-1)``: the result is within half an LSB of the exact product.
* ``q-mul-monotone``: p <= P implies ``(p + h) >> F <= (P + h) >> F``; with the integer lemma
  ``product-monotone`` (0 <= a <= A, 0 <= b <= B => ab <= AB) this makes the rounded product
  monotone, which is what lets the interval analysis take every maximum at lambda = all ONE.
* ``q-mul-fits``: p <= P and ``(P + h) >> F < 2^W`` imply that truncating ``(p + h) >> F`` to W bits
  loses nothing (the assignment to the word does not wrap when the range fact holds).
* ``q-add-exact``: a <= A, b <= B, A + B < 2^W (as W+1-bit sums) imply the W-bit sum is exact and
  <= A + B.
* ``q-div-round``: for the posterior ``q = (N + (f >> 1)) / f`` with ``N = d << F``: given the
  definition of unsigned division (``X = Q + r``, ``0 <= r < f`` where Q = q*f), ``|Q - N| <= f/2``,
  i.e. the quotient is within half an LSB; and ``N + (f >> 1)`` does not wrap the 2W-bit word.

For bfp32 (``m`` normalised: 2^31 <= m < 2^32):

* ``bfp-mul-normal``: the 64-bit product of normalised mantissas lies in [2^62, (2^32-1)^2].
* ``bfp-round``: for every 64-bit S >= 2^62, the contract's rounding (sh = 31 or 32 by bit 63,
  m = (S >> sh) + bit (sh-1)) gives 2^31 <= m <= 2^32 (m = 2^32 is renormalised to 2^31 with e+1,
  the same value) and ``2^32 * |m * 2^sh - S| <= S``: relative rounding error <= 2^-32.
* ``bfp-add-align``: for d < 63, B = (mb << 31) >> d satisfies B * 2^d <= mb * 2^31 < (B+1) * 2^d
  (truncation below one unit), for d >= 63 the dropped addend is below one unit, and
  S = A + B neither wraps nor falls below 2^62.
* ``bfp-add-combine`` (linear reals): rounding <= 2^-32 relative after a truncation below one unit on a
  sum >= 2^62 gives a relative error <= 2^-32 + 2^-62 <= u_add.
* ``bfp-div``: q = (md << 32) / mf lies in [2^31, 2^33) and, given the definition of division, the
  truncation error is below q * 2^-31 (relative < 2^-31).
* ``bfp-post-shift``: for q < 2^33 and 1 <= sh <= 63, ``(q + 2^(sh-1)) >> sh`` is within 2^(sh-1) of
  q / 2^sh * 2^sh (half an LSB of Q1.31).

float32 relies on IEEE 754's standard model (each RNE operation with a normal result has relative
error <= 2^-24); z3's floating-point theory could not decide that lemma in reasonable time here, so
it is an assumption stated in the report (``ieee754-standard-model``, status ``assumed``), never
``proved``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

from z3 import (And, BitVec, BitVecVal, BVMulNoOverflow, Context, Extract, If, Implies, Int, LShR, Not, Real,
                RealVal, Solver, ULE, ULT, ZeroExt, sat, unsat)

# The solver's budget is z3's resource limit, a count of its internal steps: the same lemma gets the
# same answer on an idle laptop and on a loaded CI machine (a wall-clock timeout alone made the
# slowest lemma, bfp-div at ~13M steps, "unknown" whenever the machine was busy). The timeout is
# only a wall-clock ceiling far above what the budget allows.
DEFAULT_RLIMIT = 200_000_000
DEFAULT_TIMEOUT_MS = 900_000


@dataclass(frozen=True)
class LemmaResult:
    """One lemma: its name, what it states, and the solver's answer."""

    name: str
    statement: str
    status: str              # proved | counterexample | unknown | assumed
    seconds: float
    detail: str = ""

    @property
    def proved(self) -> bool:
        return self.status == "proved"

    def to_dict(self) -> dict:
        return {"name": self.name, "statement": self.statement, "status": self.status,
                "seconds": round(self.seconds, 3), "detail": self.detail}


def prove(name: str, statement: str, build: Callable[[Context], object],
          timeout_ms: int = DEFAULT_TIMEOUT_MS) -> LemmaResult:
    """Check ``Not(build(ctx))`` in a fresh context: unsat = proved, sat = counterexample, else unknown."""
    ctx = Context()
    claim = build(ctx)
    s = Solver(ctx=ctx)
    s.set("timeout", int(timeout_ms))
    s.set("rlimit", DEFAULT_RLIMIT)
    s.add(Not(claim))
    t0 = time.perf_counter()
    answer = s.check()
    dt = time.perf_counter() - t0
    if answer == unsat:
        return LemmaResult(name, statement, "proved", dt)
    if answer == sat:
        return LemmaResult(name, statement, "counterexample", dt, str(s.model()))
    return LemmaResult(name, statement, "unknown", dt, s.reason_unknown())


# ---- q formats -----------------------------------------------------------------------------------
def _q_mul_product_exact(W: int):
    def build(c):
        a, b = BitVec("a", W, ctx=c), BitVec("b", W, ctx=c)
        return BVMulNoOverflow(ZeroExt(W, a), ZeroExt(W, b), False)
    return build


def _q_mul_round(W: int, F: int):
    def build(c):
        p = BitVec("p", 2 * W, ctx=c)
        pmax = BitVecVal((2 ** W - 1) ** 2, 2 * W, ctx=c)
        h = BitVecVal(1 << (F - 1), 2 * W, ctx=c)
        t = p + h
        r = LShR(t, F)
        # in 2W+2 bits nothing wraps
        P, R, H = ZeroExt(2, p), ZeroExt(2, r), ZeroExt(2, h)
        rs = R << F
        return Implies(ULE(p, pmax), And(ULE(p, t), ULE(rs, P + H), ULE(P, rs + H)))
    return build


def _q_mul_monotone(W: int, F: int):
    def build(c):
        p, P = BitVec("p", 2 * W, ctx=c), BitVec("P", 2 * W, ctx=c)
        pmax = BitVecVal((2 ** W - 1) ** 2, 2 * W, ctx=c)
        h = BitVecVal(1 << (F - 1), 2 * W, ctx=c)
        return Implies(And(ULE(p, P), ULE(P, pmax)), ULE(LShR(p + h, F), LShR(P + h, F)))
    return build


def _product_monotone():
    def build(c):
        a, b, A, B = (Int(n, ctx=c) for n in ("a", "b", "A", "B"))
        return Implies(And(0 <= a, a <= A, 0 <= b, b <= B), a * b <= A * B)
    return build


def _q_mul_fits(W: int, F: int):
    def build(c):
        p, P = BitVec("p", 2 * W, ctx=c), BitVec("P", 2 * W, ctx=c)
        pmax = BitVecVal((2 ** W - 1) ** 2, 2 * W, ctx=c)
        h = BitVecVal(1 << (F - 1), 2 * W, ctx=c)
        word = BitVecVal(1 << W, 2 * W, ctx=c)
        r = LShR(p + h, F)
        return Implies(And(ULE(p, P), ULE(P, pmax), ULT(LShR(P + h, F), word)),
                       ZeroExt(W, Extract(W - 1, 0, r)) == r)
    return build


def _q_add_exact(W: int):
    def build(c):
        a, b, A, B = (BitVec(n, W, ctx=c) for n in ("a", "b", "A", "B"))
        ext = lambda x: ZeroExt(1, x)  # noqa: E731
        word = BitVecVal(1 << W, W + 1, ctx=c)
        return Implies(And(ULE(a, A), ULE(b, B), ULT(ext(A) + ext(B), word)),
                       And(ext(a + b) == ext(a) + ext(b), ULE(ext(a + b), ext(A) + ext(B))))
    return build


def _q_div_round(W: int, F: int):
    def build(c):
        w2 = 2 * W + 2                       # wide enough that no term below wraps
        d, f = BitVec("d", W, ctx=c), BitVec("f", W, ctx=c)
        Q, r = BitVec("Q", w2, ctx=c), BitVec("r", w2, ctx=c)
        N = ZeroExt(w2 - W, d) << F
        fz = ZeroExt(w2 - W, f)
        X = N + LShR(fz, 1)
        two = BitVecVal(2, w2, ctx=c)
        limit = BitVecVal(1 << (2 * W), w2, ctx=c)
        hyp = And(f != 0, X == Q + r, ULE(r, X), ULT(r, fz))   # X = Q + r as integers
        return Implies(hyp, And(ULT(X, limit), ULE(two * Q, two * N + fz), ULE(two * N, two * Q + fz)))
    return build


def fixed_lemmas(W: int, F: int, timeout_ms: int = DEFAULT_TIMEOUT_MS) -> list[LemmaResult]:
    """The q-format lemmas for word W and F fractional bits."""
    specs = [
        ("q-mul-product-exact", f"(uint{2 * W})a*b of {W}-bit operands never overflows", _q_mul_product_exact(W)),
        ("q-mul-round", f"|((p + 2^{F - 1}) >> {F}) * 2^{F} - p| <= 2^{F - 1} for p <= (2^{W}-1)^2, no wrap",
         _q_mul_round(W, F)),
        ("q-mul-monotone", f"p <= P => (p + 2^{F - 1}) >> {F} <= (P + 2^{F - 1}) >> {F}", _q_mul_monotone(W, F)),
        ("product-monotone", "0 <= a <= A and 0 <= b <= B => a*b <= A*B (integers)", _product_monotone()),
        ("q-mul-fits", f"p <= P and (P + 2^{F - 1}) >> {F} < 2^{W} => the {W}-bit result does not wrap",
         _q_mul_fits(W, F)),
        ("q-add-exact", f"a <= A, b <= B, A + B < 2^{W} => the {W}-bit sum is exact and <= A + B", _q_add_exact(W)),
        ("q-div-round", f"posterior ((d << {F}) + (f >> 1)) / f is within 1/2 LSB of d/f (no wrap in {2 * W} bits)",
         _q_div_round(W, F)),
    ]
    return [prove(n, s, b, timeout_ms) for n, s, b in specs]


# ---- bfp32 ---------------------------------------------------------------------------------------
def _bfp_mul_normal():
    def build(c):
        a, b = BitVec("a", 32, ctx=c), BitVec("b", 32, ctx=c)
        lo = BitVecVal(1 << 31, 32, ctx=c)
        p = ZeroExt(32, a) * ZeroExt(32, b)
        return Implies(And(ULE(lo, a), ULE(lo, b)),
                       And(ULE(BitVecVal(1 << 62, 64, ctx=c), p), ULE(p, BitVecVal((2 ** 32 - 1) ** 2, 64, ctx=c))))
    return build


def _bfp_round():
    def build(c):
        S = BitVec("S", 64, ctx=c)
        top = Extract(63, 63, S) == BitVecVal(1, 1, ctx=c)
        sh = If(top, BitVecVal(32, 64, ctx=c), BitVecVal(31, 64, ctx=c))
        m = LShR(S, sh) + (LShR(S, sh - 1) & BitVecVal(1, 64, ctx=c))
        W = 130
        M, SS, SH = ZeroExt(W - 64, m), ZeroExt(W - 64, S), ZeroExt(W - 64, sh)
        v = M << SH
        err = If(ULE(SS, v), v - SS, SS - v)
        return Implies(ULE(BitVecVal(1 << 62, 64, ctx=c), S),
                       And(ULE(BitVecVal(1 << 31, 64, ctx=c), m), ULE(m, BitVecVal(1 << 32, 64, ctx=c)),
                           ULE(err << 32, SS)))
    return build


def _bfp_add_align():
    def build(c):
        ma, mb, d = BitVec("ma", 64, ctx=c), BitVec("mb", 64, ctx=c), BitVec("d", 64, ctx=c)
        lo, hi = BitVecVal(1 << 31, 64, ctx=c), BitVecVal(1 << 32, 64, ctx=c)
        A = ma << 31
        B = If(ULE(BitVecVal(63, 64, ctx=c), d), BitVecVal(0, 64, ctx=c), LShR(mb << 31, d))
        W = 200
        Bz, MB, D = ZeroExt(W - 64, B), ZeroExt(W - 64, mb), ZeroExt(W - 64, d)
        one = BitVecVal(1, W, ctx=c)
        exact = MB << 31
        small_d = ULT(d, BitVecVal(63, 64, ctx=c))
        trunc = If(small_d, And(ULE(Bz << D, exact), ULT(exact, (Bz + one) << D)),
                   ULT(exact, one << ZeroExt(W - 64, BitVecVal(63, 64, ctx=c))))
        S = A + B
        return Implies(And(ULE(lo, ma), ULT(ma, hi), ULE(lo, mb), ULT(mb, hi), ULT(d, BitVecVal(1 << 32, 64, ctx=c))),
                       And(trunc, ULE(A, S), ULE(BitVecVal(1 << 62, 64, ctx=c), S)))
    return build


def _bfp_add_combine():
    def build(c):
        T, S, R = Real("T", ctx=c), Real("S", ctx=c), Real("R", ctx=c)
        u32 = RealVal(f"1/{2 ** 32}", ctx=c)
        u62 = RealVal(f"1/{2 ** 62}", ctx=c)
        hyp = And(S <= T, T - S < 1, S >= RealVal(2 ** 62, ctx=c), R - S <= S * u32, S - R <= S * u32)
        bound = T * (u32 + u62)
        return Implies(hyp, And(R - T <= bound, T - R <= bound))
    return build


def _bfp_div():
    def build(c):
        md, mf = BitVec("md", 64, ctx=c), BitVec("mf", 64, ctx=c)
        Q, r, q = BitVec("Q", 64, ctx=c), BitVec("r", 64, ctx=c), BitVec("q", 64, ctx=c)
        lo, hi = BitVecVal(1 << 31, 64, ctx=c), BitVecVal(1 << 32, 64, ctx=c)
        X = md << 32
        W = 100
        Xz, rz = ZeroExt(W - 64, X), ZeroExt(W - 64, r)
        # definition of q = X / mf: X = q*mf + r, r < mf; q*mf written Q; q range from q*mf <= X < (q+1)*mf
        hyp = And(ULE(lo, md), ULT(md, hi), ULE(lo, mf), ULT(mf, hi), X == Q + r, ULT(r, mf))
        qbound = Implies(And(ULE(ZeroExt(W - 64, q) * ZeroExt(W - 64, mf), Xz),
                             ULT(Xz, (ZeroExt(W - 64, q) + 1) * ZeroExt(W - 64, mf))),
                         And(ULE(lo, q), ULT(q, BitVecVal(1 << 33, 64, ctx=c))))
        return Implies(hyp, And(ULT(rz << 31, Xz), qbound))
    return build


def _bfp_post_shift():
    def build(c):
        q, sh = BitVec("q", 64, ctx=c), BitVec("sh", 64, ctx=c)
        r = LShR(q + (BitVecVal(1, 64, ctx=c) << (sh - 1)), sh)
        W = 130
        Q, R, SH = ZeroExt(W - 64, q), ZeroExt(W - 64, r), ZeroExt(W - 64, sh)
        v = R << SH
        half = BitVecVal(1, W, ctx=c) << (SH - 1)
        err = If(ULE(Q, v), v - Q, Q - v)
        return Implies(And(ULT(q, BitVecVal(1 << 33, 64, ctx=c)), ULE(BitVecVal(1, 64, ctx=c), sh),
                           ULE(sh, BitVecVal(63, 64, ctx=c))), ULE(err, half))
    return build


def bfp_lemmas(timeout_ms: int = DEFAULT_TIMEOUT_MS) -> list[LemmaResult]:
    specs = [
        ("bfp-mul-normal", "normalised mantissas: 2^62 <= (uint64)ma*mb <= (2^32-1)^2", _bfp_mul_normal()),
        ("bfp-round", "S >= 2^62: 2^31 <= m <= 2^32 and |m*2^sh - S| <= S*2^-32", _bfp_round()),
        ("bfp-add-align", "aligned addend truncated by less than one unit; A+B no wrap, >= 2^62", _bfp_add_align()),
        ("bfp-add-combine", "truncation < 1 unit + rounding 2^-32 on a sum >= 2^62: relative <= 2^-32 + 2^-62",
         _bfp_add_combine()),
        ("bfp-div", "(md << 32)/mf in [2^31, 2^33), truncation < q*2^-31", _bfp_div()),
        ("bfp-post-shift", "(q + 2^(sh-1)) >> sh is within half an LSB", _bfp_post_shift()),
    ]
    return [prove(n, s, b, timeout_ms) for n, s, b in specs]


def float_lemmas() -> list[LemmaResult]:
    return [LemmaResult("ieee754-standard-model",
                        "each binary32 RNE mul/add/div with a normal result has relative error <= 2^-24 "
                        "(IEEE 754; not proved by z3 here)", "assumed", 0.0)]


@lru_cache(maxsize=32)
def _cached(kind: str, W: int, F: int, timeout_ms: int) -> tuple[LemmaResult, ...]:
    if kind == "fixed":
        return tuple(fixed_lemmas(W, F, timeout_ms))
    if kind == "bfp":
        return tuple(bfp_lemmas(timeout_ms))
    return tuple(float_lemmas())


def lemmas_for(target, timeout_ms: int = DEFAULT_TIMEOUT_MS) -> list[LemmaResult]:
    """The lemmas a target's bound rests on (cached per target and timeout within a process)."""
    return list(_cached(target.kind, target.word_bits, getattr(target, "frac_bits", 0), int(timeout_ms)))
