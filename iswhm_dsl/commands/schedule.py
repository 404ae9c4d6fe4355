"""``iswhm schedule OIL --costs FILE``: simulate an OSEK task set alone and compare with RTA.

Exit status 0 when every task meets its deadline within its RTA bound, 1 when a deadline is
missed, an activation is lost, a kernel error occurs or the simulation exceeds a bound (a bug),
2 for bad input.
"""
from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("schedule", help="simulate an OSEK task set (OIL + costs) and compare with "
                       "response-time analysis")
    p.add_argument("oil", help="the OIL file (nxtOSEK syntax)")
    p.add_argument("--costs", required=True, help="execution costs per task (YAML or JSON)")
    p.add_argument("--duration", type=float, default=10_000.0, metavar="MS",
                   help="simulated time in ms (default 10000)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="also write a Gantt chart (around the first deadline miss, else the lowest-priority "
                   "task's longest response): releases, deadlines, preemptions, misses in red")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import json

    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.nxt_sim.osek.costs import load_costs
    from iswhm_dsl.nxt_sim.osek.oil import load
    from iswhm_dsl.nxt_sim.osek.schedule import format_table, simulate

    if not 0 < args.duration <= 3_600_000:
        raise IswhmError.at("E010", f"--duration {args.duration:g} ms must be in (0, 3600000]")
    config = load(args.oil)
    costs = load_costs(args.costs, config)
    report, kernel = simulate(config, costs, args.duration)
    if args.plot is not None:
        from pathlib import Path

        from iswhm_dsl.io import atomic_write
        from iswhm_dsl.nxt_sim.osek.trace import schedule_window
        from iswhm_dsl.nxt_sim.rover.schedule_plot import gantt_png

        title = f"OSEK schedule of {Path(args.oil).name} with {Path(args.costs).name}"
        atomic_write(args.plot, gantt_png(kernel, schedule_window(kernel), title))
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        import sys
        for w in report.warnings:
            print(w, file=sys.stderr)
        print(format_table(report))
    return 1 if report.failed else 0
