"""Bit-exact Python emulation of the generated C evaluator for every target (docs/fixed-point.md).

API (small on purpose; the C-vs-Python tests of the table generator call it):

``FixedPointRuntime(circuit, target, clamps=None, floor_raw=0, served=None)``
    One evaluator state, like the C one: ``observe(var, state)``, ``unobserve(var)``,
    ``unobserve_all()`` (re-applies clamps), ``evaluate() -> f raw``, ``differentiate()``,
    ``posterior(var, state) -> raw`` (sets ``below_floor``), ``retracted(var, state) -> d[x] raw``.
    ``var``/``state`` are indices (names are accepted too). ``clamps`` maps variable index -> state
    index (flight-rule BEHAVIOR nodes; :func:`clamps_of` reads them from a Model).

``run_batch(circuit, target, evidence, clamps=None, floor_raw=0, block=4096, served=None) -> dict``
    ``evidence`` is an int array (N x n_vars): observed state index, or -1 (then a clamp applies
    when the variable has one). Returns, with slots = every (variable, state) in variable-major
    order (``out["slots"]``, the C indicator-slot order):

    - ``f``: (N,) P(e) raw in the target's C type (uint16 / uint32 / float32 / ``BFP_DTYPE``),
    - ``d``: (N, slots) df/dlambda_x raw (the retracted marginals),
    - ``posterior``: (N, slots) ``iswhm_posterior`` (q: word, float32, bfp32: Q1.31 uint32),
    - ``flag``: (N,) bool, the below-floor flag (q: f < floor_raw or f == 0; others: f == 0).

Raw scalars are those of :mod:`iswhm_dsl.targets.base` (ints, numpy.float32, (m, e) tuples);
``target.to_fraction`` / ``target.posterior_to_fraction`` give their exact values.

The sequence is the contract's: upward left folds (:func:`upward_fold`) in stored topological order; downward d[root] =
ONE, then for i = n-1..0 ADD children get ``d[c] = add(d[c], d[i])`` and MUL children
``d[cj] = add(d[cj], mul(d[i], other_j))`` with ``other_j`` from left-fold prefixes and right-fold
suffixes. Skipping nodes whose d is zero changes nothing: add(x, 0) = x and mul(0, y) = 0 exactly in
every target.

Pruned downward pass (docs/fixed-point.md, the operation sequence): ``served`` lists the variables whose
derivatives (posteriors, retracted marginals) the build serves (``None``: every variable). Only nodes
on a path to a served indicator (:func:`derivative_needs`) are visited, and a MUL node forms
``other_j`` (and its prefixes/suffixes only as far as needed) for the children that need it. Every
parent of a needed node is needed, so a needed node's d receives exactly the terms, in exactly the
order, of the full pass: served derivatives are bit-identical; unserved ones stay 0.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.targets.base import Target

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)


def clamps_of(model) -> dict[int, int]:
    """Variable index -> clamped state index for a Model's clamped (flight-rule) variables."""
    return {i: v.state_index(v.clamp) for i, v in enumerate(model.variables) if v.clamp is not None}


def served_indicators(circuit: Circuit, served=None) -> set[int]:
    """Indicator nodes of the served variables (every indicator when ``served`` is None)."""
    variables = range(len(circuit.var_names)) if served is None else served
    return {circuit.indicator(int(v), s) for v in variables for s in range(len(circuit.var_states[int(v)]))}


def derivative_needs(circuit: Circuit, served=None) -> list[bool]:
    """needs[i]: node i is a served indicator or an inner node with a needed child (one pass in
    topological order; parameters and constant sub-circuits never need a derivative)."""
    op = circuit.op.tolist()
    offs = circuit.offsets.tolist()
    ch = circuit.children.tolist()
    targets = served_indicators(circuit, served)
    need = [False] * len(op)
    for i, o in enumerate(op):
        if o == _IND:
            need[i] = i in targets
        elif o >= _ADD:
            need[i] = any(need[c] for c in ch[offs[i]:offs[i + 1]])
    return need


class FlatCircuit:
    """The circuit as plain lists, read once: children, parameters in the target's raw format, slots and
    derivative needs (``served``: see :func:`derivative_needs`)."""

    def __init__(self, circuit: Circuit, target: Target, served=None):
        if np.any(circuit.op > _MUL):
            raise ValueError("the fixed-point runtime evaluates sum-product circuits (no MAX nodes)")
        self.n = circuit.n_nodes
        self.root = int(circuit.root)
        self.op = circuit.op.tolist()
        offs = circuit.offsets.tolist()
        ch = circuit.children.tolist()
        self.kids = [ch[offs[i]:offs[i + 1]] for i in range(self.n)]
        self.ind_var = circuit.ind_var.tolist()
        self.ind_state = circuit.ind_state.tolist()
        self.param = [target.from_fraction(x) if x is not None else None for x in circuit.param_exact]
        self.slots = [(v, s) for v, states in enumerate(circuit.var_states) for s in range(len(states))]
        self.slot_node = [circuit.indicator(v, s) for v, s in self.slots]
        self.need = derivative_needs(circuit, served)
        # positions of the children that need a derivative, for every needed inner node
        self.need_pos = [[j for j, c in enumerate(self.kids[i]) if self.need[c]] if self.need[i] and self.op[i] >= _ADD
                         else [] for i in range(self.n)]


def upward_fold(kids, value, op):
    """The upward value of an inner node as the C evaluator computes it, the one order every walk that must
    match it follows (emulation, bounds, lookups, exact references): the left fold
    op(..op(op(value(c_0), value(c_1)), value(c_2)).., value(c_k-1)) over its children in their stored order.
    ``op`` is the node's operation on whatever the walk carries (raw words, ranges, error terms, polynomials)."""
    acc = value(kids[0])
    for c in kids[1:]:
        acc = op(acc, value(c))
    return acc


def mul_others(kids: list, pos: list, v: list, mul) -> list:
    """other_j for the positions ``pos`` of a MUL node's children (k >= 2), by the contract's folds:
    prefixes pre_1.. only up to max(pos), suffixes suf_(k-2).. only down to min(pos)."""
    k = len(kids)
    hi, lo = pos[-1], pos[0]
    pre = [None] * k
    if hi >= 1:
        pre[1] = v[kids[0]]
        for j in range(2, hi + 1):
            pre[j] = mul(pre[j - 1], v[kids[j - 1]])
    suf = [None] * k
    if lo <= k - 2:
        suf[k - 2] = v[kids[k - 1]]
        for j in range(k - 3, lo - 1, -1):
            suf[j] = mul(v[kids[j + 1]], suf[j + 1])
    return [pre[j] if j == k - 1 else suf[j] if j == 0 else mul(pre[j], suf[j]) for j in pos]


def upward_raw(plan: FlatCircuit, target: Target, lam: list) -> list:
    """v[i] for every node (scalar raw values); ``lam[i]`` is read at INDICATOR nodes."""
    mul, add = target.mul, target.add
    v = [None] * plan.n
    for i in range(plan.n):
        o = plan.op[i]
        if o == _IND:
            v[i] = lam[i]
        elif o == _PARAM:
            v[i] = plan.param[i]
        else:
            v[i] = upward_fold(plan.kids[i], v.__getitem__, add if o == _ADD else mul)
    return v


def downward_raw(plan: FlatCircuit, target: Target, v: list) -> list:
    """d[i] = df/dv_i for every needed node (scalar raw values; 0 elsewhere), by the contract's pruned
    prefix/suffix sequence."""
    mul, add = target.mul, target.add
    zero = target.zero
    d = [zero] * plan.n
    d[plan.root] = target.one
    for i in range(plan.n - 1, -1, -1):
        pos = plan.need_pos[i]
        if not pos or target.is_zero(d[i]):
            continue
        kids = plan.kids[i]
        di = d[i]
        if plan.op[i] == _ADD or len(kids) == 1:
            for j in pos:
                d[kids[j]] = add(d[kids[j]], di)
            continue
        for j, other in zip(pos, mul_others(kids, pos, v, mul)):
            d[kids[j]] = add(d[kids[j]], mul(di, other))
    return d


class FixedPointRuntime:
    """The C evaluator's state and API, emulated bit for bit on one evidence set at a time."""

    def __init__(self, circuit: Circuit, target: Target, clamps: Mapping[int, int] | None = None,
                 floor_raw: int = 0, served=None):
        self.circuit = circuit
        self.target = target
        self.floor_raw = int(floor_raw)
        self.clamps = dict(clamps or {})
        self._plan = FlatCircuit(circuit, target, served)
        self.observed = [-1] * len(circuit.var_names)
        self.v: list | None = None
        self.d: list | None = None
        self.f = None
        self.below_floor = False
        self.unobserve_all()

    def _var(self, var) -> int:
        return self.circuit.var_names.index(var) if isinstance(var, str) else int(var)

    def _state(self, v: int, state) -> int:
        return self.circuit.var_states[v].index(state) if isinstance(state, str) else int(state)

    def observe(self, var, state) -> None:
        v = self._var(var)
        self.observed[v] = self._state(v, state)

    def unobserve(self, var) -> None:
        self.observed[self._var(var)] = -1

    def unobserve_all(self) -> None:
        self.observed = [-1] * len(self.circuit.var_names)
        for v, s in self.clamps.items():
            self.observed[v] = s

    def _lambda(self, node: int):
        t = self.target
        obs = self.observed[self._plan.ind_var[node]]
        return t.one if obs < 0 or obs == self._plan.ind_state[node] else t.zero

    def evaluate(self):
        """Upward pass; returns f = P(e) raw and sets ``below_floor``."""
        plan = self._plan
        lam = [self._lambda(i) if plan.op[i] == _IND else None for i in range(plan.n)]
        self.v = upward_raw(plan, self.target, lam)
        self.f = self.v[plan.root]
        self.d = None
        zero = self.target.is_zero(self.f)
        self.below_floor = bool(zero or (self.target.has_floor and
                                         self.target.posterior(self.target.one, self.f, self.floor_raw)[1]))
        return self.f

    def differentiate(self) -> None:
        if self.v is None:
            self.evaluate()
        self.d = downward_raw(self._plan, self.target, self.v)

    def retracted(self, var, state):
        """d[x] = P(x, e - X) raw."""
        if self.d is None:
            self.differentiate()
        v = self._var(var)
        return self.d[self.circuit.indicator(v, self._state(v, state))]

    def posterior(self, var, state):
        """P(var = state | e) raw (see targets for each format); sets ``below_floor``."""
        if self.d is None:
            self.differentiate()
        v = self._var(var)
        x = self.circuit.indicator(v, self._state(v, state))
        q, flag = self.target.posterior(self.d[x], self.f, self.floor_raw)
        self.below_floor = bool(flag)
        if self.target.is_zero(self._lambda(x)):
            return self.target.posterior(self.target.zero, self.target.one)[0]
        return q


# ---- batch ---------------------------------------------------------------------------------------
def _lambda_vectors(circuit: Circuit, target: Target, obs: np.ndarray) -> dict[int, object]:
    one, zero = target.vfull(target.one, obs.shape[0]), target.vfull(target.zero, obs.shape[0])
    out = {}
    for i in np.flatnonzero(circuit.op == _IND).tolist():
        o = obs[:, int(circuit.ind_var[i])]
        out[i] = (o < 0) | (o == int(circuit.ind_state[i]))
    return {i: target.vwhere(m, one, zero) for i, m in out.items()}


def _batch_block(plan: FlatCircuit, circuit: Circuit, target: Target, obs: np.ndarray, floor_raw: int):
    N = obs.shape[0]
    lam = _lambda_vectors(circuit, target, obs)
    mul, add = target.vmul, target.vadd
    v: list = [None] * plan.n
    for i in range(plan.n):
        o = plan.op[i]
        if o == _IND:
            v[i] = lam[i]
        elif o == _PARAM:
            v[i] = target.vfull(plan.param[i], N)
        else:
            v[i] = upward_fold(plan.kids[i], v.__getitem__, add if o == _ADD else mul)
    zero = target.vfull(target.zero, N)
    d: list = [zero] * plan.n
    d[plan.root] = target.vfull(target.one, N)
    for i in range(plan.n - 1, -1, -1):
        pos = plan.need_pos[i]
        if not pos or d[i] is zero:
            continue
        kids = plan.kids[i]
        di = d[i]
        if plan.op[i] == _ADD or len(kids) == 1:
            for j in pos:
                c = kids[j]
                d[c] = di if d[c] is zero else add(d[c], di)
            continue
        for j, other in zip(pos, mul_others(kids, pos, v, mul)):
            c = kids[j]
            term = mul(di, other)
            d[c] = term if d[c] is zero else add(d[c], term)
    f = v[plan.root]
    cols_d, cols_q = [], []
    for node in plan.slot_node:
        q, _ = target.vposterior(d[node], f, floor_raw)
        lam_zero = target.is_zero(lam[node])
        q = np.where(lam_zero, 0, q)
        cols_d.append(target.vexport(d[node]))
        cols_q.append(target.posterior_export(q))
    _, flag = target.vposterior(target.vfull(target.one, N), f, floor_raw)
    return target.vexport(f), np.stack(cols_d, axis=1), np.stack(cols_q, axis=1), np.asarray(flag, dtype=bool)


def run_batch(circuit: Circuit, target: Target, evidence, clamps: Mapping[int, int] | None = None,
              floor_raw: int = 0, block: int = 4096, served=None) -> dict:
    """The emulation over N evidence sets at once (see the module docstring for the result)."""
    ev = np.array(evidence, dtype=np.int64, ndmin=2, copy=True)
    if ev.shape[1] != len(circuit.var_names):
        raise ValueError(f"evidence has {ev.shape[1]} columns, the circuit {len(circuit.var_names)} variables")
    for v, s in (clamps or {}).items():
        col = ev[:, v]
        col[col < 0] = s
    plan = FlatCircuit(circuit, target, served)
    parts = [_batch_block(plan, circuit, target, ev[a:a + block], floor_raw)
             for a in range(0, ev.shape[0], block)]
    return {"f": np.concatenate([p[0] for p in parts]), "d": np.concatenate([p[1] for p in parts]),
            "posterior": np.concatenate([p[2] for p in parts]), "flag": np.concatenate([p[3] for p in parts]),
            "slots": list(plan.slots)}
