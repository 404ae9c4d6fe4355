"""Reference float64 evaluator: one upward and one downward pass over the stored topological order.

This is the plain, node-by-node version of Darwiche's differential approach, kept as the readable
oracle for the vectorised (:mod:`levels`, :mod:`batch`) and compiled (:mod:`host_c`) back ends:

* :func:`upward` evaluates f(lambda) bottom-up (ADD = sum, MUL = product, MAX = maximum);
* :func:`downward` gives every node's partial derivative df/dv, top-down, by a reversed loop;
* :func:`marginals` turns both into P(e), posteriors lambda_x * df/dlambda_x / f and the retracted
  marginals df/dlambda_x = P(x, e - X);
* :func:`mpe_assignment` backtracks the argmax of a max-product circuit with an explicit stack.

Products with zero children: the derivative of child c of product p is dp times the product of the
*other* children. The default scheme forms it from prefix and suffix products, so no division happens
at all and a zero child, or even several, give exact derivatives. ``scheme="zero-count"`` is ACE's
scheme (the product of the non-zero children and the number of zero children; division only by
non-zero children), kept so the two can be compared in tests.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from iswhm_dsl.ac.circuit import Circuit, Op

_IND, _PARAM, _ADD, _MUL, _MAX = (int(Op.INDICATOR), int(Op.PARAM), int(Op.ADD), int(Op.MUL), int(Op.MAX))


def evidence_lambda(circuit: Circuit, evidence: Mapping[int, int] | Sequence[int]) -> np.ndarray:
    """Indicator values lambda(e) as a length-n array (1.0 off the indicators, which is ignored).

    ``evidence`` maps a variable index to its observed state index, or is a sequence with one state
    index per variable (-1 = unobserved).
    """
    items = evidence.items() if isinstance(evidence, Mapping) else enumerate(evidence)
    observed = np.full(len(circuit.var_names), -1, dtype=np.int64)
    for v, s in items:
        observed[int(v)] = int(s)
    lam = np.ones(circuit.n_nodes, dtype=np.float64)
    ind = np.flatnonzero(circuit.op == _IND)
    obs = observed[circuit.ind_var[ind]]
    lam[ind] = np.where((obs < 0) | (obs == circuit.ind_state[ind]), 1.0, 0.0)
    return lam


def upward(circuit: Circuit, lam: np.ndarray) -> np.ndarray:
    """Value of every node given indicator values ``lam`` (length n; read at INDICATOR nodes)."""
    op = circuit.op.tolist()
    offs = circuit.offsets.tolist()
    ch = circuit.children.tolist()
    lam_l = np.asarray(lam, dtype=np.float64).tolist()
    par = circuit.param_value.tolist()
    val = [0.0] * len(op)
    for i, o in enumerate(op):
        if o == _IND:
            val[i] = lam_l[i]
        elif o == _PARAM:
            val[i] = par[i]
        elif o == _ADD:
            s = 0.0
            for c in ch[offs[i]:offs[i + 1]]:
                s += val[c]
            val[i] = s
        elif o == _MUL:
            p = 1.0
            for c in ch[offs[i]:offs[i + 1]]:
                p *= val[c]
            val[i] = p
        elif o == _MAX:
            val[i] = max(val[c] for c in ch[offs[i]:offs[i + 1]])
        else:
            raise ValueError(f"node {i}: unknown op {o}")
    return np.asarray(val, dtype=np.float64)


def downward(circuit: Circuit, values: np.ndarray, scheme: str = "prefix") -> np.ndarray:
    """Partial derivative df/dv of the root with respect to every node (0 for nodes the root does not use).

    ``values`` come from :func:`upward`. ``scheme`` is ``"prefix"`` (prefix/suffix products, no
    division) or ``"zero-count"`` (ACE's non-zero product and zero count). Max-product circuits
    have no derivative here; use :func:`mpe_assignment`.
    """
    if scheme not in ("prefix", "zero-count"):
        raise ValueError(f"unknown scheme {scheme!r}")
    op = circuit.op.tolist()
    offs = circuit.offsets.tolist()
    ch = circuit.children.tolist()
    val = np.asarray(values, dtype=np.float64).tolist()
    d = [0.0] * len(op)
    d[circuit.root] = 1.0
    for i in range(circuit.root, -1, -1):          # reversed topological order
        o, dp = op[i], d[i]
        if o < _ADD or dp == 0.0:
            continue
        kids = ch[offs[i]:offs[i + 1]]
        if o == _ADD:
            for c in kids:
                d[c] += dp
        elif o == _MUL:
            if scheme == "prefix":
                _mul_prefix(kids, val, dp, d)
            else:
                _mul_zero_count(kids, val, dp, d)
        else:
            raise ValueError(f"node {i}: MAX nodes have no derivative; use mpe_assignment")
    return np.asarray(d, dtype=np.float64)


def _mul_prefix(kids: list[int], val: list[float], dp: float, d: list[float]) -> None:
    """d[c_j] += dp * prod_{k<j} v[c_k] * prod_{k>j} v[c_k], with two sweeps and no division."""
    prefix = [1.0] * len(kids)
    p = 1.0
    for j, c in enumerate(kids):
        prefix[j] = p
        p *= val[c]
    suffix = dp
    for j in range(len(kids) - 1, -1, -1):
        c = kids[j]
        d[c] += prefix[j] * suffix
        suffix *= val[c]


def _mul_zero_count(kids: list[int], val: list[float], dp: float, d: list[float]) -> None:
    """ACE's scheme: product of non-zero children and the count of zero children."""
    nz, zeros = 1.0, 0
    for c in kids:
        if val[c] == 0.0:
            zeros += 1
        else:
            nz *= val[c]
    if zeros > 1:
        return                                    # every partial derivative is 0
    for c in kids:
        if zeros == 0:
            d[c] += dp * (nz / val[c])
        elif val[c] == 0.0:
            d[c] += dp * nz                       # the one zero child: product of all the others


def marginals(circuit: Circuit, values: np.ndarray, dvalues: np.ndarray):
    """(P(e), posteriors, retracted): per variable, arrays over its states.

    posteriors[v][s] = lambda * df/dlambda / f; retracted[v][s] = df/dlambda = P(x, e - X).
    Posteriors are NaN when P(e) = 0.
    """
    f = float(values[circuit.root])
    table = circuit.indicator_nodes()
    post, retr = [], []
    for nodes in table:
        dl = np.where(nodes >= 0, dvalues[np.maximum(nodes, 0)], 0.0)
        lam = np.where(nodes >= 0, values[np.maximum(nodes, 0)], 0.0)
        retr.append(dl)
        post.append(lam * dl / f if f > 0 else np.full(len(nodes), np.nan))
    return f, post, retr


def mpe_assignment(circuit: Circuit, values: np.ndarray, variables: Sequence[int]) -> dict[int, int]:
    """The argmax assignment of ``variables`` in a max-product circuit, by iterative backtracking.

    From the root: at a MAX node follow the first child whose value equals the node's value, at ADD
    and MUL nodes follow every child, at an indicator of a wanted variable record its state. With a
    constrained elimination order (sums below maxima) the states recorded are consistent; a conflict
    or a variable left unset raises ValueError.
    """
    wanted = set(int(v) for v in variables)
    op, offs, ch = circuit.op, circuit.offsets, circuit.children
    seen = np.zeros(circuit.n_nodes, dtype=bool)
    stack = [circuit.root]
    seen[circuit.root] = True
    found: dict[int, int] = {}
    while stack:
        i = stack.pop()
        o = op[i]
        if o == _IND:
            v = int(circuit.ind_var[i])
            if v in wanted:
                s = int(circuit.ind_state[i])
                if found.setdefault(v, s) != s:
                    raise ValueError(f"variable {circuit.var_names[v]} gets two states while backtracking")
            continue
        kids = ch[offs[i]:offs[i + 1]]
        if o == _MAX:
            best = values[kids]
            kids = kids[[int(np.argmax(best))]] if kids.size else kids
        for c in kids.tolist():
            if not seen[c]:
                seen[c] = True
                stack.append(c)
    missing = wanted - set(found)
    if missing:
        names = ", ".join(sorted(circuit.var_names[v] for v in missing))
        raise ValueError(f"backtracking reached no indicator of {names}")
    return found
