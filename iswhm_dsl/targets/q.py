"""The q formats: unsigned fixed point Q(W-F).F in a W-bit word (q15: uint16_t, q31: uint32_t), raw
value ``raw / 2^F`` with F = 15 / 31 unless parameterised (q31@30: the q31 word, 30 fractional bits).

Posteriors are raw words of the same format, clamped to ONE. Vector forms work on ``uint64`` arrays,
wrapped to the word exactly as C's assignment to ``uint16_t``/``uint32_t`` does.
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.targets.base import CTarget, Target, quot_c, reciprocal_c, round_half_up

DEFAULT_FRAC_BITS = {"q15": 15, "q31": 31}
WORD_BITS = {"q15": 16, "q31": 32}


@dataclass(frozen=True, eq=False)
class FixedTarget(Target):
    """Unsigned fixed point with ``frac_bits`` fractional bits in a ``word_bits`` word (Q(W-F).F)."""

    word_bits: int = 16
    frac_bits: int = 15
    base: str = "q15"
    kind: str = "fixed"
    exact_add = True
    has_floor = True
    absolute_errors = True
    parameterised = True
    literal_width = 10

    def __post_init__(self):
        if not (1 <= self.frac_bits < self.word_bits):
            raise ValueError(f"{self.base}: fractional bits must be in 1..{self.word_bits - 1}, not {self.frac_bits}")

    @classmethod
    def named(cls, base: str, frac: str, name: str) -> FixedTarget:
        """q15 / q31 (``base``) with the fractional bits of the CLI name's ``@F`` part (``frac``; '' for the
        default); ``name`` is the whole name, for the message."""
        F = DEFAULT_FRAC_BITS[base]
        if frac:
            if not frac.isdigit():
                raise ValueError(f"fractional bits of {name!r} must be an integer")
            F = int(frac)
        return cls(word_bits=WORD_BITS[base], frac_bits=F, base=base)

    @property
    def name(self) -> str:
        default = DEFAULT_FRAC_BITS[self.base]
        return self.base if self.frac_bits == default else f"{self.base}@{self.frac_bits}"

    @property
    def word_bytes(self) -> int:
        return self.word_bits // 8

    @property
    def posterior_frac_bits(self) -> int:
        return self.frac_bits

    @property
    def mask(self) -> int:
        return (1 << self.word_bits) - 1

    @property
    def lsb(self) -> Fraction:
        return Fraction(1, 1 << self.frac_bits)

    @property
    def c(self) -> QCTarget:
        return QCTarget(self)

    # ---- scalars -------------------------------------------------------------------------------
    def from_fraction(self, x: Fraction) -> int:
        raw = round_half_up(Fraction(x) * (1 << self.frac_bits))
        if raw > self.mask:
            raise OverflowError(f"{x} does not fit {self.name}")
        return raw

    def to_fraction(self, raw) -> Fraction:
        return Fraction(int(raw), 1 << self.frac_bits)

    def mul(self, a: int, b: int) -> int:
        p = a * b                                     # (uint32/uint64) product: exact
        return ((p + (1 << (self.frac_bits - 1))) >> self.frac_bits) & self.mask

    def add(self, a: int, b: int) -> int:
        return (a + b) & self.mask

    def posterior(self, d: int, f: int, floor_raw: int = 0) -> tuple[int, bool]:
        """(raw posterior clamped to ONE, below-floor flag)."""
        if f == 0:
            return 0, True
        q = ((d << self.frac_bits) + (f >> 1)) // f
        return min(q, 1 << self.frac_bits), f < floor_raw

    def posterior_to_fraction(self, q) -> Fraction:
        return self.to_fraction(q)

    # ---- vectors (uint64 arrays) ---------------------------------------------------------------
    def vfull(self, raw, n: int):
        return np.full(n, int(raw), dtype=np.uint64)

    def vwhere(self, cond, a, b):
        return np.where(cond, a, b).astype(np.uint64)

    def vmul(self, a, b):
        p = a * b
        return ((p + np.uint64(1 << (self.frac_bits - 1))) >> np.uint64(self.frac_bits)) & np.uint64(self.mask)

    def vadd(self, a, b):
        return (a + b) & np.uint64(self.mask)

    def vposterior(self, d, f, floor_raw: int = 0):
        zero = f == 0
        safe = np.where(zero, np.uint64(1), f)
        q = ((d << np.uint64(self.frac_bits)) + (safe >> np.uint64(1))) // safe
        q = np.minimum(q, np.uint64(1 << self.frac_bits))
        q = np.where(zero, np.uint64(0), q)
        return q, zero | (f < np.uint64(floor_raw))

    def vexport(self, a):
        """A vector in the C word type."""
        return a.astype(np.uint16 if self.word_bits == 16 else np.uint32)

    def posterior_export(self, q):
        return self.vexport(q)


class QCTarget(CTarget):
    """The C of a q format: uint16_t / uint32_t words, products in the double-width integer."""

    div_state = ("uint32_t div_v;", "uint8_t div_z;")

    @property
    def word(self) -> str:
        return f"uint{self.target.word_bits}_t"

    prob = word

    @property
    def wide(self) -> str:
        return f"uint{2 * self.target.word_bits}_t"

    def describe(self) -> str:
        t = self.target
        return f"unsigned Q{t.word_bits - t.frac_bits}.{t.frac_bits} in {self.word}"

    def ops(self) -> str:
        F = self.target.frac_bits
        return f"""#define ISWHM_FRAC_BITS {F}u
static iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{{
    return (iswhm_word_t)(((({self.wide})a * b) + (({self.wide})1u << {F - 1}u)) >> {F}u);
}}

static iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{{
    return (iswhm_word_t)(a + b);
}}
"""

    def div_ops(self) -> str:
        w, F = self.target.word_bits, self.target.frac_bits
        return reciprocal_c(w, True) + "\n" + quot_c(w, self.wide, 3) + f"""
/* min(((d << F) + (f >> 1)) / f, ONE); f must be W.f (the reciprocal is of W.f). d >= f gives at least ONE;
   otherwise the quotient is floor(U / fn) with fn = f << z, U = (d << (F + z)) + ((f >> 1) << z) < fn * 2^{w} */
static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{{
    const uint32_t z = W.div_z, fw = f, dw = d;
    uint32_t q;
    if (fw == 0u) {{
        return 0u;
    }}
    if (dw >= fw) {{
        return (iswhm_prob_t)ISWHM_ONE;
    }}
    q = iswhm_quot((({self.wide})dw << ({F}u + z)) + ((fw >> 1) << z), fw << z);
    return (iswhm_prob_t)(q > (uint32_t)ISWHM_ONE ? (uint32_t)ISWHM_ONE : q);
}}
"""
