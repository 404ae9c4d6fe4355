"""Time the bit-exact batch emulation (run_batch) on 10^4 random evidence sets per target.

Usage: python bench/fixedpoint_batch.py [SPEC ...]   (default: the rover and pgmpy's alarm)
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

from iswhm_dsl.ac.compiler import compile_circuit
from iswhm_dsl.loader import load
from iswhm_dsl.tables.emulate import clamps_of, run_batch
from iswhm_dsl.targets.registry import get_target


def default_specs() -> list[str]:
    out = ["specs/rover/rover.yaml"]
    try:
        import pgmpy

        alarm = os.path.join(os.path.dirname(pgmpy.__file__), "utils", "example_models", "alarm.bif.gz")
        if os.path.exists(alarm):
            out.append(alarm)
    except ImportError:
        pass
    return out


def main(paths: list[str], n: int = 10_000) -> None:
    for path in paths:
        model = load(path)
        c = compile_circuit(model)
        rng = np.random.default_rng(0)
        ev = np.full((n, len(c.var_names)), -1, dtype=np.int64)
        for v, states in enumerate(c.var_states):
            obs = rng.random(n) < 0.3
            ev[obs, v] = rng.integers(0, len(states), size=int(obs.sum()))
        for name in ("q15@14", "q31@30", "float32", "bfp32"):
            t0 = time.perf_counter()
            run_batch(c, get_target(name), ev, clamps_of(model))
            print(f"{os.path.basename(path)}: {c.n_nodes} nodes, {name}: {n} evidence sets in "
                  f"{time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main(sys.argv[1:] or default_specs())
