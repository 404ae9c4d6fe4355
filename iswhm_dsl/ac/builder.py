"""Hash-consed construction of circuit nodes, one at a time or a whole factor table at once.

Node ids are plain ints in creation order (so children always precede parents). Two sentinels
stand for constants that are never materialised inside products and sums: ``ZERO`` (the term
vanishes: zero parameters are pruned) and ``ONE`` (the child is dropped: ones are folded). A unique
table keyed by ``(op, children)`` makes equal sub-circuits one node; children of the commutative
ops are sorted, so equal sets of children give equal keys. Equal parameter values of one CPT are
one PARAM node listing all the CPT entries it stands for (local structure, as ACE's encoding).
:meth:`Builder.finish` flattens nested sums/products, drops dead nodes and returns a Circuit.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Sequence

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op

ZERO = -1
ONE = -2
_BIG = np.iinfo(np.int64).max  # sorts ONE sentinels to the end of a row


def _unique_rows(block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of a non-negative int64 matrix and the index of each row's copy (sorted order)."""
    rows, width = block.shape
    bits = max(int(block.max()).bit_length(), 1)
    if bits * width <= 63:  # pack each row into one integer: a 1-D unique is much faster
        key = np.zeros(rows, dtype=np.int64)
        for j in range(width):
            key = (key << bits) | block[:, j]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        return block[first], inverse.reshape(-1)
    uniq, inverse = np.unique(block, axis=0, return_inverse=True)
    return uniq, inverse.reshape(-1)


class Builder:
    """A unique table of nodes; indicators for every (variable, state) are created first."""

    def __init__(self, var_names: Sequence[str], var_states: Sequence[Sequence[str]]):
        self.var_names = tuple(var_names)
        self.var_states = tuple(tuple(s) for s in var_states)
        # Nodes are stored as segments (op, arity, flat children arrays) in creation order; single
        # nodes collect in small buffers that become a segment before each bulk append.
        self.n = 0
        self._segments: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._buf_ops: list[int] = []
        self._buf_arity: list[int] = []
        self._buf_kids: list[int] = []
        self.table: dict[tuple, int] = {}
        self.leaf: dict[int, tuple] = {}          # id -> (v, s) for indicators, (Fraction, entries) for params
        self.param_ids: dict[tuple[int, Fraction], int] = {}
        self.indicators: list[np.ndarray] = []
        for v, states in enumerate(self.var_states):
            ids = [self._new(Op.INDICATOR, ()) for _ in states]
            for s, i in enumerate(ids):
                self.leaf[i] = (v, s)
            self.indicators.append(np.asarray(ids, dtype=np.int64))
        self._const: dict[Fraction, int] = {}

    # ---- leaves --------------------------------------------------------------------------------
    def _new(self, op: int, kids: tuple[int, ...]) -> int:
        i = self.n
        self.n += 1
        self._buf_ops.append(int(op))
        self._buf_arity.append(len(kids))
        self._buf_kids.extend(kids)
        return i

    def ops_leaf_kind(self, i: int) -> int:
        """INDICATOR or PARAM for a leaf node id."""
        return Op.PARAM if isinstance(self.leaf[i][0], Fraction) else Op.INDICATOR

    def _flush(self) -> None:
        if self._buf_ops:
            self._segments.append((np.asarray(self._buf_ops, dtype=np.int64),
                                   np.asarray(self._buf_arity, dtype=np.int64),
                                   np.asarray(self._buf_kids, dtype=np.int64)))
            self._buf_ops, self._buf_arity, self._buf_kids = [], [], []

    def _append(self, op: int, kids: np.ndarray) -> None:
        """New nodes, one per row of ``kids`` (all with the same number of children)."""
        self._flush()
        m, c = kids.shape
        self._segments.append((np.full(m, int(op), dtype=np.int64), np.full(m, c, dtype=np.int64),
                               np.ascontiguousarray(kids, dtype=np.int64).reshape(-1)))
        self.n += m

    def param(self, var: int, value: Fraction, entries: tuple[tuple[int, int, int], ...]) -> int:
        """The node for the CPT entries ``entries`` of ``var``, all equal to ``value``: ZERO, ONE or a PARAM."""
        if value.numerator == 0:
            return ZERO
        if value.denominator == 1:
            return ONE
        key = (var, value)
        i = self.param_ids.get(key)
        if i is None:
            i = self._new(Op.PARAM, ())
            self.param_ids[key] = i
            self.leaf[i] = (value, list(entries))
        else:
            self.leaf[i][1].extend(entries)
        return i

    def constant(self, value: Fraction) -> int:
        """A materialised constant (a PARAM standing for no CPT entry), for the rare sum with a 1 term."""
        i = self._const.get(value)
        if i is None:
            i = self._new(Op.PARAM, ())
            self.leaf[i] = (Fraction(value), [])
            self._const[value] = i
        return i

    # ---- inner nodes ---------------------------------------------------------------------------
    def intern(self, op: int, kids: tuple[int, ...]) -> int:
        key = (op, kids)
        i = self.table.get(key)
        if i is None:
            i = self._new(op, kids)
            self.table[key] = i
        return i

    def _intern_rows(self, op: int, rows: np.ndarray, count: np.ndarray, out: np.ndarray, where: np.ndarray) -> None:
        """One new node per distinct sorted row (its first count[j] entries are the children) -> out[where[j]].

        Rows made by one elimination step each contain a node of that step (its variable's
        indicator, or a product made in the step), so they never equal a node of another step:
        distinct rows within the call are new nodes and need no global lookup. :meth:`finish`
        re-hashes every node anyway, so the circuit stays hash-consed whatever the caller does.
        """
        for c in np.unique(count).tolist():
            sel = count == c
            block = rows[sel, :c]
            if block.shape[0] > 1:
                uniq, inverse = _unique_rows(block)
            else:
                uniq, inverse = block, np.zeros(1, dtype=np.int64)
            self._append(op, uniq)
            out[where[sel]] = self.n - uniq.shape[0] + inverse

    def multiply_rows(self, m: np.ndarray) -> np.ndarray:
        """Product of each row of ``m`` (node ids or sentinels): ZERO if any is ZERO, ONEs dropped."""
        s = m.shape[0]
        out = np.full(s, ZERO, dtype=np.int64)
        live = np.flatnonzero(~(m == ZERO).any(axis=1))
        if live.size == 0:
            return out
        rows = m[live]
        rows = np.where(rows == ONE, _BIG, rows)
        rows.sort(axis=1)
        count = (rows != _BIG).sum(axis=1)
        out[live[count == 0]] = ONE
        single = count == 1
        out[live[single]] = rows[single, 0]
        many = count >= 2
        if many.any():
            self._intern_rows(Op.MUL, rows[many], count[many], out, live[many])
        return out

    def sum_rows(self, m: np.ndarray, op: int = Op.ADD) -> np.ndarray:
        """Sum (or max) of each row of ``m``: ZEROs dropped; a ONE term becomes a constant node."""
        s = m.shape[0]
        out = np.full(s, ZERO, dtype=np.int64)
        if (m == ONE).any():
            m = np.where(m == ONE, self.constant(Fraction(1)), m)
        rows = np.where(m == ZERO, _BIG, m)
        rows.sort(axis=1)
        count = (rows != _BIG).sum(axis=1)
        single = count == 1
        out[single] = rows[single, 0]
        many = np.flatnonzero(count >= 2)
        if many.size:
            self._intern_rows(op, rows[many], count[many], out, many)
        return out

    def lambda_sum(self, var: int, lams: tuple[int, ...], op: int = Op.ADD) -> int:
        """ADD (or MAX) of some indicators of one variable: the merged states of a local-structure class."""
        return self.intern(op, tuple(sorted(lams)))

    def multiply(self, kids: Sequence[int]) -> int:
        """Scalar product (same folding rules as :meth:`multiply_rows`)."""
        return int(self.multiply_rows(np.asarray([list(kids)], dtype=np.int64).reshape(1, -1))[0])

    # ---- final pass ----------------------------------------------------------------------------
    def finish(self, root: int, order: Sequence[str] = (), width: int = 0) -> Circuit:
        """Flatten single-parent ADD-in-ADD / MUL-in-MUL / MAX-in-MAX, drop dead nodes, re-hash.

        Whole-array passes (no per-node Python): reachability by frontiers, reference counts by
        bincount, each inlined node's edges handed to its first non-inlined ancestor, then equal
        (op, children) nodes merged until none are left. Node order (hence ids) follows creation
        order, so the result is deterministic. Indicators are kept even when unreferenced.
        """
        if root == ONE:
            root = self.constant(Fraction(1))
        elif root == ZERO:
            root = self.constant(Fraction(0))
        self._flush()
        ops = np.concatenate([seg[0] for seg in self._segments])
        arity = np.concatenate([seg[1] for seg in self._segments])
        children = np.concatenate([seg[2] for seg in self._segments])
        n = ops.size
        offsets = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(arity, out=offsets[1:])
        idt = np.int32 if n < 2**31 - 1 else np.int64  # node ids: halve the memory of big circuits
        children = children.astype(idt)
        parent = np.repeat(np.arange(n, dtype=idt), arity)
        alive = np.zeros(n, dtype=bool)
        alive[root] = True
        frontier = np.asarray([root], dtype=np.int64)
        while frontier.size:
            kids = children[_ranges(offsets[frontier], arity[frontier])]
            kids = np.unique(kids)
            kids = kids[~alive[kids]]
            alive[kids] = True
            frontier = kids
        alive[ops == Op.INDICATOR] = True
        live_edge = alive[parent]
        ref = np.bincount(children[live_edge], minlength=n)
        parent_of = np.full(n, -1, dtype=idt)
        parent_of[children[live_edge]] = parent[live_edge]
        ids = np.arange(n, dtype=idt)
        inl = alive & (ops >= Op.ADD) & (ref == 1) & (ids != root)
        inl &= ops[np.maximum(parent_of, 0)] == ops
        owner = ids.copy()
        top = parent_of[inl]
        while True:  # pointer jumping to the first ancestor that is not inlined
            up = inl[top]
            if not up.any():
                break
            top = np.where(up, parent_of[top], top)
        owner[inl] = top
        keep_edge = live_edge & ~inl[children]
        p_old, c_old = owner[parent[keep_edge]], children[keep_edge]
        del parent, children, live_edge, keep_edge, ref, parent_of, owner, ids, offsets, arity
        kept = alive & ~inl
        canon = np.arange(n, dtype=idt)  # old id -> old id of the node it merges into
        while True:
            keep_ids = np.flatnonzero(kept)
            new_id = np.full(n, -1, dtype=idt)
            new_id[keep_ids] = np.arange(keep_ids.size, dtype=idt)
            p_new, c_new = new_id[p_old], new_id[canon[c_old]]
            sort = np.lexsort((c_new, p_new))
            p_new, c_new = p_new[sort], c_new[sort]
            del sort
            m = keep_ids.size
            new_arity = np.bincount(p_new, minlength=m)
            new_ops = ops[keep_ids]
            merged = _merge_equal(new_ops, new_arity, c_new)
            if merged is None:
                break
            # merged[j] = index (new numbering) of the node that node j equals
            victims = np.flatnonzero(merged != np.arange(m))
            canon[keep_ids[victims]] = keep_ids[merged[victims]]
            kept[keep_ids[victims]] = False
            still = kept[p_old]
            p_old, c_old = p_old[still], c_old[still]
        new_offsets = np.zeros(m + 1, dtype=np.int64)
        np.cumsum(new_arity, out=new_offsets[1:])
        ind_var = np.full(m, -1, dtype=np.int32)
        ind_state = np.full(m, -1, dtype=np.int32)
        value = np.zeros(m, dtype=np.float64)
        exact: list = [None] * m
        entries: list = [()] * m
        leaves = np.flatnonzero(new_ops <= Op.PARAM)
        for j, i in zip(leaves.tolist(), keep_ids[leaves].tolist()):
            o = self.ops_leaf_kind(i)
            if o == Op.INDICATOR:
                ind_var[j], ind_state[j] = self.leaf[i]
            elif o == Op.PARAM:
                x, ent = self.leaf[i]
                value[j] = float(x)
                exact[j] = x
                entries[j] = tuple(sorted(ent))
        return Circuit(new_ops.astype(np.uint8), new_offsets, c_new.astype(np.int32), ind_var, ind_state, value,
                       tuple(exact), tuple(entries), int(new_id[root]), self.var_names, self.var_states,
                       tuple(order), int(width))


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenation of arange(s, s + l) for each (s, l)."""
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    before = np.cumsum(lengths) - lengths
    return np.repeat(starts - before, lengths) + np.arange(total, dtype=np.int64)


_MIX = np.random.default_rng(20240613).integers(1, 2**63 - 1, size=64, dtype=np.int64).astype(np.uint64) | np.uint64(1)


def _merge_equal(ops: np.ndarray, arity: np.ndarray, children: np.ndarray) -> np.ndarray | None:
    """For inner nodes with equal op and (sorted) children, the first one each equals; None if all differ.

    A 64-bit hash finds candidate groups; every candidate pair is then compared exactly.
    """
    m = ops.size
    if children.size == 0:
        return None
    offsets = np.zeros(m + 1, dtype=np.int64)
    np.cumsum(arity, out=offsets[1:])
    owner = np.repeat(np.arange(m, dtype=np.int32 if m < 2**31 - 1 else np.int64), arity)
    position = np.arange(children.size) - offsets[owner]
    with np.errstate(over="ignore"):
        term = (children.astype(np.uint64) + np.uint64(1)) * _MIX[position % 64] + position.astype(np.uint64)
        h = np.zeros(m, dtype=np.uint64)
        inner_starts = offsets[:-1][arity > 0]  # children are grouped by owner: segment sums
        h[arity > 0] = np.add.reduceat(term, inner_starts)
        h = h * np.uint64(0x9E3779B97F4A7C15) + ops.astype(np.uint64) * np.uint64(1000003) + arity.astype(np.uint64)
    inner = np.flatnonzero(arity > 0)
    hs = h[inner]
    order = np.argsort(hs, kind="stable")
    sorted_h = hs[order]
    dup = np.flatnonzero(sorted_h[1:] == sorted_h[:-1])
    if dup.size == 0:
        return None
    result = np.arange(m)
    first_of: dict[tuple, int] = {}
    candidates = np.unique(np.concatenate([inner[order[dup]], inner[order[dup + 1]]]))
    found = False
    for j in candidates.tolist():  # ascending: the first of equal nodes is kept
        key = (int(ops[j]), tuple(children[offsets[j]:offsets[j + 1]].tolist()))
        k = first_of.setdefault(key, j)
        if k != j:
            result[j] = k
            found = True
    return result if found else None
