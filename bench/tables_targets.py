"""Issue 5's targets side by side for every runtime target of the rover: bound, floor, RAM, flash and
ARM7TDMI cycles of one reasoning cycle, against the paper's 15 ms on the NXT (720,000 cycles at 48 MHz).

Cycles come from the qemu-arm instruction trace of `iswhm tables --report` (docs/tables.md): the
median and worst of K forward-sampled "observe all" evidence sets (every CMD and SENSOR observed, as
on board), "no evidence", and the observe-all worst with one flash wait state for the tables (code in
RAM; an upper bound). Needs arm-none-eabi-gcc and qemu-arm.

Usage: python bench/tables_targets.py [--samples K] [SPEC]      (default: 8 samples, the bundled rover)
"""
from __future__ import annotations

import argparse
from fractions import Fraction

from iswhm_dsl.bundled import ROVER_SPEC
from iswhm_dsl.release.build import build_artifacts, resolve_target, telemetry_bits_of
from iswhm_dsl.loader import load
from iswhm_dsl.codegen import arm_report

PAPER_CYCLES = 15_000 * 48            # 15 ms a cycle on the NXT's 48 MHz ARM7 (the paper, section 5)
GOALS = {"ram": 8 * 1024, "flash": 32 * 1024, "cycles": 72_000}
TARGETS = (("q15", Fraction(1, 20)), ("q31", Fraction(1, 10_000)), ("bfp32", Fraction(1, 10_000)),
           ("float32", Fraction(1, 10_000)))


def measure(spec: str, name: str, eps: Fraction, samples: int) -> dict:
    model = load(spec)
    art = build_artifacts(model, spec, resolve_target(name, None), eps, None, telemetry_bits_of(model, None),
                          widest_safe=True)
    t, tb = art.tables, art.bounds
    row = {"target": t.target.name, "bound": float(max(s.bound for s in tb.slots)),
           "floor": float(tb.floor) if t.target.kind == "fixed" else None, "passed": art.passed}
    evidences = {f"sample {k}": arm_report.observe_all_evidence(model, k) for k in range(samples)}
    evidences["none"] = [-1] * t.n_vars
    arm = arm_report.report(art.files, t.model, t.n_vars, evidences, modes=("arm",))["modes"]["arm"]
    row["ram"], row["flash"] = arm["ram"], arm["flash"]
    cycles = arm["cycles"]
    observed = [c["cycles"] for k, c in cycles.items() if k != "none"]
    row["observed_median"] = sorted(observed)[len(observed) // 2]
    row["observed_max"] = max(observed)
    row["none"] = cycles["none"]["cycles"]
    row["wait_ram_max"] = max(c["one_wait_state"]["code_in_ram"] for k, c in cycles.items() if k != "none")
    row["phases_worst"] = max(cycles.values(), key=lambda c: c["cycles"])["by_phase"]
    return row


def _mark(value: int, goal: int) -> str:
    return f"{value:,}{'' if value <= goal else ' (over)'}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", default=str(ROVER_SPEC))
    ap.add_argument("--samples", type=int, default=8)
    args = ap.parse_args()
    missing = arm_report.missing_tools()
    if missing:
        raise SystemExit(f"needs {', '.join(missing)} (Debian: gcc-arm-none-eabi qemu-user)")
    print(f"{args.spec}: one reasoning cycle (observe, evaluate, differentiate, posteriors), -mcpu=arm7tdmi -Os, "
          f"ARM mode; goals RAM <= {GOALS['ram']:,} B, flash <= {GOALS['flash']:,} B, <= {GOALS['cycles']:,} cycles")
    head = ("target", "bound", "P(e) floor", "RAM B", "flash B", "cycles observed (median / max)", "no evidence",
            "max, 1 wait state, code in RAM", "vs paper 15 ms")
    rows = []
    for name, eps in TARGETS:
        r = measure(args.spec, name, eps, args.samples)
        worst = max(r["observed_max"], r["none"])
        rows.append((r["target"] + ("" if r["passed"] else " (not certified)"), f"{r['bound']:.3g}",
                     "none" if r["floor"] is None else f"{r['floor']:.3g}", _mark(r["ram"], GOALS["ram"]),
                     _mark(r["flash"], GOALS["flash"]),
                     f"{r['observed_median']:,} / {_mark(r['observed_max'], GOALS['cycles'])}",
                     _mark(r["none"], GOALS["cycles"]), f"<= {r['wait_ram_max']:,}", f"{PAPER_CYCLES / worst:.1f}x faster"))
        print(f"  {r['target']}: worst-case phases {r['phases_worst']}", flush=True)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows)]
    for line in (head, *rows):
        print("  ".join(str(x).ljust(w) for x, w in zip(line, widths)))


if __name__ == "__main__":
    main()
