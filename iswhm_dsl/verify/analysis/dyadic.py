"""Rounding up to a short dyadic: keeps the exact rational arithmetic of the error bounds small."""
from __future__ import annotations

from fractions import Fraction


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
