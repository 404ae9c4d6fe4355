"""Vectorised NumPy evaluation: nodes grouped into levels, each level one gather and one ``reduceat``.

A :class:`Plan` is built once per circuit, without any per-node Python loop (level sets come from a
vectorised Kahn sweep), so it also scales to circuits of millions of nodes:

* upward: nodes grouped by depth (longest path from a leaf); per level and op, the children's values
  are gathered and combined with ``np.add.reduceat`` / ``np.multiply.reduceat`` / ``np.maximum.reduceat``;
* downward: nodes grouped by height (longest path from a node with no parent); a node's derivative is
  the sum over its incoming edges of ``d[parent] * others[edge]``, again one gather and one
  ``np.add.reduceat`` per level. ``others`` is 1 below an ADD, the sibling's value below a binary MUL,
  and, below a MUL of three or more children, the product of the other children formed from prefix
  and suffix products (a few vectorised sweeps by position, no division, exact with zero children).

Every function works on a value array of shape ``(rows,)`` (one case) or ``(rows, B)`` (B cases in
columns); :mod:`iswhm_dsl.infer.batch` uses the second form.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op

_REDUCE = {int(Op.ADD): np.add.reduceat, int(Op.MUL): np.multiply.reduceat,
           int(Op.MAX): np.maximum.reduceat}


def _ranges(starts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Concatenation of arange(starts[k], starts[k] + lengths[k]) for every k (vectorised)."""
    lengths = lengths.astype(np.int64)
    total = int(lengths.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    ends = np.cumsum(lengths)
    shift = np.repeat(starts.astype(np.int64) - (ends - lengths), lengths)
    return np.arange(total, dtype=np.int64) + shift


def _segment_starts(lengths: np.ndarray) -> np.ndarray:
    out = np.zeros(len(lengths), dtype=np.int64)
    if len(lengths) > 1:
        np.cumsum(lengths[:-1], out=out[1:])
    return out


def _longest_path_levels(n: int, src_offsets: np.ndarray, src: np.ndarray,
                         dst_offsets: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Level of every node: 0 for nodes with no ``src`` entries, else 1 + max level of its ``src``.

    ``src`` (CSR by node) lists the nodes a node waits for, ``dst`` (CSR by node) the nodes waiting
    for it. A vectorised Kahn sweep: each round releases the nodes whose last prerequisite finished.
    """
    remaining = np.diff(src_offsets).astype(np.int64)
    level = np.zeros(n, dtype=np.int64)
    frontier = np.flatnonzero(remaining == 0)
    depth = 0
    while frontier.size:
        level[frontier] = depth
        lengths = dst_offsets[frontier + 1] - dst_offsets[frontier]
        waiting = dst[_ranges(dst_offsets[frontier], lengths)]
        if waiting.size == 0:
            break
        np.subtract.at(remaining, waiting, 1)
        waiting = np.unique(waiting)
        frontier = waiting[remaining[waiting] == 0]
        depth += 1
    return level


@dataclass(frozen=True)
class UpGroup:
    """One op at one depth: ``nodes`` get reduce(values[gather]) segment-wise at ``starts``."""

    op: int
    nodes: np.ndarray
    gather: np.ndarray
    starts: np.ndarray


@dataclass(frozen=True)
class DownGroup:
    """Nodes at one height: d[nodes] = add.reduceat(d[parents] * rows[factors], starts)."""

    nodes: np.ndarray
    parents: np.ndarray
    factors: np.ndarray
    starts: np.ndarray


@dataclass(frozen=True)
class Plan:
    """Level schedule of a circuit for vectorised passes (built by :func:`build_plan`)."""

    n: int
    rows: int                   # value rows: n nodes, then products-of-others rows, then one 1.0 row
    root: int
    one_row: int
    ind_nodes: np.ndarray       # indicator node indices
    ind_var: np.ndarray
    ind_state: np.ndarray
    param_nodes: np.ndarray
    param_values: np.ndarray
    up: tuple[UpGroup, ...]
    down: tuple[DownGroup, ...]
    has_max: bool
    # products of the other children for MUL nodes of arity >= 3 (rows n .. n + len(wide_child) - 1)
    wide_child: np.ndarray      # child node of each such edge, in CSR order
    wide_prefix_steps: tuple[np.ndarray, ...]   # per position j >= 1: local edge ids at position j
    wide_suffix_steps: tuple[np.ndarray, ...]   # per position from the end j >= 1
    col_nodes: np.ndarray       # indicator node of each (variable, state), variables in model order
    col_offsets: np.ndarray     # columns of variable v: col_offsets[v]:col_offsets[v + 1]

    def empty(self, batch: int | None = None) -> np.ndarray:
        """A value array with the constant rows set (parameters and the 1.0 row)."""
        shape = (self.rows,) if batch is None else (self.rows, batch)
        x = np.empty(shape, dtype=np.float64)
        if batch is None:
            x[self.param_nodes] = self.param_values
        else:
            x[self.param_nodes] = self.param_values[:, None]
        x[self.one_row] = 1.0
        return x


def build_plan(circuit: Circuit) -> Plan:
    """Schedule ``circuit`` into levels (vectorised; no per-node Python loop)."""
    n = circuit.n_nodes
    op = circuit.op.astype(np.int64)
    offsets = circuit.offsets.astype(np.int64)
    children = circuit.children.astype(np.int64)
    arity = np.diff(offsets)
    parent = np.repeat(np.arange(n, dtype=np.int64), arity)
    by_child = np.argsort(children, kind="stable")          # incoming edges grouped by child
    in_offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(children, minlength=n), out=in_offsets[1:])

    depth = _longest_path_levels(n, offsets, children, in_offsets, parent[by_child])
    up = []
    inner = np.flatnonzero(op >= int(Op.ADD))
    key = np.lexsort((inner, op[inner], depth[inner]))
    inner = inner[key]
    if inner.size:
        cut = np.flatnonzero((np.diff(depth[inner]) != 0) | (np.diff(op[inner]) != 0)) + 1
        for nodes in np.split(inner, cut):
            lengths = arity[nodes]
            up.append(UpGroup(int(op[nodes[0]]), nodes, children[_ranges(offsets[nodes], lengths)],
                              _segment_starts(lengths)))

    # products of the other children for wide MUL nodes: extra rows after the n node rows
    is_mul_edge = op[parent] == int(Op.MUL)
    wide_edge = np.flatnonzero(is_mul_edge & (arity[parent] >= 3))
    n_wide = wide_edge.size
    position = np.arange(children.size, dtype=np.int64) - offsets[parent]
    from_end = arity[parent] - 1 - position
    wpos, wend = position[wide_edge], from_end[wide_edge]
    max_w = int(arity[parent[wide_edge]].max()) if n_wide else 0
    prefix_steps = tuple(np.flatnonzero(wpos == j) for j in range(1, max_w))
    suffix_steps = tuple(np.flatnonzero(wend == j) for j in range(1, max_w))
    one_row = n + n_wide
    factor = np.full(children.size, one_row, dtype=np.int64)          # ADD edges: times 1
    binary = np.flatnonzero(is_mul_edge & (arity[parent] == 2))
    factor[binary] = children[binary + np.where(position[binary] == 0, 1, -1)]  # sibling's value
    factor[wide_edge] = n + np.arange(n_wide, dtype=np.int64)

    height = _longest_path_levels(n, in_offsets, parent[by_child], offsets, children)
    down = []
    has_parent = np.flatnonzero(np.diff(in_offsets) > 0)
    has_parent = has_parent[has_parent != circuit.root]       # d[root] = 1 whatever lies above it
    if has_parent.size:
        targets = has_parent[np.lexsort((has_parent, height[has_parent]))]
        cut = np.flatnonzero(np.diff(height[targets]) != 0) + 1
        for nodes in np.split(targets, cut):
            lengths = in_offsets[nodes + 1] - in_offsets[nodes]
            edges = by_child[_ranges(in_offsets[nodes], lengths)]
            down.append(DownGroup(nodes, parent[edges], factor[edges], _segment_starts(lengths)))

    ind = np.flatnonzero(op == int(Op.INDICATOR))
    table = circuit.indicator_nodes()
    col_offsets = np.zeros(len(table) + 1, dtype=np.int64)
    np.cumsum([len(t) for t in table], out=col_offsets[1:])
    col_nodes = np.concatenate(table).astype(np.int64) if table else np.zeros(0, dtype=np.int64)
    if np.any(col_nodes < 0):
        raise ValueError("the circuit lacks an indicator node for some (variable, state)")
    par = np.flatnonzero(op == int(Op.PARAM))
    return Plan(n=n, rows=n + n_wide + 1, root=int(circuit.root), one_row=one_row, ind_nodes=ind,
                ind_var=circuit.ind_var[ind].astype(np.int64), ind_state=circuit.ind_state[ind].astype(np.int64),
                param_nodes=par, param_values=circuit.param_value[par].astype(np.float64), up=tuple(up),
                down=tuple(down), has_max=bool(np.any(op == int(Op.MAX))), wide_child=children[wide_edge],
                wide_prefix_steps=prefix_steps, wide_suffix_steps=suffix_steps, col_nodes=col_nodes,
                col_offsets=col_offsets)


def set_indicators(plan: Plan, x: np.ndarray, observed: np.ndarray) -> None:
    """Write lambda(e) into ``x``; ``observed`` is (n_vars,) or (B, n_vars) state indices, -1 = unobserved."""
    if x.ndim == 1:
        obs = observed[plan.ind_var]
        x[plan.ind_nodes] = (obs < 0) | (obs == plan.ind_state)
    else:
        obs = observed.T[plan.ind_var]                                   # (n_ind, B)
        x[plan.ind_nodes] = (obs < 0) | (obs == plan.ind_state[:, None])


def upward(plan: Plan, x: np.ndarray) -> None:
    """Fill the node rows of ``x`` bottom-up (leaf rows must already hold their values)."""
    for g in plan.up:
        x[g.nodes] = _REDUCE[g.op](x[g.gather], g.starts, axis=0)


def others(plan: Plan, x: np.ndarray, scratch: np.ndarray | None = None) -> None:
    """Fill the rows holding, for each edge below a wide MUL, the product of the other children.

    ``scratch`` (optional, shaped like those rows) avoids an allocation per call in batch loops.
    """
    if plan.wide_child.size == 0:
        return
    vals = x[plan.wide_child]
    pre = x[plan.n:plan.one_row]                     # prefix products, built in place
    pre[...] = 1.0
    for step in plan.wide_prefix_steps:
        pre[step] = pre[step - 1] * vals[step - 1]
    suf = np.empty_like(vals) if scratch is None else scratch
    suf[...] = 1.0
    for step in plan.wide_suffix_steps:
        suf[step] = suf[step + 1] * vals[step + 1]
    pre *= suf


def downward(plan: Plan, x: np.ndarray, d: np.ndarray | None = None,
             scratch: np.ndarray | None = None) -> np.ndarray:
    """Derivatives df/dv of all n nodes (shape like the node rows of ``x``); needs :func:`upward` first.

    ``d`` and ``scratch`` are optional output/work arrays reused by batch loops.
    """
    if plan.has_max:
        raise ValueError("max-product circuits have no derivative; backtrack the argmax instead")
    others(plan, x, scratch)
    if d is None:
        d = np.zeros((plan.n,) + x.shape[1:], dtype=np.float64)
    else:
        d[...] = 0.0
    d[plan.root] = 1.0
    for g in plan.down:
        d[g.nodes] = np.add.reduceat(d[g.parents] * x[g.factors], g.starts, axis=0)
    return d


def evaluate(plan: Plan, observed: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """One case: (P(e), lambda per column, df/dlambda per column); columns as in ``plan.col_nodes``."""
    x = plan.empty()
    set_indicators(plan, x, np.asarray(observed, dtype=np.int64))
    upward(plan, x)
    d = downward(plan, x)
    return float(x[plan.root]), x[plan.col_nodes], d[plan.col_nodes]


def max_value(plan: Plan, observed: np.ndarray) -> np.ndarray:
    """Upward pass only (for max-product circuits): the node values for one case."""
    x = plan.empty()
    set_indicators(plan, x, np.asarray(observed, dtype=np.int64))
    upward(plan, x)
    return x[:plan.n]
