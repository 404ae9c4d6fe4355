"""Simulation speed against real time: the OSEK kernel alone (iswhm schedule's task set) and the
whole rover world (kernel + plant + software load). Prints a table; not a test.

    python bench/bench_sim.py [--seconds 60]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from iswhm_dsl.nxt_sim.osek.costs import load_costs
from iswhm_dsl.nxt_sim.rover.faults import Fault, FaultSet
from iswhm_dsl.nxt_sim.osek.oil import load
from iswhm_dsl.nxt_sim.osek.schedule import simulate
from iswhm_dsl.nxt_sim.rover.world import RoverWorld

ROOT = Path(__file__).resolve().parents[1]


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds per case")
    args = ap.parse_args()
    sim_s = args.seconds
    cfg = load(ROOT / "specs" / "rover" / "rover.oil")
    costs = load_costs(ROOT / "specs" / "rover" / "rover_costs.yaml", cfg)
    cases = [
        ("kernel only (iswhm schedule, rover costs)", lambda: simulate(cfg, costs, sim_s * 1000)),
        ("rover world, nominal, trace on",
         lambda: RoverWorld.build(cfg, seed=1).run(sim_s * 1000)),
        ("rover world, nominal, trace off",
         lambda: RoverWorld.build(cfg, seed=1, trace=False).run(sim_s * 1000)),
        ("rover world, file-store fault",
         lambda: RoverWorld.build(cfg, seed=1, faults=FaultSet([Fault("fs_fault", 3000, severity=0.9)]))
         .run(sim_s * 1000)),
    ]
    print(f"{'case':<45}{'sim s':>7}{'wall s':>9}{'x real (wall)':>15}{'x real (cpu)':>14}")
    for name, fn in cases:
        wall, cpu = timed(fn)
        print(f"{name:<45}{sim_s:>7.0f}{wall:>9.3f}{sim_s / wall:>15.1f}{sim_s / cpu:>14.1f}")


if __name__ == "__main__":
    main()
