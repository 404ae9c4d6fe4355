"""bfp32: block floating point per value, a 32-bit normalised mantissa and an int32 exponent, integers
only. Raw value ``(m, e)``: m in {0} u [2^31, 2^32), value m * 2^e; zero is (0, 0).

Posteriors are a Q1.31 ``uint32`` (raw / 2^31, clamped to 2^31). The posterior division (docs/fixed-point.md
leaves the rounding detail to this module): ``q = (md << 32) // mf``, then with ``s = ed - ef - 1`` the
Q1.31 result is ``q << s`` when ``s >= 0`` and ``(q + (1 << (sh-1))) >> sh`` with ``sh = -s`` when
``s < 0`` (``0`` when ``sh > 63``), clamped to ``1 << 31``; ``md == 0`` gives 0; ``mf == 0`` gives 0 and
the below-floor flag. Vector forms work on a pair ``(m: uint64 array, e: int64 array)``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.targets.base import CTarget, Target, floor_log2, quot_c, reciprocal_c, round_half_up

BFP_DTYPE = np.dtype([("m", "<u4"), ("e", "<i4")])
_M31, _M32 = 1 << 31, 1 << 32
_LITERAL = re.compile(r"\{\s*0x([0-9a-fA-F]+)u\s*,\s*(-?\d+)\s*\}")


@dataclass(frozen=True, eq=False)
class BfpTarget(Target):
    """Block floating point per value: 32-bit normalised mantissa and an int32 exponent, integers only."""

    kind: str = "bfp"
    word_bits: int = 32
    name: str = "bfp32"
    word_bytes = 8
    min_normal_log2 = -(1 << 30) + 33       # ea + eb of a product must stay inside int32
    division_truncates = True
    posterior_frac_bits = 31
    unit_roundoff = Fraction(1, 1 << 31)                              # per rounding of mul
    unit_roundoff_add = Fraction(1, 1 << 31) + Fraction(1, 1 << 62)   # add: + alignment truncation
    literal_width = 6

    @classmethod
    def named(cls, base: str, frac: str, name: str) -> BfpTarget:
        return cls()

    @property
    def c(self) -> BfpCTarget:
        return BfpCTarget(self)

    def from_fraction(self, x: Fraction) -> tuple[int, int]:
        x = Fraction(x)
        if x == 0:
            return (0, 0)
        e = floor_log2(x) - 31
        m = round_half_up(x / Fraction(2) ** e)
        if m == _M32:
            m, e = _M31, e + 1
        return (m, e)

    def to_fraction(self, raw) -> Fraction:
        m, e = int(raw[0]), int(raw[1])
        return Fraction(m) * Fraction(2) ** e

    @staticmethod
    def _round(S: int, e_base: int) -> tuple[int, int]:
        sh = 32 if S >> 63 else 31
        m = (S >> sh) + ((S >> (sh - 1)) & 1)
        e = e_base + sh
        if m == _M32:
            m, e = _M31, e + 1
        return m, e

    def is_zero(self, x):
        return x[0] == 0                      # a zero mantissa (scalar (m, e), or the mantissa vector)

    def mul(self, a, b):
        (ma, ea), (mb, eb) = a, b
        p = ma * mb
        if p == 0:
            return (0, 0)
        return self._round(p, ea + eb)

    def add(self, a, b):
        (ma, ea), (mb, eb) = a, b
        if ma == 0:
            return (mb, eb)
        if mb == 0:
            return (ma, ea)
        if ea < eb:
            (ma, ea), (mb, eb) = (mb, eb), (ma, ea)
        d = ea - eb
        A = ma << 31
        B = 0 if d >= 63 else (mb << 31) >> d
        return self._round(A + B, ea - 31)

    def posterior(self, d, f, floor_raw=0) -> tuple[int, bool]:
        (md, ed), (mf, ef) = d, f
        if mf == 0:
            return 0, True
        if md == 0:
            return 0, False
        q = (md << 32) // mf
        s = ed - ef - 1
        if s >= 0:
            r = q << min(s, 2)                       # q >= 2^31: any s >= 1 clamps anyway
        else:
            sh = -s
            r = 0 if sh > 63 else (q + (1 << (sh - 1))) >> sh
        return min(r, _M31), False

    def posterior_to_fraction(self, q) -> Fraction:
        return Fraction(int(q), _M31)

    # ---- vectors: (m uint64, e int64) ----------------------------------------------------------
    def vfull(self, raw, n: int):
        return (np.full(n, int(raw[0]), dtype=np.uint64), np.full(n, int(raw[1]), dtype=np.int64))

    def vwhere(self, cond, a, b):
        return (np.where(cond, a[0], b[0]).astype(np.uint64), np.where(cond, a[1], b[1]).astype(np.int64))

    @staticmethod
    def _vround(S, e_base):
        top = (S >> np.uint64(63)).astype(bool)
        sh = np.where(top, np.uint64(32), np.uint64(31))
        m = (S >> sh) + ((S >> (sh - np.uint64(1))) & np.uint64(1))
        e = e_base + sh.astype(np.int64)
        carry = m == np.uint64(_M32)
        m = np.where(carry, np.uint64(_M31), m)
        e = np.where(carry, e + 1, e)
        return m, e

    def vmul(self, a, b):
        (ma, ea), (mb, eb) = a, b
        p = ma * mb
        m, e = self._vround(p, ea + eb)
        z = p == 0
        return np.where(z, np.uint64(0), m), np.where(z, np.int64(0), e)

    def vadd(self, a, b):
        (ma, ea), (mb, eb) = a, b
        swap = ea < eb
        hm, he = np.where(swap, mb, ma), np.where(swap, eb, ea)
        lm, le = np.where(swap, ma, mb), np.where(swap, ea, eb)
        d = he - le
        A = hm << np.uint64(31)
        dd = np.minimum(d, 63).astype(np.uint64)
        B = np.where(d >= 63, np.uint64(0), (lm << np.uint64(31)) >> dd)
        m, e = self._vround(A + B, he - 31)
        az, bz = ma == 0, mb == 0
        m = np.where(az, mb, np.where(bz, ma, m))
        e = np.where(az, eb, np.where(bz, ea, e))
        return m.astype(np.uint64), e.astype(np.int64)

    def vposterior(self, d, f, floor_raw=0):
        (md, ed), (mf, ef) = d, f
        fz, dz = mf == 0, md == 0
        q = (md << np.uint64(32)) // np.where(fz, np.uint64(1), mf)
        s = ed - ef - 1
        up = q << np.minimum(np.maximum(s, 0), 2).astype(np.uint64)
        sh = np.clip(-s, 1, 63).astype(np.uint64)
        down = (q + (np.uint64(1) << (sh - np.uint64(1)))) >> sh
        down = np.where(-s > 63, np.uint64(0), down)
        r = np.minimum(np.where(s >= 0, up, down), np.uint64(_M31))
        r = np.where(fz | dz, np.uint64(0), r)
        return r, fz

    def vexport(self, a):
        out = np.empty(a[0].shape, dtype=BFP_DTYPE)
        out["m"], out["e"] = a[0], a[1]
        return out

    def posterior_export(self, q):
        return q.astype(np.uint32)


class BfpCTarget(CTarget):
    """The C of bfp32: an {m, e} struct word, 32-bit integer mul/add, Q1.31 posteriors."""

    word = "iswhm_word_t"             # a struct, typedef'd in the header
    prob = "uint32_t"
    prob_format = "Q1.31"
    zero_test = "((x).m == 0u)"
    div_state = ("uint32_t div_v;",)
    div_operand = "W.f.m"
    unrolled = (2, 3, 4)

    bad_prob = "((uint32_t)0xFFFFFFFFu)"   # a Q1.31 posterior is at most 2^31
    bad_word = "((iswhm_word_t){1u, 0})"    # m = 1 is never normalised: no pass produces it
    is_bad_word = "((x).m == 1u)"

    def typedef(self) -> str:
        return "typedef struct {\n    uint32_t m; /* 0 or in [2^31, 2^32) */\n    int32_t e;\n} iswhm_word_t;"

    def describe(self) -> str:
        return "bfp32: {uint32 m; int32 e}, value m * 2^e, m == 0 or m >= 2^31; posteriors Q1.31"

    def defines(self) -> str:
        return "#define ISWHM_ONE iswhm_one\n#define ISWHM_ZERO iswhm_zero\n"

    def literal(self, raw) -> str:
        return f"{{0x{int(raw[0]):08x}u, {int(raw[1])}}}"

    def split_literals(self, body: str) -> list:
        return _LITERAL.findall(body)

    def parse_literal(self, tok):
        return (int(tok[0], 16), int(tok[1]))

    def ops(self) -> str:
        # 32-bit forms of the contract's 64-bit mul and add (equal on normalised operands; the proof is in
        # docs/tables.md and tests/targets/test_c_arith.py checks them against the Python twin). always_inline under
        # GNU C: called, the 8-byte struct would be returned through memory (AAPCS).
        return """#if defined(__GNUC__)
#define ISWHM_WORD_OP static inline __attribute__((always_inline))
#else
#define ISWHM_WORD_OP static
#endif
static const iswhm_word_t iswhm_one = {0x80000000u, -31};
static const iswhm_word_t iswhm_zero = {0u, 0};

/* p = ma * mb >= 2^62 for nonzero (normalised) mantissas, so hi == 0 iff an operand is 0; keep bits
   63..32 (bit 63 set) or 62..31, round half up on the next bit; only the second case can carry out
   (bits 62..31 all ones), to m = 2^31 one exponent up */
ISWHM_WORD_OP iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{
    iswhm_word_t r;
    const uint64_t p = (uint64_t)a.m * b.m;
    uint32_t hi = (uint32_t)(p >> 32), lo = (uint32_t)p;
    if (hi == 0u) {
        return iswhm_zero;
    }
    r.e = a.e + b.e + 32;
    if (hi < 0x80000000u) {
        hi = (hi << 1) | (lo >> 31);
        lo <<= 1;
        r.e -= 1;
    }
    r.m = hi + (lo >> 31);
    if (r.m == 0u) {
        r.m = 0x80000000u;
        r.e += 1;
    }
    return r;
}

/* a >= b (by exponent), d = ea - eb: the contract's 64-bit sum rounded to 32 bits is ma + (mb >> d) plus
   the rounding bit t = bit d-1 of mb (d = 32: t = 1; d > 32: the result is a); a carry out of 32 bits
   drops one more bit, whose value is then the rounding bit */
ISWHM_WORD_OP iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{
    iswhm_word_t r;
    uint32_t d, h, t, s;
    if (a.m == 0u) {
        return b;
    }
    if (b.m == 0u) {
        return a;
    }
    if (a.e < b.e) {
        r = a;
        a = b;
        b = r;
    }
    d = (uint32_t)a.e - (uint32_t)b.e;
    if (d > 32u) {
        return a;
    }
    if (d == 0u) {
        h = b.m;
        t = 0u;
    } else {
        t = b.m >> (d - 1u);
        h = t >> 1;
        t &= 1u;
    }
    s = a.m + h;
    r.e = a.e;
    if (s < h) {
        t = s & 1u;
        s = (s >> 1) | 0x80000000u;
        r.e += 1;
    }
    r.m = s + t;
    if (r.m == 0u) {
        r.m = 0x80000000u;
        r.e += 1;
    }
    return r;
}
"""

    def div_ops(self) -> str:
        return reciprocal_c(32, False) + "\n" + quot_c(32, "uint64_t", 1) + """
/* Q1.31 posterior: q = floor((md << 32) / mf) is in [2^31, 2^33), so s = ed - ef - 1 >= 0 always clamps to
   2^31 and a shift by sh = -s > 33 always rounds to 0; otherwise q / 2^sh rounded half up, clamped to 2^31.
   q = 2^32 + floor(((md - mf) << 32) / mf) when md >= mf. f must be W.f (the reciprocal is of W.f.m). */
static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{
    uint64_t q;
    uint32_t top, sh;
    int32_t s;
    if (f.m == 0u || d.m == 0u) {
        return 0u;
    }
    s = d.e - f.e - 1;
    if (s >= 0) {
        return 0x80000000u;
    }
    if (s < -33) {
        return 0u;
    }
    sh = (uint32_t)-s;
    top = d.m >= f.m ? 1u : 0u;
    q = ((uint64_t)top << 32) | iswhm_quot((uint64_t)(top != 0u ? d.m - f.m : d.m) << 32, f.m);
    q = (q + ((uint64_t)1u << (sh - 1u))) >> sh;
    return q > 0x80000000u ? 0x80000000u : (uint32_t)q;
}
"""
