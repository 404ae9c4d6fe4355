"""Arithmetic over a prime field GF(p) and an upward evaluation of a circuit in it, batched.

Exact rationals map into the field as ``num * den^(-1) mod p``. Values are NumPy arrays with a
leading batch axis: ``uint64`` for p = 2^61 - 1 (products through 31-bit limbs, :mod:`m61`) or
``int64`` for primes below 2^31 (products fit directly).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.verify.analysis import m61

P61 = 2 ** 61 - 1          # Mersenne prime used for Schwartz-Zippel identity testing
P31 = 2 ** 31 - 1          # Mersenne prime for fast int64 batches (diagnosability)
P31B = 2 ** 31 - 19        # a second prime below 2^31, for a double check
MAX_CELLS = 20_000_000     # nodes x batch of one evaluation (160 MB of 64-bit values)


def batch_size(n_nodes: int, wanted: int, cells: int = MAX_CELLS) -> int:
    """How many evidence sets one evaluation may hold so that nodes x batch stays within ``cells``."""
    return max(1, min(wanted, cells // max(n_nodes, 1)))


def to_field(x: Fraction | int, p: int) -> int:
    """The image of an exact rational in GF(p); raises ZeroDivisionError if p divides the denominator."""
    x = Fraction(x)
    den = x.denominator % p
    if den == 0:
        raise ZeroDivisionError(f"{p} divides the denominator of {x}")
    return x.numerator % p * pow(den, -1, p) % p


class _Small:
    """GF(p) for p < 2^31 in int64: products < 2^62 fit; sums of < 2^32 residues fit."""

    dtype = np.int64

    def __init__(self, p: int):
        self.p = p

    def mul(self, a, b):
        return a * b % self.p

    def add(self, a, b):
        return (a + b) % self.p

    def sum_axis(self, a, axis: int):
        return a.sum(axis=axis) % self.p

    def reduceat_add(self, a, starts, counts):
        return np.add.reduceat(a, starts, axis=0) % self.p


class _Mersenne61:
    """GF(2^61 - 1) in uint64 with limb products (see :mod:`iswhm_dsl.verify.analysis.m61`)."""

    dtype = np.uint64
    p = P61

    def mul(self, a, b):
        return m61.mul(a, b)

    def add(self, a, b):
        return m61.add(a, b)

    def sum_axis(self, a, axis: int):
        return m61.sum_axis(a, axis)

    def reduceat_add(self, a, starts, counts):
        return m61.reduceat_add(a, starts, counts)


def arith(p: int):
    """Vectorised arithmetic of GF(p) for the primes used here (2^61 - 1 and primes below 2^31)."""
    if p == P61:
        return _Mersenne61()
    if p < 2 ** 31:
        return _Small(p)
    raise ValueError(f"no vectorised arithmetic for p = {p}")


def dtype_for(p: int):
    return arith(p).dtype


def full(batch: int, value: int, p: int) -> np.ndarray:
    return np.full(batch, value % p, dtype=dtype_for(p))


@dataclass
class _Level:
    add_nodes: np.ndarray      # ADD nodes of this level
    add_kids: np.ndarray       # their children, concatenated
    add_starts: np.ndarray     # reduceat offsets into add_kids
    add_counts: np.ndarray     # children per ADD node
    mul_nodes: np.ndarray
    mul_kids: list             # mul_kids[k] = (positions among mul_nodes with arity > k, k-th children)
    mul_flat: np.ndarray       # their children, concatenated (for reduceat)
    mul_starts: np.ndarray


_PLANS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _plan(circuit) -> list[_Level]:
    """Nodes grouped by height (longest path down to a leaf); each level only needs lower ones."""
    plan = _PLANS.get(circuit)
    if plan is not None:
        return plan
    from iswhm_dsl.ac.circuit import Op

    ops = circuit.op.tolist()
    offs = circuit.offsets.tolist()
    ch = circuit.children.tolist()
    n = len(ops)
    height = [0] * n
    for i in range(n):
        a, b = offs[i], offs[i + 1]
        if b > a:
            height[i] = 1 + max(height[k] for k in ch[a:b])
    by_level: dict[int, list[int]] = {}
    for i in range(n):
        if ops[i] in (Op.ADD, Op.MUL, Op.MAX):
            by_level.setdefault(height[i], []).append(i)
    plan = []
    for h in sorted(by_level):
        nodes = by_level[h]
        for i in nodes:
            if ops[i] == Op.MAX:
                raise ValueError(f"node {i}: MAX has no meaning in a sum-product identity test")
        adds = [i for i in nodes if ops[i] == Op.ADD]
        muls = [i for i in nodes if ops[i] == Op.MUL]
        add_kids = [k for i in adds for k in ch[offs[i]:offs[i + 1]]]
        add_counts = [offs[i + 1] - offs[i] for i in adds]
        starts = np.cumsum([0] + add_counts)[:-1]
        mul_kids = []
        arity = [offs[i + 1] - offs[i] for i in muls]
        for k in range(max(arity, default=0)):
            pos = [j for j, a in enumerate(arity) if a > k]
            mul_kids.append((np.asarray(pos, dtype=np.int64),
                             np.asarray([ch[offs[muls[j]] + k] for j in pos], dtype=np.int64)))
        mul_flat = [k for i in muls for k in ch[offs[i]:offs[i + 1]]]
        mul_starts = np.cumsum([0] + arity)[:-1]
        plan.append(_Level(np.asarray(adds, dtype=np.int64), np.asarray(add_kids, dtype=np.int64),
                           np.asarray(starts, dtype=np.int64), np.asarray(add_counts, dtype=np.int64),
                           np.asarray(muls, dtype=np.int64), mul_kids,
                           np.asarray(mul_flat, dtype=np.int64), np.asarray(mul_starts, dtype=np.int64)))
    _PLANS[circuit] = plan
    return plan


def evaluate_circuit(circuit, leaf_values: list, p: int, batch: int) -> np.ndarray:
    """Upward pass over GF(p): ``leaf_values[i]`` is an int or a (batch,) array for every leaf ``i``.

    Returns the root's values, shape (batch,). Level by level (nodes of equal height at once), so the
    Python overhead is per level, not per node. MAX nodes have no meaning over a field: ValueError.
    """
    from iswhm_dsl.ac.circuit import Op

    ar = arith(p)
    n = circuit.n_nodes
    plan = _plan(circuit)
    values = np.zeros((n, batch), dtype=ar.dtype)
    ops = circuit.op
    for i in np.flatnonzero((ops == Op.INDICATOR) | (ops == Op.PARAM)):
        v = leaf_values[i]
        values[i] = v.astype(ar.dtype) if isinstance(v, np.ndarray) else int(v) % p
    for level in plan:
        if level.add_nodes.size:
            values[level.add_nodes] = ar.reduceat_add(values[level.add_kids], level.add_starts, level.add_counts)
        if level.mul_nodes.size:
            acc = None
            for pos, kid in level.mul_kids:
                if acc is None:
                    acc = values[kid].copy()
                else:
                    acc[pos] = ar.mul(acc[pos], values[kid])
            values[level.mul_nodes] = acc
    return values[circuit.root].copy()


def evaluate_support(circuit, leaf_bits: list, words: int) -> np.ndarray:
    """Which evidence sets have f(lambda(e)) > 0, 64 evidence sets per uint64 word.

    With non-negative parameters a sum is positive iff some child is and a product iff every child
    is, so OR and AND over bit-packed words decide positivity exactly (no rounding, no underflow).
    ``leaf_bits[i]``: a (words,) uint64 array for indicators; PARAM leaves are derived from their
    exact value. Returns the root's (words,) bits.
    """
    from iswhm_dsl.ac.circuit import Op

    n = circuit.n_nodes
    ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    values = np.zeros((n, words), dtype=np.uint64)
    ops = circuit.op
    for i in np.flatnonzero(ops == Op.INDICATOR):
        values[i] = leaf_bits[i]
    for i in np.flatnonzero(ops == Op.PARAM):
        values[i] = ones if circuit.param_exact[i] > 0 else np.uint64(0)
    for level in _plan(circuit):
        if level.add_nodes.size:
            values[level.add_nodes] = np.bitwise_or.reduceat(values[level.add_kids], level.add_starts, axis=0)
        if level.mul_nodes.size:
            values[level.mul_nodes] = np.bitwise_and.reduceat(values[level.mul_flat], level.mul_starts, axis=0)
    return values[circuit.root].copy()


def pack_evidence(circuit, n_vars: int, evidence: list[dict[int, int]]) -> tuple[list, int]:
    """Bit-packed indicator values: bit t of word t // 64 is 1 iff evidence t allows that state."""
    from iswhm_dsl.ac.circuit import Op

    b = len(evidence)
    words = (b + 63) // 64
    obs = np.full((n_vars, words * 64), -1, dtype=np.int64)
    for t, e in enumerate(evidence):
        for v, s in e.items():
            obs[v, t] = s
    leaf: list = [None] * circuit.n_nodes
    for i in np.flatnonzero(circuit.op == Op.INDICATOR):
        v, s = int(circuit.ind_var[i]), int(circuit.ind_state[i])
        allowed = (obs[v] == -1) | (obs[v] == s)
        leaf[i] = np.packbits(allowed.reshape(words, 64), axis=1, bitorder="little").view(np.uint64).reshape(words)
    return leaf, words


def unpack(bits: np.ndarray, count: int) -> np.ndarray:
    """The first ``count`` booleans of bit-packed words (inverse of :func:`pack_evidence`'s layout)."""
    as_bytes = bits.astype(np.uint64).view(np.uint8)
    return np.unpackbits(as_bytes, bitorder="little").astype(bool)[:count]


def evaluate_float(circuit, leaf_values: list, batch: int) -> np.ndarray:
    """The same level-by-level upward pass in float64 (for magnitudes in reports, not for proofs)."""
    from iswhm_dsl.ac.circuit import Op

    values = np.zeros((circuit.n_nodes, batch), dtype=np.float64)
    ops = circuit.op
    for i in np.flatnonzero((ops == Op.INDICATOR) | (ops == Op.PARAM)):
        v = leaf_values[i]
        values[i] = v if isinstance(v, np.ndarray) else float(v)
    for level in _plan(circuit):
        if level.add_nodes.size:
            values[level.add_nodes] = np.add.reduceat(values[level.add_kids], level.add_starts, axis=0)
        if level.mul_nodes.size:
            values[level.mul_nodes] = np.multiply.reduceat(values[level.mul_flat], level.mul_starts, axis=0)
    return values[circuit.root].copy()
