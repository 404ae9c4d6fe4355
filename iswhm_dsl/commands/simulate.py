"""``iswhm simulate SCENARIO [-o DIR]``: run one scenario spec and write its trace, plots and report.

Outputs (written all or nothing into DIR, default ``sim-<scenario>``): ``trace.csv`` (every 10 ms:
plant signals, control mode, ISWHM evidence, published posteriors, task events), ``trace.png``
(the panels of the paper's Figure 7 with the fault onset marked), ``schedule.png`` (a Gantt chart
of the OSEK tasks around an ISWHM job) and ``report.json`` (the outcome and per-task kernel
observations), and ``signals.csv``: the integer signals the ISWHM task pushed, as a signal trace
(docs/diagnosis-tests.md) that ``iswhm replay SPEC DIR/signals.csv --target T`` turns back into the
simulator's posteriors cycle by cycle, bit for bit. Exit status 0 when the scenario's expected
diagnosis holds, 1 when it does not, 2 for bad input.
"""
from __future__ import annotations

import argparse
import sys

TARGETS = ("bfp32", "q31", "q15", "float32")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="run a scenario on the simulated rover and write trace, plots, report")
    p.add_argument("scenario", help="a scenario spec (specs/scenarios/*.yaml)")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="output directory (default sim-<scenario>)")
    p.add_argument("--target", default="bfp32", choices=TARGETS,
                   help="arithmetic of the ISWHM task's bit-exact emulation (default bfp32)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    p.add_argument("--json", action="store_true", help="print report.json on stdout instead of the summary line")
    p.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from iswhm_dsl.diagnosis.rover_signals import RecordingTask, signals_csv
    from iswhm_dsl.io import atomic_write_dir
    from iswhm_dsl.nxt_sim.rover import outputs
    from iswhm_dsl.nxt_sim.rover.scenario import load_scenario, simulate

    scenario = load_scenario(args.scenario)
    t0 = time.perf_counter()
    from iswhm_dsl.commands.progress import Progress

    progress = Progress("simulate", quiet=args.quiet or args.json)
    progress(f"flying {scenario.name}")
    try:
        result = simulate(scenario, args.seed, args.target, task_type=RecordingTask)
    finally:
        progress.done()
    wall = time.perf_counter() - t0
    files = {"trace.csv": outputs.trace_csv(result), "trace.png": outputs.trace_png(result),
             "schedule.png": outputs.schedule_png(result), "report.json": outputs.run_report_json(result, wall),
             "signals.csv": signals_csv(result.task)}
    out = args.output or f"sim-{scenario.name}"
    atomic_write_dir(out, files)
    o = result.outcome
    if args.json:
        sys.stdout.write(files["report.json"])
        return 0 if o.passed else 1
    verdict = "PASS" if o.passed else "FAIL"
    detail = f"detected {o.culprit} after {o.latency_ms:g} ms" if o.latency_ms is not None else (
        f"expected {o.culprit}, not detected" if o.culprit else "no fault expected")
    alarms = f", false alarms: {', '.join(f'{n}@{t:g}' for n, t, _ in o.false_alarms)}" if o.false_alarms else ""
    print(f"{verdict} {scenario.name}: {detail}{alarms}; {o.sim_ms / 1000:.1f} s simulated in {wall:.2f} s "
          f"({o.sim_ms / 1000 / wall:.0f}x real time, {o.engine}); wrote {out}/")
    return 0 if o.passed else 1
