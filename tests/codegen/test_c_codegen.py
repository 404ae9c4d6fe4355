"""Generated C vs the bit-exact Python emulation (H6b's runtime) on 10^4 evidence sets, for the rover model and
pgmpy's alarm on every target; observed error vs exact rationals / float64 within the certified bound."""
from __future__ import annotations

from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from oracles.c_harness import BATCH_HARNESS, compile_harness, run_rows, sample_evidence, write_files
from oracles.networks import ROOT, pgmpy_network
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load
from iswhm_dsl.codegen import header, tables_c, telemetry
from iswhm_dsl.tables.emulate import clamps_of, run_batch
from iswhm_dsl.tables.layout import build_tables
from iswhm_dsl.targets.registry import get_target
from iswhm_dsl.verify.analysis import bounds
from iswhm_dsl.verify.analysis.error_search import exact_posteriors

N_SETS = 10_000
TARGETS = ("q15@14", "q31@30", "float32", "bfp32")      # q15/q31 at F=15/31 overflow on both networks
FLOOR = Fraction(1, 20)                                 # q formats: the bound is checked at P(e) >= FLOOR


@lru_cache(maxsize=None)
def network(name: str):
    path = ROOT / "specs" / "rover" / "rover.yaml" if name == "rover" else pgmpy_network(name)
    model = load(path)
    return model, compile_model(model)


def generate(name: str, tname: str, directory: Path, derivatives: str = "health"):
    model, cm = network(name)
    circuit = cm.circuit
    target = get_target(tname)
    health = model.health_outputs()
    tb = bounds.analyse(circuit, target, health, None, FLOOR if target.has_floor else None, derivatives)
    tables = build_tables(circuit, target, name, clamps_of(model), health, tb.floor_raw if target.has_floor else 0,
                          derivatives)
    meta = {"model": tables.model, "target": target.name}
    files = tables_c.render_all(tables, meta)
    layout = telemetry.layout_for(tables, 8)
    files.update(telemetry.render_c(layout, tables.model, header.banner("iswhm_telemetry", meta)))
    write_files(directory, files)
    return model, cm, target, tables, tb, layout


@pytest.mark.parametrize("name,tname,derivatives", [(n, t, "health") for n in ("rover", "alarm") for t in TARGETS]
                         + [("rover", t, "all") for t in TARGETS] + [("alarm", "q31@30", "all"), ("alarm", "bfp32", "all")])
def test_generated_c_is_bit_exact_and_within_the_bound(name, tname, derivatives, tmp_path):
    model, cm, target, tables, tb, layout = generate(name, tname, tmp_path, derivatives)
    circuit = cm.circuit
    exe = compile_harness(tmp_path, tables.model, tables.n_vars, BATCH_HARNESS, "batch",
                          ["iswhm_eval.c", f"{tables.model}_tables.c", "iswhm_telemetry.c"])
    ev = sample_evidence(model, N_SETS, seed=7)
    raw = run_rows(exe, ev.astype(np.int16).tobytes())
    want = run_batch(circuit, target, ev, clamps_of(model), tables.floor_raw, served=tables.served_vars)
    full = run_batch(circuit, target, ev, clamps_of(model), tables.floor_raw)     # the unpruned sequence
    served = [k for k, (v, _) in enumerate(want["slots"]) if tables.served_vars is None or v in tables.served_vars]
    assert want["d"][:, served].tobytes() == full["d"][:, served].tobytes()
    assert want["posterior"][:, served].tobytes() == full["posterior"][:, served].tobytes()
    if tables.served_vars is not None:                  # the pruned pass computes no other derivative
        rest = want["d"][:, [k for k in range(len(want["slots"])) if k not in served]]
        assert not np.frombuffer(rest.tobytes(), dtype=np.uint8).any()
    S = len(want["slots"])
    rec = np.dtype([("f", want["f"].dtype), ("d", want["d"].dtype, (S,)), ("q", want["posterior"].dtype, (S,)),
                    ("flag", "u1"), ("packet", "u1", (layout.n_bytes,))])
    got = np.frombuffer(raw, dtype=rec)
    assert len(got) == N_SETS
    assert got["f"].tobytes() == want["f"].tobytes()
    assert got["d"].tobytes() == want["d"].tobytes()
    assert got["q"].tobytes() == want["posterior"].tobytes()
    assert np.array_equal(got["flag"].astype(bool), want["flag"])

    # telemetry: the C packet of every row equals the Python encoder's
    fault_cols = [tables.var_slot[v] + s for v, s in layout.faults]
    for k in range(N_SETS):
        post = [want["posterior"][k, c] for c in fault_cols]
        assert bytes(got["packet"][k]) == telemetry.encode(layout, post, bool(want["flag"][k]), k), k

    # observed error: against float64 on every row, against exact rationals on a few
    health_cols = {v: list(range(tables.var_slot[v], tables.var_slot[v + 1])) for v in tables.health}
    ref = cm.query_batch(ev, backend="numpy")
    pe = ref.evidence_probability
    scale = float(1 << target.posterior_frac_bits)
    mine = want["posterior"].astype(np.float64) / scale
    ok_rows = pe > 0 if not target.has_floor else pe >= float(FLOOR) * (1 + 1e-12)
    assert ok_rows.sum() > 100
    checked = 0
    for v, cols in health_cols.items():
        bound = float(tb.var_bound(v))
        err = np.abs(mine[ok_rows][:, cols] - ref.posterior[ok_rows][:, cols])
        assert np.nanmax(err) <= bound + 1e-12, (model.variables[v].name, float(np.nanmax(err)), bound)
        checked += err.size
    assert checked > 1000
    rows = np.flatnonzero(ok_rows)[:12]
    for k in rows:
        row = clamped(model, ev[k])
        p_e, dx = exact_posteriors(circuit, row)
        for v, cols in health_cols.items():
            for s, col in enumerate(cols):
                node = circuit.indicator(v, s)
                lam_zero = row[v] not in (-1, s)
                exact = Fraction(0) if lam_zero else dx[node] / p_e
                computed = target.posterior_to_fraction(want["posterior"][k, col])
                assert abs(computed - exact) <= tb.var_bound(v), (k, model.variables[v].name, s)


def clamped(model, row) -> list[int]:
    out = [int(x) for x in row]
    for v, s in clamps_of(model).items():
        if out[v] < 0:
            out[v] = s
    return out


def test_generated_files_are_deterministic_and_strict_c99(tmp_path):
    _, _, _, tables, _, _ = generate("rover", "bfp32", tmp_path / "a")
    generate("rover", "bfp32", tmp_path / "b")
    for name in sorted(p.name for p in (tmp_path / "a").iterdir()):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    text = (tmp_path / "a" / "iswhm_eval.c").read_text()
    assert "malloc" not in text and "while (1)" not in text
    assert "iswhm_observe" in text and "iswhm_differentiate" in text


def test_posterior_api_rejects_bad_indices_and_unobserve(tmp_path):
    """The C API's bounds checks and unobserve behave like the emulation (no out-of-range reads)."""
    model, cm, target, tables, tb, layout = generate("rover", "q31@30", tmp_path)
    src = r'''#include <stdio.h>
#include <stdint.h>
#include "iswhm_eval.h"
#include "%(model)s_tables.h"
int main(void)
{
    iswhm_init();
    printf("%%d %%d %%d\n", iswhm_observe(%(n_vars)du, 0u), iswhm_observe(0u, 99u), iswhm_unobserve(%(n_vars)du));
    (void)iswhm_observe(0u, 1u);
    (void)iswhm_unobserve(0u);
    (void)iswhm_evaluate();
    iswhm_differentiate();
    printf("%%lu %%lu\n", (unsigned long)iswhm_posterior(%(n_vars)du, 0u), (unsigned long)iswhm_posterior(3u, 0u));
    return 0;
}
'''
    exe = compile_harness(tmp_path, tables.model, tables.n_vars, src, "api", ["iswhm_eval.c", f"{tables.model}_tables.c"])
    lines = run_rows(exe, b"").decode().split("\n")
    assert lines[0] == "-1 -1 -1"
    want = run_batch(cm.circuit, target, np.full((1, tables.n_vars), -1), clamps_of(model), tables.floor_raw)
    assert lines[1] == f"4294967295 {int(want['posterior'][0, tables.var_slot[3]])}"   # ROVER_Q31_30_BAD_PROB


@pytest.mark.parametrize("tname", ["q31@30", "bfp32"])
def test_health_posteriors_are_the_posterior_words_in_health_order(tmp_path, tname):
    """iswhm_health_posteriors (the paper's getPosteriors()) writes <MODEL>_N_HEALTH_STATES words, each
    iswhm_posterior's word for that health state, over sampled evidence (some variables observed)."""
    model, cm, target, tables, tb, layout = generate("rover", tname, tmp_path)
    src = r'''#include <stdio.h>
#include <stdint.h>
#include "iswhm_eval.h"
#include "%(model)s_tables.h"
int main(void)
{
    int16_t ev[%(n_vars)d];
    static iswhm_prob_t post[%(upper)s_N_HEALTH_STATES];
    uint32_t v, s, k, n, bad = 0u, rows = 0u;
    iswhm_init();
    while (fread(ev, sizeof ev, 1, stdin) == 1) {
        iswhm_unobserve_all();
        for (v = 0u; v < %(n_vars)du; ++v) {
            if (ev[v] >= 0) {
                (void)iswhm_observe(v, (uint32_t)ev[v]);
            }
        }
        n = iswhm_health_posteriors(post);
        bad += n != %(upper)s_N_HEALTH_STATES;
        for (k = 0u, n = 0u; k < iswhm_health_count(); ++k) {
            v = iswhm_health_var(k);
            for (s = 0u; s < iswhm_state_count(v); ++s, ++n) {
                bad += post[n] != iswhm_posterior(v, s);
            }
        }
        ++rows;
    }
    printf("%%lu %%lu\n", (unsigned long)rows, (unsigned long)bad);
    return 0;
}
'''.replace("%(upper)s", tables.model.upper())
    exe = compile_harness(tmp_path, tables.model, tables.n_vars, src, "health", ["iswhm_eval.c", f"{tables.model}_tables.c"])
    ev = sample_evidence(model, 200, seed=5)
    assert run_rows(exe, ev.astype(np.int16).tobytes()).decode().split() == ["200", "0"]
    assert tables.n_health_states == sum(len(model[model.variables[v].name].states) for v in tables.health)


@pytest.mark.parametrize("tname", ["q31@30", "bfp32"])
def test_passes_skipped_on_unchanged_evidence_never_return_stale_results(tmp_path, tname):
    """iswhm_evaluate / iswhm_differentiate return at once while no observe or unobserve changed a
    variable. Oracle: a seeded walk of observe / unobserve calls, a third of them repeating the current
    state; after every call f and every health posterior equal the emulation on the evidence so far."""
    model, cm, target, tables, tb, layout = generate("rover", tname, tmp_path)
    src = r'''#include <stdio.h>
#include <stdint.h>
#include "iswhm_eval.h"
#include "%(model)s_tables.h"
/* stdin: (var, state or -1) int16 pairs; stdout per pair: f, then every health posterior */
int main(void)
{
    int16_t op[2];
    static iswhm_prob_t post[%(upper)s_N_HEALTH_STATES];
    iswhm_word_t f;
    uint32_t n;
    iswhm_init();
    while (fread(op, sizeof op, 1, stdin) == 1) {
        if (op[1] >= 0) {
            (void)iswhm_observe((uint32_t)op[0], (uint32_t)op[1]);
        } else {
            (void)iswhm_unobserve((uint32_t)op[0]);
        }
        f = iswhm_evaluate();
        iswhm_differentiate();
        n = iswhm_health_posteriors(post);
        fwrite(&f, sizeof f, 1, stdout);
        fwrite(post, sizeof post[0], n, stdout);
    }
    return 0;
}
'''.replace("%(upper)s", tables.model.upper())
    exe = compile_harness(tmp_path, tables.model, tables.n_vars, src, "walk", ["iswhm_eval.c", f"{tables.model}_tables.c"])
    rng = np.random.default_rng(11)
    free = [v for v in range(tables.n_vars) if v not in tables.clamped]
    ev = np.full(tables.n_vars, -1, dtype=np.int64)
    ops, rows = [], []
    for _ in range(400):
        v = int(rng.choice(free))
        card = tables.var_slot[v + 1] - tables.var_slot[v]
        s = int(ev[v]) if rng.random() < 1 / 3 else int(rng.integers(-1, card))
        ops.append((v, s))
        ev[v] = s
        rows.append(ev.copy())
    raw = run_rows(exe, np.array(ops, dtype=np.int16).tobytes())
    want = run_batch(cm.circuit, target, np.array(rows), clamps_of(model), tables.floor_raw, served=tables.served_vars)
    cols = [tables.var_slot[v] + s for v in tables.health for s in range(tables.var_slot[v + 1] - tables.var_slot[v])]
    rec = np.dtype([("f", want["f"].dtype), ("q", want["posterior"].dtype, (len(cols),))])
    got = np.frombuffer(raw, dtype=rec)
    assert len(got) == len(ops) and sum(1 for k in range(1, len(rows)) if (rows[k] == rows[k - 1]).all()) > 50
    assert got["f"].tobytes() == want["f"].tobytes()
    assert got["q"].tobytes() == np.ascontiguousarray(want["posterior"][:, cols]).tobytes()
