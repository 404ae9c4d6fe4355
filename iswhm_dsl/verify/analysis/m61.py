"""Vectorised arithmetic modulo the Mersenne prime p = 2^61 - 1 in NumPy uint64 (no Python ints).

Products are formed from 31-bit limbs so nothing exceeds 64 bits; 2^61 = 1 (mod p) folds the high
parts back. Inputs and outputs are reduced residues in [0, p).
"""
from __future__ import annotations

import numpy as np

P = (1 << 61) - 1
_P = np.uint64(P)
_M31 = np.uint64((1 << 31) - 1)
_M30 = np.uint64((1 << 30) - 1)
_S31 = np.uint64(31)
_S30 = np.uint64(30)
_S61 = np.uint64(61)
_ONE = np.uint64(1)


def _fold(x: np.ndarray) -> np.ndarray:
    """x < 2^64 -> x mod p."""
    x = (x & _P) + (x >> _S61)
    x = (x & _P) + (x >> _S61)
    return np.where(x >= _P, x - _P, x)


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b mod p, elementwise (broadcasting), for residues a, b < p."""
    a = np.asarray(a, dtype=np.uint64)
    b = np.asarray(b, dtype=np.uint64)
    ah, al = a >> _S31, a & _M31          # ah < 2^30, al < 2^31
    bh, bl = b >> _S31, b & _M31
    high = (ah * bh) << _ONE               # ah*bh*2^62 = 2*ah*bh (mod p), < 2^61
    mid = ah * bl + al * bh                # < 2^62
    mid = (mid >> _S30) + ((mid & _M30) << _S31)   # mid*2^31 = (mid>>30)*2^61 + (mid&(2^30-1))*2^31
    low = al * bl                          # < 2^62
    return _fold(_fold(high + mid) + low)


def add(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    s = np.asarray(a, dtype=np.uint64) + np.asarray(b, dtype=np.uint64)   # < 2^62
    return np.where(s >= _P, s - _P, s)


def sum_axis(a: np.ndarray, axis: int) -> np.ndarray:
    """Sum mod p along an axis, in blocks of 4 so partial sums stay below 2^64."""
    a = np.moveaxis(np.asarray(a, dtype=np.uint64), axis, 0)
    acc = np.zeros(a.shape[1:], dtype=np.uint64)
    for start in range(0, a.shape[0], 4):
        acc = _fold(acc + a[start:start + 4].sum(axis=0, dtype=np.uint64))
    return acc


def reduceat_add(a: np.ndarray, starts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Segment sums mod p of the rows of ``a`` (segments given by start and length)."""
    out = np.zeros((len(starts),) + a.shape[1:], dtype=np.uint64)
    for k in range(int(counts.max(initial=0))):
        pos = np.flatnonzero(counts > k)
        out[pos] = add(out[pos], a[starts[pos] + k])
    return out
