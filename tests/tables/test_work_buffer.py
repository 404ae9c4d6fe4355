"""The evaluator's work buffer (tables/work_buffer.py): v and d slots shared by liveness.

Oracle: the generated schedules are replayed on slot numbers, each slot holding the name of the node
whose value it has; every read must find the node the canonical tables (op/ofs/child) say it reads, so no
live value is ever overwritten. The C run on evidence that exercises a skipped first term (a node with
d = 0 whose term would have been a child's first) must equal the emulation bit for bit."""
from __future__ import annotations

from fractions import Fraction
from functools import lru_cache

import numpy as np
import pytest

from oracles.c_harness import BATCH_HARNESS, compile_harness, run_rows, sample_evidence, write_files
from oracles.networks import ROOT, pgmpy_network
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.ac.circuit import Op, make_circuit
from iswhm_dsl.loader import load
from iswhm_dsl.codegen import header, tables_c, telemetry
from iswhm_dsl.tables.emulate import FlatCircuit, clamps_of, downward_raw, run_batch, upward_raw
from iswhm_dsl.tables.layout import build_tables, circuit_of, leaves_first, same_word
from iswhm_dsl.tables.schedule import DN_GUARD, UP_MUL_SELECT
from iswhm_dsl.targets.registry import get_target
from iswhm_dsl.tables.work_buffer import ZERO_SLOT, d_layout, v_layout


@lru_cache(maxsize=None)
def network(name: str):
    model = load(ROOT / "specs" / "rover" / "rover.yaml" if name == "rover" else pgmpy_network(name))
    return model, compile_model(model).circuit


def tables(name: str, target: str = "bfp32", derivatives: str = "health"):
    model, circuit = network(name)
    return build_tables(circuit, get_target(target), name, clamps_of(model), model.health_outputs(), 0, derivatives)


def variables_below(t) -> list[set[int]]:
    """Oracle from op/ofs/child/arg alone: the variables whose indicators lie below each node."""
    slot_var = [v for v in range(t.n_vars) for _ in range(t.var_slot[v], t.var_slot[v + 1])]
    below: list[set[int]] = []
    for i, o in enumerate(t.op):
        if o == Op.INDICATOR:
            below.append({slot_var[t.arg[i]]})
        else:
            below.append(set().union(*(below[c] for c in t.child[t.ofs[i]:t.ofs[i + 1]])))
    return below


def replay_upward(t) -> dict[int, int]:
    """v slot -> node after the upward pass, checking every read of the upward schedule. The lookups are
    written by observe first: each is an inner node with exactly one variable below it, listed under that
    variable; the upward pass computes every other inner node, and no node with one variable below."""
    L = len(t.param) + t.n_slots
    content = {s: s for s in range(L)}                     # leaves sit in their own rows
    below = variables_below(t)
    for v in range(t.n_vars):
        for k in range(t.lk_ofs[v], t.lk_ofs[v + 1]):
            node = t.schedule.lookups[k]
            assert t.op[node] >= Op.ADD and below[node] == {v}, f"lookup {k} is node {node} ({below[node]})"
            assert t.lk_slot[k] not in content
            content[t.lk_slot[k]] = node
    assert set(t.schedule.up_order) == {i for i in range(t.n_nodes) if t.op[i] >= Op.ADD and len(below[i]) != 1}
    outs = [first + j for first, n in zip(t.up_run_out, t.up_run_n) for j in range(n)]
    e = 0
    for step, (node, out) in enumerate(zip(t.schedule.up_order, outs)):
        kids = t.schedule.up_kids(node)
        assert sorted(kids) == sorted(t.kids(node))
        for j, c in enumerate(kids):
            slot = t.up_child[e + j]
            assert content.get(slot) == c, f"step {step}: node {node} reads slot {slot} for child {c}"
        e += len(kids)
        assert L <= out < t.n_v, f"step {step}: stores into slot {out}"
        content[out] = node
    assert e == len(t.up_child)
    runs = [(o, k) for o, k, n in zip(t.up_run_op, t.up_run_k, t.up_run_n) for _ in range(n)]
    assert runs == [(t.schedule.up_kernel(i), len(t.kids(i))) for i in t.schedule.up_order]
    for i in t.schedule.up_order:         # the select kernel reads an indicator first, and only MUL nodes use it
        if t.schedule.up_kernel(i) == UP_MUL_SELECT:
            assert t.op[i] == Op.MUL and t.op[t.schedule.up_kids(i)[0]] == Op.INDICATOR
        else:
            assert t.schedule.up_kernel(i) == t.op[i] and not (t.op[i] == Op.MUL and any(t.op[c] == Op.INDICATOR
                                                                                for c in t.kids(i)))
    return content


def expected_view(t, node: int, need: list[bool]) -> tuple[tuple[int, ...], int | None, int | None]:
    """Oracle from op/ofs/child alone: a MUL node's downward view leaves out its first indicator child that
    needs no derivative (lambda), which is its guard. Returns (view, lambda, guard)."""
    kids = tuple(t.child[t.ofs[node]:t.ofs[node + 1]])
    lam = None
    if t.op[node] == Op.MUL:
        lam = next((c for c in kids if t.op[c] == Op.INDICATOR and not need[c]), None)
    view = kids if lam is None else tuple(c for k, c in enumerate(kids) if k != kids.index(lam))
    return view, lam, lam


def replay_downward(t, v_content: dict[int, int]) -> None:
    """Replay the downward schedule on d slots: a node finds its own d where dn_self says, a first term
    lands in a free slot, every later term in the slot that holds its child; a MUL node (and a node whose
    view left an indicator out) reads its guard's v first, then its view's children; the posteriors then
    read their indicator's slot (or the never-written slot 0)."""
    need = t.schedule.needs
    codes = [c for c, n in zip(t.dn_run_code, t.dn_run_n) for _ in range(n)]
    live = {t.root_d: t.root}
    seen = {t.root}
    vp = dp = 0
    nonzero_param = (lambda slot: slot == t.one_slot if t.one_slot is not None else
                     slot < len(t.param) and t.target.to_fraction(t.param[slot]) != 0)
    for k, (node, code) in enumerate(zip(t.down, codes)):
        kids, lam, guard = expected_view(t, node, need)
        assert tuple(t.schedule.down_kids(node)) == kids
        assert live.pop(t.dn_self[k], None) == node, f"step {k}: node {node} does not find its d"
        terms = [j for j, c in enumerate(kids) if need[c]]
        if code & 0x80 or code & DN_GUARD:                 # the guard's v, then (MUL) the view's children
            assert (v_content.get(t.dn_vc[vp]) == guard) if guard is not None else nonzero_param(t.dn_vc[vp])
            vp += 1
        else:
            assert lam is None
        if code & 0x80:
            assert code & 0x3f == len(kids) and code >> 8 == sum(1 << j for j in terms)
            for j, c in enumerate(kids):                   # the MUL kernels read the other children's values
                if terms == [j]:                           # its own term never uses it: any nonzero word
                    assert nonzero_param(t.dn_vc[vp + j])
                else:
                    assert v_content.get(t.dn_vc[vp + j]) == c, f"step {k}: v of child {c} was overwritten"
            vp += len(kids)
        else:
            assert code & 0x3f == len(terms) and (code & DN_GUARD != 0) == (lam is not None)
        for c in (kids[j] for j in terms):
            entry = t.dn_dc[dp]
            dp += 1
            if t.target.kind == "fixed":                   # q formats: the slot alone (their add is exact)
                slot, first = entry, c not in seen
            else:
                slot, first = entry >> 1, entry & 1
            assert slot != ZERO_SLOT and first == (c not in seen), f"step {k}: entry {entry} for child {c}"
            if first:
                assert slot not in live, f"step {k}: child {c}'s first term overwrites node {live.get(slot)}"
                live[slot] = c
                seen.add(c)
            else:
                assert live.get(slot) == c, f"step {k}: child {c}'s term finds {live.get(slot)}"
    assert vp + 1 == len(t.dn_vc) and nonzero_param(t.dn_vc[vp]) and dp == len(t.dn_dc)   # one unread entry at the end
    served = set(t.health) if t.derivatives == "health" else set(range(t.n_vars))
    for v in range(t.n_vars):
        for s in range(t.var_slot[v], t.var_slot[v + 1]):
            node = t.slot_node[s]
            if v in served and node in seen:
                assert live.get(t.post_d[s]) == node, f"slot {s}: the posterior reads {t.post_d[s]}"
            else:
                assert t.post_d[s] == ZERO_SLOT


@pytest.mark.parametrize("name,target,derivatives", [("rover", "bfp32", "health"), ("rover", "q31@30", "all"),
                                                     ("alarm", "q15@14", "health"), ("alarm", "bfp32", "all")])
def test_replayed_schedules_never_overwrite_a_live_value(name, target, derivatives):
    t = tables(name, target, derivatives)
    v_content = replay_upward(t)
    assert v_content[t.root_v] == t.root
    replay_downward(t, v_content)


@pytest.mark.parametrize("name,target", [("rover", "bfp32"), ("rover", "q15@14"), ("alarm", "float32")])
def test_lookup_rows_are_the_emulated_upward_values(name, target):
    """Every lookup word is what the emulation's upward pass (fixedpoint.upward_raw, the contract) stores in
    that node when only its variable is observed in that state, or nothing is observed (the last row)."""
    t = tables(name, target)
    tg = t.target
    plan = FlatCircuit(circuit_of(t), tg)
    assert len(t.schedule.lookups) == t.lk_ofs[-1] > 0
    for v in range(t.n_vars):
        a, b = t.var_slot[v], t.var_slot[v + 1]
        m = t.lk_ofs[v + 1] - t.lk_ofs[v]
        assert t.lk_vofs[v + 1] - t.lk_vofs[v] == (b - a) * m
        for row in range(b - a + 1):                         # each state, then unobserved
            lam = [tg.one] * t.n_nodes
            for s in range(a, b):
                if row < b - a and s - a != row:
                    lam[t.slot_node[s]] = tg.zero
            want = upward_raw(plan, tg, lam)
            for j in range(m):
                k = t.lk_ofs[v] + j
                got = t.lk_val[t.lk_vofs[v] + row * m + j] if row < b - a else t.lk_none[k]
                assert same_word(got, want[t.schedule.lookups[k]]), (v, row, j)


def test_layouts_are_tight_on_the_rover():
    """Slots are shared: far fewer words than nodes (issue 5: bfp32 needs <= ~1000 words in all)."""
    t = tables("rover", "bfp32")
    need = t.schedule.needs
    assert t.n_d < sum(need) and t.n_v < t.n_nodes
    assert t.n_v + t.n_d <= 1000
    lay = t.schedule.v_layout
    assert lay.n_slots == len(t.param) + t.n_slots + lay.n_persistent + lay.n_temporary


def test_v_layout_gives_each_group_a_block_and_reuses_freed_slots():
    """Leaves 0, 1; group [2, 3] (both f(0, 1)), [4] = f(2, 3), [5] = f(4), [6] = f(5, 1) the kept root: the
    root takes slot 2; [2, 3] the block 3-4; node 4 slot 5 (2 and 3 are still read); node 5 the freed 3."""
    kids = [(), (), (0, 1), (0, 1), (2, 3), (4,), (5, 1)]
    lay = v_layout(2, kids, [[2, 3], [4], [5], [6]], {6})
    assert lay.slot == (0, 1, 3, 4, 5, 3, 2) and lay.n_slots == 6 and lay.n_temporary == 3


def test_d_layout_frees_a_node_slot_when_it_is_processed():
    """Root 4 -> 3 -> 2 (a chain): each node's slot is free once its d is read, so its child takes it."""
    lay = d_layout(5, 4, [4, 3, 2], [[3], [2], [0]], keep={0})
    assert lay.slot[4] == lay.slot[3] == lay.slot[2] == lay.slot[0] == 1
    assert lay.n_slots == 2 and lay.first == ((True,), (True,), (True,))


def _emulated_passes(circuit, target, t, row, clamps):
    """(v, d) of the emulation (docs/fixed-point.md) on one evidence row, in the tables' numbering."""
    c = leaves_first(circuit)                              # the tables' node numbering
    plan = FlatCircuit(c, target, t.served_vars)
    lam = []
    for i in range(c.n_nodes):
        if c.op[i] == Op.INDICATOR:
            var, s = int(c.ind_var[i]), int(c.ind_state[i])
            o = row[var] if row[var] >= 0 else clamps.get(var, -1)
            lam.append(target.one if o < 0 or o == s else target.zero)
        else:
            lam.append(None)
    v = upward_raw(plan, target, lam)
    return v, downward_raw(plan, target, v)


def _skipped_first_rows(t, circuit, target, ev, clamps) -> list[int]:
    """Rows where a scheduled node has d = 0 while one of its terms would be a child's first term and
    that child later gets a nonzero term (the case a stale slot would break)."""
    first_of = {}                                          # child -> the parent holding its first term
    dp = 0
    need = t.schedule.needs
    for node in t.down:
        for ch in (ch for ch in t.schedule.down_kids(node) if need[ch]):
            if t.dn_dc[dp] & 1:
                first_of[ch] = node
            dp += 1
    zero = target.is_zero
    rows = []
    for r in range(len(ev)):
        v, d = _emulated_passes(circuit, target, t, ev[r], clamps)
        if any(zero(d[p]) and not zero(d[ch]) for ch, p in first_of.items()):
            rows.append(r)
    return rows


def _zero_guard_rows(t, circuit, target, ev, clamps) -> list[int]:
    """Rows where a scheduled node with d != 0 is skipped because its guard (a left-out indicator) is ZERO."""
    zero = target.is_zero
    rows = []
    for r in range(len(ev)):
        v, d = _emulated_passes(circuit, target, t, ev[r], clamps)
        if any(t.schedule.down_guard(i) is not None and not zero(d[i]) and zero(v[t.schedule.down_guard(i)]) for i in t.down):
            rows.append(r)
    return rows


def _c_equals_emulation(clamps, circuit, t, tg, ev, tmp_path) -> None:
    """The generated C's f, d and posteriors on the rows ``ev`` equal the emulation's, bit for bit."""
    meta = {"model": t.model, "target": tg.name}
    files = tables_c.render_all(t, meta)
    layout = telemetry.layout_for(t, 8)
    files.update(telemetry.render_c(layout, t.model, header.banner("iswhm_telemetry", meta)))
    write_files(tmp_path, files)
    exe = compile_harness(tmp_path, t.model, t.n_vars, BATCH_HARNESS, "batch",
                          ["iswhm_eval.c", f"{t.model}_tables.c", "iswhm_telemetry.c"])
    raw = run_rows(exe, ev.astype(np.int16).tobytes())
    want = run_batch(circuit, tg, ev, clamps, t.floor_raw, served=t.served_vars)
    S = len(want["slots"])
    rec = np.dtype([("f", want["f"].dtype), ("d", want["d"].dtype, (S,)), ("q", want["posterior"].dtype, (S,)),
                    ("flag", "u1"), ("packet", "u1", (layout.n_bytes,))])
    got = np.frombuffer(raw, dtype=rec)
    assert got["f"].tobytes() == want["f"].tobytes()
    assert got["d"].tobytes() == want["d"].tobytes()
    assert got["q"].tobytes() == want["posterior"].tobytes()


@pytest.mark.parametrize("target", ["bfp32", "q15@14"])
def test_zero_guards_skip_nodes_exactly_in_c(target, tmp_path):
    """Evidence where nodes with d != 0 are skipped because their guard (a left-out unserved indicator) is
    ZERO: the C equals the emulation bit for bit, run twice over the rows (stale slots)."""
    model, circuit = network("rover")
    t = tables("rover", target)
    tg = get_target(target)
    ev = sample_evidence(model, 40, seed=8)
    rows = _zero_guard_rows(t, circuit, tg, ev, clamps_of(model))
    assert len(rows) >= 5                                  # the case happens on realistic evidence
    _c_equals_emulation(clamps_of(model), circuit, t, tg, np.concatenate([ev[rows], ev[rows[::-1]]]), tmp_path)


@pytest.mark.parametrize("target", ["bfp32", "q31@30"])
def test_skipped_first_terms_leave_valid_slots_in_c(target, tmp_path):
    """Evidence where a node with d = 0 is skipped although it holds a child's first term, and the
    child's d is nonzero from a later parent: the C's d and posteriors equal the emulation's."""
    model, circuit = network("rover")
    t = tables("rover", target)
    tg = get_target(target)
    ev = sample_evidence(model, 60, seed=3)
    rows = _skipped_first_rows(t, circuit, tg, ev, clamps_of(model))
    assert len(rows) >= 5                                  # the case happens on realistic evidence
    ev = np.concatenate([ev[rows], ev[rows[::-1]]])       # and runs twice, over stale slots
    _c_equals_emulation(clamps_of(model), circuit, t, tg, ev, tmp_path)


@pytest.mark.parametrize("target", ["bfp32", "q31@30"])
def test_a_circuit_without_a_nonzero_parameter_guards_with_a_one_slot(target, tmp_path):
    """No nonzero parameter to serve as the never-ZERO guard of an unguarded MUL view: the tables add one
    v slot that iswhm_init sets to ONE. Circuit over A, B (health: A only) with one parameter p = 0:
    s = a0 + a1, m = MUL(s, a0) (both children need: unguarded), g1 = MUL(a1, b1) (view (a1): d passed
    on), g2 = MUL(a0, b0, s) (view (a0, s)), z = MUL(p, a0); root = m + g1 + g2 + z. Every evidence set:
    the C equals the emulation bit for bit."""
    circuit = make_circuit([0, 0, 0, 0, int(Op.ADD), int(Op.MUL), int(Op.MUL), int(Op.MUL), int(Op.PARAM),
                            int(Op.MUL), int(Op.ADD)],
                           [(), (), (), (), (0, 1), (4, 0), (1, 3), (0, 2, 4), (), (8, 0), (5, 6, 7, 9)],
                           {0: (0, 0), 1: (0, 1), 2: (1, 0), 3: (1, 1)}, {8: (Fraction(0), ())}, 10, ("A", "B"),
                           (("x", "y"), ("x", "y")))
    tg = get_target(target)
    t = build_tables(circuit, tg, "tiny", {}, [0], 0, "health")
    assert t.one_slot == t.n_v - 1 and t.schedule.unread_slot == t.one_slot
    assert sorted(t.schedule.down_lambda(i) for i in t.down if t.schedule.down_lambda(i) is not None) == sorted(
        t.slot_node[s] for s in (2, 3))                     # g1 and g2 leave out b1 and b0
    replay_downward(t, replay_upward(t))
    ev = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)] * 2, dtype=np.int16)
    _c_equals_emulation({}, circuit, t, tg, ev, tmp_path)
