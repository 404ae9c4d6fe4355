"""Numeric targets of the runtime (contracts/fixedpoint.md): raw formats and the exact integer semantics
of mul / add / posterior division, on Python scalars and on NumPy vectors (one value per evidence set).

========  ===========================================  ==========================================
target    raw value                                    value of raw
========  ===========================================  ==========================================
q15       int in [0, 2^16)  (C: uint16_t)              raw / 2^F, F = 15 unless parameterised
q31       int in [0, 2^32)  (C: uint32_t)              raw / 2^F, F = 31 unless parameterised
float32   numpy.float32                                IEEE binary32
bfp32     (m, e): m in {0} u [2^31, 2^32), int e       m * 2^e; zero is (0, 0)
========  ===========================================  ==========================================

Posteriors: q formats return a raw word of the same format (clamped to ONE), float32 a float32, and
bfp32 a Q1.31 ``uint32`` (raw / 2^31, clamped to 2^31). The bfp32 posterior division (the contract
leaves the rounding detail to this module): ``q = (md << 32) // mf``, then with ``s = ed - ef - 1``
the Q1.31 result is ``q << s`` when ``s >= 0`` and ``(q + (1 << (sh-1))) >> sh`` with ``sh = -s`` when
``s < 0`` (``0`` when ``sh > 63``), clamped to ``1 << 31``; ``md == 0`` gives 0; ``mf == 0`` gives 0
and the below-floor flag.

Vector forms (``v*`` methods) work on ``uint64`` arrays for the q formats (wrapped to the word exactly
as C's assignment to ``uint16_t``/``uint32_t`` does), ``float32`` arrays, and for bfp32 a pair
``(m: uint64 array, e: int64 array)``. :func:`get_target` parses the CLI names ``q15``, ``q31``,
``float32``, ``bfp32`` and parameterised q formats ``q31@30`` (word of q31, 30 fractional bits).
"""
from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

TARGET_NAMES = ("q15", "q31", "float32", "bfp32")


def round_half_up(x: Fraction) -> int:
    """Nearest integer to a non-negative Fraction, ties away from zero."""
    if x < 0:
        raise ValueError(f"negative value {x}")
    return (2 * x.numerator + x.denominator) // (2 * x.denominator)


def floor_log2(x: Fraction) -> int:
    """The integer t with 2^t <= x < 2^(t+1), for x > 0."""
    n, d = x.numerator, x.denominator
    t = n.bit_length() - d.bit_length()
    if (n << max(-t, 0)) < (d << max(t, 0)):
        t -= 1
    return t


class Target:
    """A numeric target: subclasses fix the raw format and the exact operation semantics."""

    name: str = ""
    kind: str = ""            # "fixed" | "float" | "bfp"
    word_bits: int = 0
    exact_add = False         # addition exact (integers mod 2^w: the q formats)
    has_floor = False         # posteriors certified above a P(e) floor, flagged below it (the q formats)
    posterior_frac_bits = 0   # a raw posterior is an integer times 2^-posterior_frac_bits (float32: the value)
    unit_roundoff: Fraction | None = None   # relative rounding unit of an operation (None: q formats, absolute)

    @property
    def one(self):
        return self.from_fraction(Fraction(1))

    @property
    def zero(self):
        return self.from_fraction(Fraction(0))

    def is_zero(self, x):
        """Whether raw word(s) ``x`` are ZERO (a scalar, or elementwise on a vector)."""
        return x == 0

    def __repr__(self) -> str:
        return f"<target {self.name}>"

    def __eq__(self, other) -> bool:
        return isinstance(other, Target) and other.name == self.name

    def __hash__(self) -> int:
        return hash(self.name)


@dataclass(frozen=True, eq=False)
class FixedTarget(Target):
    """Unsigned fixed point with ``frac_bits`` fractional bits in a ``word_bits`` word (Q(W-F).F)."""

    word_bits: int = 16
    frac_bits: int = 15
    base: str = "q15"
    kind: str = "fixed"
    exact_add = True
    has_floor = True

    def __post_init__(self):
        if not (1 <= self.frac_bits < self.word_bits):
            raise ValueError(f"{self.base}: fractional bits must be in 1..{self.word_bits - 1}, not {self.frac_bits}")

    @property
    def name(self) -> str:
        default = {"q15": 15, "q31": 31}[self.base]
        return self.base if self.frac_bits == default else f"{self.base}@{self.frac_bits}"

    @property
    def mask(self) -> int:
        return (1 << self.word_bits) - 1

    @property
    def posterior_frac_bits(self) -> int:
        return self.frac_bits

    @property
    def lsb(self) -> Fraction:
        return Fraction(1, 1 << self.frac_bits)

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
    u = Fraction(1, 1 << 24)
    unit_roundoff = u

    def from_fraction(self, x: Fraction) -> np.float32:
        return _float32_from_fraction(x)

    def to_fraction(self, raw) -> Fraction:
        return Fraction(float(raw))

    def mul(self, a, b):
        return np.float32(np.float32(a) * np.float32(b))

    def add(self, a, b):
        return np.float32(np.float32(a) + np.float32(b))

    def posterior(self, d, f, floor_raw=0):
        if f == 0:
            return np.float32(0.0), True
        return np.float32(np.float32(d) / np.float32(f)), False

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
        return np.where(zero, np.float32(0), q).astype(np.float32), zero

    def vexport(self, a):
        return a.astype(np.float32)

    def posterior_export(self, q):
        return q.astype(np.float32)


BFP_DTYPE = np.dtype([("m", "<u4"), ("e", "<i4")])
_M31, _M32 = 1 << 31, 1 << 32


@dataclass(frozen=True, eq=False)
class BfpTarget(Target):
    """Block floating point per value: 32-bit normalised mantissa and an int32 exponent, integers only."""

    kind: str = "bfp"
    word_bits: int = 32
    name: str = "bfp32"
    u = Fraction(1, 1 << 31)                  # contract's per-rounding unit for mul
    u_add = Fraction(1, 1 << 31) + Fraction(1, 1 << 62)   # add: + alignment truncation
    unit_roundoff = u_add                     # the larger of the two
    posterior_frac_bits = 31                  # posteriors are Q1.31

    def is_zero(self, x):
        return x[0] == 0                      # a zero mantissa (scalar (m, e), or the mantissa vector)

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


def get_target(name: str) -> Target:
    """Target for a CLI name: q15, q31, float32, bfp32, or qW@F (q15@14, q31@30)."""
    text = name.strip().lower()
    base, _, frac = text.partition("@")
    if base in ("q15", "q31"):
        word = 16 if base == "q15" else 32
        F = {"q15": 15, "q31": 31}[base]
        if frac:
            if not frac.isdigit():
                raise ValueError(f"fractional bits of {name!r} must be an integer")
            F = int(frac)
        return FixedTarget(word_bits=word, frac_bits=F, base=base)
    if frac:
        raise ValueError(f"{base} takes no fractional-bit parameter")
    if text == "float32":
        return Float32Target()
    if text == "bfp32":
        return BfpTarget()
    raise ValueError(f"unknown target {name!r} (choose from {', '.join(TARGET_NAMES)}, or q15@F / q31@F)")
