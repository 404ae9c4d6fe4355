"""float32: IEEE binary32, round to nearest even, no FMA contraction; posteriors are binary32 too."""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.targets.base import CTarget, Target, floor_log2


def _float32_from_fraction(x: Fraction) -> np.float32:
    """Round-to-nearest-even of an exact non-negative Fraction to binary32 (subnormals included)."""
    x = Fraction(x)
    if x == 0:
        return np.float32(0.0)
    t = floor_log2(x)
    quantum_exp = max(t, -126) - 23
    scaled = x / Fraction(2) ** quantum_exp
    m = scaled.numerator // scaled.denominator
    rest = scaled - m
    if rest > Fraction(1, 2) or (rest == Fraction(1, 2) and m % 2 == 1):
        m += 1
    value = Fraction(m) * Fraction(2) ** quantum_exp
    if value >= Fraction(2) ** 128:
        return np.float32(np.inf)
    return np.float32(float(value))                 # m has <= 24 bits: exact in float64 and float32


@dataclass(frozen=True, eq=False)
class Float32Target(Target):
    """IEEE binary32, round to nearest even, no FMA contraction."""

    kind: str = "float"
    word_bits: int = 32
    name: str = "float32"
    word_bytes = 4
    subnormal_abs_error = Fraction(1, 2 ** 150)   # half the smallest subnormal
    min_normal_log2 = -126
    float_posterior = True
    unit_roundoff = Fraction(1, 1 << 24)
    unit_roundoff_add = Fraction(1, 1 << 24)
    literal_width = 6
    # the runtime flags f below the certified floor (floor_raw: the binary32 bits of the least float32 >= the
    # floor; for f >= 0 the bits order as the values), so a posterior under underflow is never unflagged
    has_floor = True

    @classmethod
    def named(cls, base: str, frac: str, name: str) -> Float32Target:
        return cls()

    @property
    def c(self) -> Float32CTarget:
        return Float32CTarget(self)

    def from_fraction(self, x: Fraction) -> np.float32:
        return _float32_from_fraction(x)

    def to_fraction(self, raw) -> Fraction:
        return Fraction(float(raw))

    def mul(self, a, b):
        return np.float32(np.float32(a) * np.float32(b))

    def add(self, a, b):
        return np.float32(np.float32(a) + np.float32(b))

    def floor_raw_of(self, floor: Fraction) -> int:
        """The bits of the least binary32 value >= floor (the runtime's floor_raw)."""
        x = _float32_from_fraction(Fraction(floor))
        if Fraction(float(x)) < floor:
            x = np.nextafter(x, np.float32(np.inf), dtype=np.float32)
        return int(np.float32(x).view(np.uint32))

    def posterior(self, d, f, floor_raw=0):
        if f == 0:
            return np.float32(0.0), True
        low = int(np.float32(f).view(np.uint32)) < floor_raw
        if np.float32(d) >= np.float32(f):              # clamped to ONE (the exact posterior is at most 1)
            return np.float32(1.0), low
        return np.float32(np.float32(d) / np.float32(f)), low

    def posterior_to_fraction(self, q) -> Fraction:
        return Fraction(float(q))

    def vfull(self, raw, n: int):
        return np.full(n, raw, dtype=np.float32)

    def vwhere(self, cond, a, b):
        return np.where(cond, a, b).astype(np.float32)

    def vmul(self, a, b):
        return (a * b).astype(np.float32)

    def vadd(self, a, b):
        return (a + b).astype(np.float32)

    def vposterior(self, d, f, floor_raw=0):
        zero = f == 0
        with np.errstate(divide="ignore", invalid="ignore"):
            q = (d / np.where(zero, np.float32(1), f)).astype(np.float32)
        low = np.asarray(f, dtype=np.float32).view(np.uint32) < np.uint32(floor_raw)
        q = np.where(np.asarray(d, dtype=np.float32) >= f, np.float32(1), q)   # clamped to ONE
        return np.where(zero, np.float32(0), q).astype(np.float32), zero | low

    def vexport(self, a):
        return a.astype(np.float32)

    def posterior_export(self, q):
        return q.astype(np.float32)


class Float32CTarget(CTarget):
    """The C of float32: the C float operators (no division state: f is divided directly)."""

    word = "float"
    prob = "float"
    zero_test = "((x) == 0.0f)"
    unrolled = (2, 3, 4)

    bad_prob = "(-1.0f)"                  # posteriors and words are never negative
    bad_word = "(-1.0f)"
    is_bad_word = "((x) < 0.0f)"

    def describe(self) -> str:
        return "IEEE binary32 float, round to nearest even, no FMA contraction (-ffp-contract=off)"

    def defines(self) -> str:
        return "#define ISWHM_ONE 1.0f\n#define ISWHM_ZERO 0.0f\n"

    def literal(self, raw) -> str:
        return float(np.float32(raw)).hex() + "f"

    def parse_literal(self, tok):
        if not tok.endswith("f"):
            raise ValueError(tok)
        return np.float32(float.fromhex(tok[:-1]))

    # f's binary32 bits through a C99 compound literal of a union (for f >= 0 they order as the values)
    below_floor = "(ISWHM_IS_ZERO(f) || ((union { iswhm_word_t w; uint32_t u; }){ f }).u < ISWHM_FLOOR_RAW)"

    def ops(self) -> str:
        return """static iswhm_word_t iswhm_mul(iswhm_word_t a, iswhm_word_t b)
{
    return a * b;
}

static iswhm_word_t iswhm_add(iswhm_word_t a, iswhm_word_t b)
{
    return a + b;
}
"""

    def div_ops(self) -> str:
        return """static iswhm_prob_t iswhm_div(iswhm_word_t d, iswhm_word_t f)
{
    return f == 0.0f ? 0.0f : (d >= f ? 1.0f : d / f);   /* clamped to ONE: d < f gives at most 1 */
}
"""
