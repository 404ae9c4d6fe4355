"""Circuit invariants: check() names the broken node; stats and indicator lookup on hand-made circuits."""
from __future__ import annotations

import dataclasses
from fractions import Fraction

import numpy as np
import pytest

from iswhm_dsl.ac.circuit import Circuit, Op, make_circuit
from iswhm_dsl.errors import CircuitError

F = Fraction


def small() -> Circuit:
    """lambda_a*0.3 + lambda_abar*0.7 (nodes: 2 indicators, 2 params, 2 MUL, 1 ADD)."""
    return make_circuit(
        [Op.INDICATOR, Op.INDICATOR, Op.PARAM, Op.PARAM, Op.MUL, Op.MUL, Op.ADD],
        [(), (), (), (), (0, 2), (1, 3), (4, 5)],
        {0: (0, 0), 1: (0, 1)},
        {2: (F(3, 10), ((0, 0, 0),)), 3: (F(7, 10), ((0, 0, 1),))},
        6, ["A"], [("t", "f")], order=("A",), width=0)


def broken(c: Circuit, **changes) -> str:
    with pytest.raises(CircuitError) as info:
        dataclasses.replace(c, **changes).check()
    assert info.value.code == "E400"
    return str(info.value)


def test_valid_circuit_passes_and_reports_stats():
    c = small().check()
    assert c.stats() == {"nodes": 7, "edges": 6, "ops": 3, "arith_ops": 3, "depth": 2, "width": 0}
    assert c.indicator(0, 0) == 0 and c.indicator(0, 1) == 1
    assert c.indicator(0, 2) == -1 and c.indicator(5, 0) == -1
    assert [t.tolist() for t in c.indicator_nodes()] == [[0, 1]]
    assert c.children_of(6).tolist() == [4, 5]


def test_arith_ops_counts_one_binary_operation_per_extra_child():
    # (la*0.3*0.5) + (lb*0.7) + 0.2 by hand: the 3-child MUL is 2 multiplications, the 2-child MUL 1,
    # the 3-child ADD 2 additions: 5 arithmetic operations in 3 op nodes and 8 edges.
    c = make_circuit(
        [Op.INDICATOR, Op.INDICATOR, Op.PARAM, Op.PARAM, Op.PARAM, Op.PARAM, Op.MUL, Op.MUL, Op.ADD],
        [(), (), (), (), (), (), (0, 2, 3), (1, 4), (5, 6, 7)],
        {0: (0, 0), 1: (0, 1)},
        {2: (F(3, 10), ((0, 0, 0),)), 3: (F(1, 2), ()), 4: (F(7, 10), ((0, 0, 1),)), 5: (F(1, 5), ())},
        8, ["A"], [("t", "f")]).check()
    assert (c.n_edges, c.n_ops, c.arith_ops) == (8, 3, 5)
    assert c.stats()["arith_ops"] == 5


def test_child_after_parent_is_caught():
    c = small()
    children = c.children.copy()
    children[0] = 5  # node 4 now points at node 5
    assert "node 4" in broken(c, children=children) and "topological" in broken(c, children=children)


def test_leaf_with_children_and_op_without_children_are_caught():
    c = small()
    offsets = c.offsets.copy()
    offsets[1:5] = 1  # indicator 0 takes node 4's first child
    msg = broken(c, offsets=offsets)
    assert "node 0" in msg
    op = c.op.copy()
    op[2] = Op.ADD   # a parameter turned into an ADD with no children
    assert "node 2" in broken(c, op=op)


def test_unknown_op_bad_root_and_lengths_are_caught():
    c = small()
    op = c.op.copy()
    op[5] = 9
    assert "unknown op 9" in broken(c, op=op)
    assert "root 7" in broken(c, root=7)
    assert "param_exact" in broken(c, param_exact=c.param_exact[:-1])


def test_indicator_problems_are_caught():
    c = small()
    state = c.ind_state.copy()
    state[1] = 0
    msg = broken(c, ind_state=state)
    assert "second indicator for A=t" in msg and "no indicator node for A=f" in msg
    state[1] = 4
    assert "out of range" in broken(c, ind_state=state)


def test_parameter_problems_are_caught():
    c = small()
    value = c.param_value.copy()
    value[2] = 0.31
    assert "node 2" in broken(c, param_value=value)
    exact = list(c.param_exact)
    exact[3] = F(-1)
    assert "node 3" in broken(c, param_exact=tuple(exact), param_value=np.where(np.arange(7) == 3, -1.0,
                                                                                 c.param_value))
    entries = list(c.param_entries)
    entries[4] = ((0, 0, 0),)
    assert "node 4: MUL node carries parameter data" in broken(c, param_entries=tuple(entries))


def test_offsets_must_be_csr():
    c = small()
    offsets = c.offsets.copy()
    offsets[-1] = 3
    assert "CSR" in broken(c, offsets=offsets)


def test_depth_of_a_chain_needs_no_recursion():
    n = 30_000  # deeper than Python's recursion limit
    ops = [Op.INDICATOR, Op.INDICATOR] + [Op.ADD] * n
    kids = [(), ()] + [(0, 1)] + [(i + 1, 0) for i in range(1, n)]
    c = make_circuit(ops, kids, {0: (0, 0), 1: (0, 1)}, {}, n + 1, ["A"], [("t", "f")]).check()
    assert c.stats()["depth"] == n
