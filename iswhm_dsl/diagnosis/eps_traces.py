"""Signal traces of the EPS example (specs/examples/eps): nominal operation and five faults.

A 90 s stretch of orbit sampled every 200 ms: sunlit, the payload on from 15.1 s to 25.3 s, an
eclipse from 55.3 s to 75.5 s; each fault starts at 35 s. Signals carry Gaussian noise from a
seeded generator, so the same seed writes the same bytes. ``python -m iswhm_dsl.diagnosis.eps_traces
[DIR]`` rewrites the bundled traces (default: specs/examples/eps/traces of the package).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from iswhm_dsl.diagnosis.trace import trace_csv

SIGNALS = ("sun_flag", "payload_on", "sa_ma.0", "sa_ma.1", "charge_ma", "load_ma", "batt_mv", "bus_mv",
           "batt_temp_dc", "sw.misses.adcs", "sw.misses.comms")
STEP_MS, DURATION_MS, ONSET_MS = 200, 90_000, 35_000
PAYLOAD_MS, ECLIPSE_MS = (15_100, 25_300), (55_300, 75_500)
FAULTS = ("nominal", "battery_degraded", "solar_string_degraded", "regulator_fault", "bus_short", "adcs_overrun")
SEEDS = dict(zip(FAULTS, range(101, 101 + len(FAULTS))))


def _inside(t: int, span: tuple[int, int]) -> bool:
    return span[0] <= t < span[1]


def rows(fault: str, seed: int) -> list[tuple[int, dict[str, int]]]:
    """The trace rows of one run: (t_ms, {signal: value})."""
    if fault not in FAULTS:
        raise ValueError(f"unknown EPS fault {fault!r}")
    rng = np.random.default_rng(seed)
    out, temp = [], 250.0
    for t in range(STEP_MS, DURATION_MS + 1, STEP_MS):
        on = fault != "nominal" and t >= ONSET_MS
        sun, payload = not _inside(t, ECLIPSE_MS), _inside(t, PAYLOAD_MS)
        strings = [1800.0 if sun else 0.0, 1800.0 if sun else 0.0]
        if on and fault == "solar_string_degraded" and sun:
            strings[1] = 800.0
        strings = [max(0.0, s + rng.normal(0, 30 if s else 3)) for s in strings]
        load = 1500 + (1800 if payload else 0) + (3500 if on and fault == "bus_short" else 0) + rng.normal(0, 40)
        charge = sum(strings) - load if not (on and fault == "regulator_fault") else -load
        batt = 7900 + 0.05 * charge - (750 * min(1.0, (t - ONSET_MS) / 2000) if on and fault == "battery_degraded"
                                       else 0)
        if on and fault == "battery_degraded":
            temp = min(520.0, temp + 40 * STEP_MS / 1000)
        p_miss = 0.7 if on and fault == "adcs_overrun" else 0.002
        out.append((t, {"sun_flag": int(sun), "payload_on": int(payload), "sa_ma.0": round(strings[0]),
                        "sa_ma.1": round(strings[1]), "charge_ma": round(charge + rng.normal(0, 20)),
                        "load_ma": round(load), "batt_mv": round(batt + rng.normal(0, 8)),
                        "bus_mv": round(5000 + rng.normal(0, 5)), "batt_temp_dc": round(temp + rng.normal(0, 3)),
                        "sw.misses.adcs": int(rng.random() < p_miss), "sw.misses.comms": int(rng.random() < 0.002)}))
    return out


def write_traces(directory) -> list[Path]:
    """Write ``<fault>.csv`` for every fault (and nominal) into ``directory``; the paths written."""
    from iswhm_dsl.io import atomic_write

    paths = []
    for fault in FAULTS:
        path = Path(directory) / f"{fault}.csv"
        header = f"# EPS example trace: {fault} (seed {SEEDS[fault]}), written by iswhm_dsl.diagnosis.eps_traces\n"
        atomic_write(path, header + trace_csv(SIGNALS, rows(fault, SEEDS[fault])))
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    from iswhm_dsl.bundled import SPECS

    args = sys.argv[1:] if argv is None else argv
    for path in write_traces(args[0] if args else SPECS / "examples" / "eps" / "traces"):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
