"""The Circuit: an immutable arithmetic-circuit DAG held in flat NumPy arrays, in topological order.

Every evaluator, the verifier and the table generator read only this (docs/architecture.md, "The circuit").
Children are stored CSR-style: the children of node ``i`` are ``children[offsets[i]:offsets[i+1]]``
and every child index is smaller than its parent's, so a forward loop is an upward pass and a
reversed loop a downward pass.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cached_property

import numpy as np

from iswhm_dsl.errors import CircuitError


class Op(enum.IntEnum):
    """Node operations. Leaves are INDICATOR and PARAM; the rest are ops."""

    INDICATOR = 0   # lambda_x: leaf, one per (variable, state)
    PARAM = 1       # theta: leaf with an exact value and the CPT entries it stands for
    ADD = 2
    MUL = 3
    MAX = 4         # only in max-product (MPE/MAP) circuits


LEAF_OPS = frozenset({Op.INDICATOR, Op.PARAM})
INNER_OPS = frozenset({Op.ADD, Op.MUL, Op.MAX})


@dataclass(frozen=True, eq=False)
class Circuit:
    """A compiled network polynomial f(lambda); f(lambda(e)) = P(e)."""

    op: np.ndarray            # uint8 (n,)
    offsets: np.ndarray       # int64 (n+1,)
    children: np.ndarray      # int32 (edges,)
    ind_var: np.ndarray       # int32 (n,), -1 for non-indicators
    ind_state: np.ndarray     # int32 (n,), -1 for non-indicators
    param_value: np.ndarray   # float64 (n,), 0.0 for non-parameters
    param_exact: tuple        # len n: Fraction for PARAM nodes, None elsewhere
    param_entries: tuple      # len n: tuple of (var_index, row, state) for PARAM nodes, () elsewhere
    root: int
    var_names: tuple[str, ...]
    var_states: tuple[tuple[str, ...], ...]
    order: tuple[str, ...] = ()
    width: int = 0
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    # ---- sizes ---------------------------------------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return int(self.op.shape[0])

    @property
    def n_edges(self) -> int:
        return int(self.children.shape[0])

    def children_of(self, i: int) -> np.ndarray:
        return self.children[self.offsets[i]:self.offsets[i + 1]]

    # ---- indicator lookup ----------------------------------------------------------------------
    @cached_property
    def _indicator_table(self) -> list[np.ndarray]:
        table = [np.full(len(states), -1, dtype=np.int64) for states in self.var_states]
        for i in np.flatnonzero(self.op == Op.INDICATOR):
            v, s = int(self.ind_var[i]), int(self.ind_state[i])
            if 0 <= v < len(table) and 0 <= s < len(table[v]) and table[v][s] < 0:
                table[v][s] = i
        return table

    def indicator(self, var_index: int, state_index: int) -> int:
        """Node index of lambda_{var=state}, or -1 when there is none."""
        table = self._indicator_table
        if not (0 <= var_index < len(table)) or not (0 <= state_index < len(table[var_index])):
            return -1
        return int(table[var_index][state_index])

    def indicator_nodes(self) -> list[np.ndarray]:
        """Per variable, the node index of each state's indicator (copies; -1 where missing)."""
        return [t.copy() for t in self._indicator_table]

    # ---- invariants ----------------------------------------------------------------------------
    def problems(self) -> list[str]:
        """Every violated invariant as a message naming the node (empty when valid)."""
        out: list[str] = []
        n = self.n_nodes
        arrays = {"offsets": (self.offsets, n + 1), "ind_var": (self.ind_var, n),
                  "ind_state": (self.ind_state, n), "param_value": (self.param_value, n)}
        for name, (arr, length) in arrays.items():
            if arr.ndim != 1 or arr.shape[0] != length:
                out.append(f"array {name} has shape {arr.shape}, expected ({length},)")
        if len(self.param_exact) != n or len(self.param_entries) != n:
            out.append(f"param_exact/param_entries have lengths {len(self.param_exact)}/"
                       f"{len(self.param_entries)}, expected {n}")
        if len(self.var_names) != len(self.var_states):
            out.append("var_names and var_states differ in length")
        if out:
            return out
        if n == 0:
            return ["the circuit has no nodes"]
        if not (0 <= self.root < n):
            out.append(f"root {self.root} is not a node index (0..{n - 1})")
        offsets = self.offsets
        if offsets[0] != 0 or offsets[-1] != self.n_edges or np.any(np.diff(offsets) < 0):
            out.append("offsets are not a non-decreasing CSR index from 0 to the number of edges")
            return out
        ops = self.op.astype(np.int64)
        bad_op = np.flatnonzero((ops < 0) | (ops > int(Op.MAX)))
        if bad_op.size:
            out.append(f"node {int(bad_op[0])}: unknown op {int(ops[bad_op[0]])}")
            return out
        arity = np.diff(offsets)
        parent = np.repeat(np.arange(n), arity)
        bad_child = np.flatnonzero((self.children < 0) | (self.children >= parent))
        if bad_child.size:
            e = int(bad_child[0])
            out.append(f"node {int(parent[e])}: child {int(self.children[e])} is not an earlier node "
                       "(nodes must be in topological order)")
        leaf = (ops == Op.INDICATOR) | (ops == Op.PARAM)
        for i in np.flatnonzero(leaf & (arity != 0))[:1]:
            out.append(f"node {int(i)}: leaf {Op(int(ops[i])).name} has {int(arity[i])} children")
        for i in np.flatnonzero(~leaf & (arity == 0))[:1]:
            out.append(f"node {int(i)}: {Op(int(ops[i])).name} has no children")
        seen: dict[tuple[int, int], int] = {}
        n_vars = len(self.var_names)
        for i in np.flatnonzero(ops == Op.INDICATOR):
            v, s = int(self.ind_var[i]), int(self.ind_state[i])
            if not (0 <= v < n_vars) or not (0 <= s < len(self.var_states[v])):
                out.append(f"node {int(i)}: indicator for variable {v} state {s} is out of range")
            elif (v, s) in seen:
                out.append(f"node {int(i)}: second indicator for {self.var_names[v]}={self.var_states[v][s]} "
                           f"(first is node {seen[(v, s)]})")
            else:
                seen[(v, s)] = int(i)
        for v, states in enumerate(self.var_states):
            for s, state in enumerate(states):
                if (v, s) not in seen:
                    out.append(f"no indicator node for {self.var_names[v]}={state}")
                    break
        for i in range(n):
            o = ops[i]
            if o == Op.PARAM:
                x = self.param_exact[i]
                if not isinstance(x, Fraction) or x < 0:
                    out.append(f"node {i}: parameter value {x!r} is not a non-negative Fraction")
                elif float(x) != float(self.param_value[i]):
                    out.append(f"node {i}: float value {self.param_value[i]!r} is not the exact value {x}")
                entries = self.param_entries[i]
                if not isinstance(entries, tuple) or any(not isinstance(t, tuple) or len(t) != 3
                                                         for t in entries):
                    out.append(f"node {i}: param_entries must be a tuple of (var, row, state) triples")
                else:
                    for (v, _row, s) in entries:
                        if not (0 <= v < n_vars) or not (0 <= s < len(self.var_states[v])):
                            out.append(f"node {i}: parameter entry ({v}, {_row}, {s}) is out of range")
                            break
            else:
                if self.param_exact[i] is not None or self.param_entries[i] != ():
                    out.append(f"node {i}: {Op(int(o)).name} node carries parameter data")
                if o != Op.INDICATOR and (self.ind_var[i] != -1 or self.ind_state[i] != -1):
                    out.append(f"node {i}: {Op(int(o)).name} node carries indicator data")
            if len(out) > 20:
                break
        return out

    def check(self) -> "Circuit":
        """Raise :class:`CircuitError` (E400) naming the first violated invariants; return self."""
        problems = self.problems()
        if problems:
            shown = "; ".join(problems[:5]) + (f"; and {len(problems) - 5} more" if len(problems) > 5 else "")
            raise CircuitError.at("E400", f"invalid circuit: {shown}")
        return self

    # ---- statistics ----------------------------------------------------------------------------
    def depth(self) -> int:
        """Longest path (in edges) from the root down to a leaf; leaves have depth 0."""
        if "depth" not in self._cache:
            offs, ch = self.offsets.tolist(), self.children.tolist()
            d = [0] * self.n_nodes
            for i in range(self.n_nodes):
                a, b = offs[i], offs[i + 1]
                if b > a:
                    d[i] = max([d[c] for c in ch[a:b]]) + 1
            self._cache["depth"] = d[self.root] if d else 0
        return self._cache["depth"]

    @property
    def n_ops(self) -> int:
        """Op nodes (ADD, MUL, MAX), whatever their number of children."""
        return int(np.count_nonzero(self.op >= Op.ADD))

    @property
    def arith_ops(self) -> int:
        """Binary operations an evaluation performs: an op node of k children costs k - 1.

        Leaves have no children, so this is edges minus op nodes. It is the size compilers such as
        ACE and compiled-knowledge report (``number_of_operations``); ``ops`` counts n-ary nodes.
        """
        return self.n_edges - self.n_ops

    def stats(self) -> dict:
        """nodes, edges, ops (ADD+MUL+MAX nodes), arith_ops (edges - ops), depth, width of the order."""
        return {"nodes": self.n_nodes, "edges": self.n_edges, "ops": self.n_ops, "arith_ops": self.arith_ops,
                "depth": self.depth(), "width": int(self.width)}


def make_circuit(ops, child_lists, ind, params, root, var_names, var_states, order=(), width=0) -> Circuit:
    """Assemble a Circuit from per-node lists.

    ``ops``: op per node; ``child_lists``: tuple of child indices per node; ``ind``: dict node ->
    (var, state); ``params``: dict node -> (Fraction, entries tuple).
    """
    n = len(ops)
    offsets = np.zeros(n + 1, dtype=np.int64)
    if n:
        offsets[1:] = np.cumsum([len(c) for c in child_lists])
    flat = [c for cl in child_lists for c in cl]
    children = np.asarray(flat, dtype=np.int32) if flat else np.zeros(0, dtype=np.int32)
    ind_var = np.full(n, -1, dtype=np.int32)
    ind_state = np.full(n, -1, dtype=np.int32)
    for i, (v, s) in ind.items():
        ind_var[i], ind_state[i] = v, s
    value = np.zeros(n, dtype=np.float64)
    exact: list = [None] * n
    entries: list = [()] * n
    for i, (x, ent) in params.items():
        value[i] = float(x)
        exact[i] = Fraction(x)
        entries[i] = tuple(tuple(int(t) for t in e) for e in ent)
    return Circuit(np.asarray(ops, dtype=np.uint8), offsets, children, ind_var, ind_state, value,
                   tuple(exact), tuple(entries), int(root), tuple(var_names),
                   tuple(tuple(s) for s in var_states), tuple(order), int(width))
