"""Search for the evidence that maximises the real posterior error of a target (the bound must dominate it).

The candidates are evidence sets over the observable variables (CMD and SENSOR nodes; every variable
when no model is given), clamped variables held at their clamp: all of them when there are at most
``limit`` (each variable unobserved or in one of its states), else ``limit`` seeded random ones,
each observing a random share of the variables (so sparse, likely evidence is searched as well as full);
then a hill climb over single-variable changes from the worst sets found. Each
is run through the bit-exact batch emulation (:func:`iswhm_dsl.tables.emulate.run_batch`) and a
float64 reference pass to rank the errors; the ``top`` worst per variable are then recomputed against
exact rational posteriors, and the largest exact error is the worst found. Evidence flagged below the
floor (q formats) or with P(e) = 0 is excluded: no bound is claimed there.
"""
from __future__ import annotations

import itertools
import operator
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op
from iswhm_dsl.tables.emulate import run_batch, upward_fold
from iswhm_dsl.targets.base import Target

_IND, _PARAM, _ADD, _MUL = int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL)


class _Float64Reference(Target):
    """float64 arithmetic through the batch emulation's interface (a ranking aid, not an oracle)."""

    kind = "float"
    name = "float64"

    def from_fraction(self, x):
        return float(x)

    def to_fraction(self, raw):
        return Fraction(float(raw))

    def vfull(self, raw, n):
        return np.full(n, raw, dtype=np.float64)

    def vwhere(self, cond, a, b):
        return np.where(cond, a, b)

    def vmul(self, a, b):
        return a * b

    def vadd(self, a, b):
        return a + b

    def vposterior(self, d, f, floor_raw=0):
        zero = f == 0
        return np.where(zero, 0.0, d / np.where(zero, 1.0, f)), zero

    def vexport(self, a):
        return a

    def posterior_export(self, q):
        return q


def exact_posteriors(circuit: Circuit, observed) -> tuple[Fraction, dict[int, Fraction]]:
    """Exact P(e) and df/dlambda at every indicator node for one evidence row (state index or -1)."""
    op = circuit.op.tolist()
    offs, ch = circuit.offsets.tolist(), circuit.children.tolist()
    n = len(op)
    v: list = [Fraction(0)] * n
    for i in range(n):
        o = op[i]
        if o == _IND:
            s = observed[int(circuit.ind_var[i])]
            v[i] = Fraction(1) if s < 0 or s == int(circuit.ind_state[i]) else Fraction(0)
        elif o == _PARAM:
            v[i] = circuit.param_exact[i]
        else:
            v[i] = upward_fold(ch[offs[i]:offs[i + 1]], v.__getitem__, operator.add if o == _ADD else operator.mul)
    d: list = [Fraction(0)] * n
    d[circuit.root] = Fraction(1)
    for i in range(n - 1, -1, -1):
        if op[i] < _ADD or d[i] == 0:
            continue
        kids = ch[offs[i]:offs[i + 1]]
        if op[i] == _ADD:
            for c in kids:
                d[c] += d[i]
            continue
        k = len(kids)
        pre = [Fraction(1)] * (k + 1)
        for j, c in enumerate(kids):
            pre[j + 1] = pre[j] * v[c]
        suf = Fraction(1)
        for j in range(k - 1, -1, -1):
            d[kids[j]] += d[i] * pre[j] * suf
            suf *= v[kids[j]]
    ind = {i: d[i] for i in range(n) if op[i] == _IND}
    return v[circuit.root], ind


def observable_variables(circuit: Circuit, model=None) -> list[int]:
    if model is None:
        return list(range(len(circuit.var_names)))
    from iswhm_dsl.model import Kind

    return [i for i, v in enumerate(model.variables)
            if v.kind in (Kind.CMD, Kind.SENSOR) and v.clamp is None]


def candidate_evidence(circuit: Circuit, observable: list[int], clamps: dict[int, int], limit: int,
                       seed: int) -> np.ndarray:
    cards = [len(circuit.var_states[v]) for v in observable]
    total = 1
    for c in cards:
        total *= c + 1
    nv = len(circuit.var_names)
    if total <= limit:
        rows = np.array(list(itertools.product(*[range(-1, c) for c in cards])), dtype=np.int64).reshape(total, -1)
    else:
        rng = np.random.default_rng(seed)
        density = rng.random((limit, 1))            # each set observes its own share of the variables
        rows = np.full((limit, len(cards)), -1, dtype=np.int64)
        for j, c in enumerate(cards):
            seen = rng.random(limit) < density[:, 0]
            rows[seen, j] = rng.integers(0, c, size=int(seen.sum()))
    ev = np.full((rows.shape[0], nv), -1, dtype=np.int64)
    for j, v in enumerate(observable):
        ev[:, v] = rows[:, j]
    for v, s in clamps.items():
        ev[:, v] = s
    return ev


@dataclass
class Worst:
    """The largest exact posterior error found for one variable, where, and over how many sets."""

    var: int
    error: Fraction
    evidence: tuple[int, ...]
    searched: int


def _posterior_scale(target: Target) -> float:
    """Value of one raw posterior unit (exact in float64 for every target)."""
    return 2.0 ** -target.posterior_frac_bits


class _Evaluator:
    """Posterior errors of a target against the float64 reference, per evidence row and variable."""

    def __init__(self, circuit, target, variables, floor_raw, min_pe=0.0):
        self.circuit, self.target, self.floor_raw, self.min_pe = circuit, target, floor_raw, min_pe
        self.scale = _posterior_scale(target)
        self.cols = []
        slots = [(v, s) for v, states in enumerate(circuit.var_states) for s in range(len(states))]
        col_of = {vs: k for k, vs in enumerate(slots)}
        self.cols = [[col_of[(v, s)] for s in range(len(circuit.var_states[v]))] for v in variables]

    def __call__(self, ev: np.ndarray):
        got = run_batch(self.circuit, self.target, ev, floor_raw=self.floor_raw)
        ref = run_batch(self.circuit, _Float64Reference(), ev)
        ok = ~got["flag"] & (ref["f"] > 0) & (ref["f"] >= self.min_pe)
        approx = got["posterior"].astype(np.float64) * self.scale
        diff = np.abs(approx - ref["posterior"])
        err = np.stack([np.max(diff[:, cols], axis=1) for cols in self.cols], axis=1)
        return np.where(ok[:, None], err, -1.0), got["posterior"], ok


def _neighbours(row: np.ndarray, observable: list[int], cards: list[int]) -> np.ndarray:
    out = []
    for v, card in zip(observable, cards):
        for s in range(-1, card):
            if s != row[v]:
                nb = row.copy()
                nb[v] = s
                out.append(nb)
    return np.array(out, dtype=np.int64).reshape(len(out), row.shape[0])


def search_worst(circuit: Circuit, target: Target, variables, model=None, clamps=None, floor_raw: int = 0,
                 limit: int = 2048, seed: int = 0, top: int = 2, starts: int = 1,
                 rounds: int = 8, min_pe: float = 0.0) -> dict[int, Worst]:
    """Per variable in ``variables``: the worst exact error among the candidates (see the module doc).

    After the candidates, for each variable a hill climb from its ``starts`` worst sets moves to the
    single-variable change that most increases that variable's error, for up to ``rounds`` rounds;
    every set visited joins the pool. Sets with P(e) below ``min_pe`` (float64 reference; float32's
    underflow floor, with margin) are not counted.
    """
    clamps = dict(clamps or {})
    variables = list(variables)
    observable = observable_variables(circuit, model)
    cards = [len(circuit.var_states[v]) for v in observable]
    ev = candidate_evidence(circuit, observable, clamps, limit, seed)
    evaluate = _Evaluator(circuit, target, variables, floor_raw, min_pe)
    err, post, ok = evaluate(ev)
    pool_ev, pool_err, pool_post, pool_ok = [ev], [err], [post], [ok]
    # one climb per variable, from its worst set, on its own error
    climbs = []
    for j in range(len(variables)):
        for r in np.argsort(-err[:, j], kind="stable")[:starts].tolist():
            if err[r, j] >= 0:
                climbs.append((j, ev[r].copy(), float(err[r, j])))
    for _ in range(rounds if observable else 0):
        if not climbs:
            break
        groups = [_neighbours(row, observable, cards) for _, row, _ in climbs]
        nbs = np.concatenate(groups)
        e2, p2, ok2 = evaluate(nbs)
        pool_ev.append(nbs), pool_err.append(e2), pool_post.append(p2), pool_ok.append(ok2)
        moved, at = [], 0
        for (j, _row, b), g in zip(climbs, groups):
            seg = e2[at:at + len(g), j]
            at += len(g)
            k = int(np.argmax(seg))
            if seg[k] > b:
                moved.append((j, g[k].copy(), float(seg[k])))
        climbs = moved
    ev, err, post, ok = (np.concatenate(pool_ev), np.concatenate(pool_err), np.concatenate(pool_post),
                         np.concatenate(pool_ok))
    exact_cache: dict[tuple, tuple] = {}
    out = {}
    searched = len({tuple(r) for r in ev[ok].tolist()})
    for j, v in enumerate(variables):
        cols = evaluate.cols[j]
        order = np.argsort(-err[:, j], kind="stable")[:top]
        worst = Worst(v, Fraction(0), (), searched)
        for r in order.tolist():
            if err[r, j] < 0:
                continue
            key = tuple(int(x) for x in ev[r])
            if key not in exact_cache:
                exact_cache[key] = exact_posteriors(circuit, key)
            f, dind = exact_cache[key]
            for s, k in enumerate(cols):
                x = circuit.indicator(v, s)
                lam = key[v] < 0 or key[v] == s
                P = dind[x] / f if lam else Fraction(0)
                e = abs(target.posterior_to_fraction(post[r, k]) - P)
                if e > worst.error:
                    worst = Worst(v, e, key, searched)
        out[v] = worst
    return out
