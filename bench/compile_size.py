"""Our compiler's own figures on pgmpy's networks: width per heuristic, AC size, compile time.

    python bench/compile_size.py                      # the default list
    python bench/compile_size.py alarm munin --heuristic min-fill
    python bench/compile_size.py --all                # every network pgmpy ships (munin1 may be refused)

Each network is compiled in a fresh subprocess so that the peak memory (max RSS) column is its own.
The side-by-side benchmark against compiled-knowledge and pyAgrum is bench/compile_eval.py.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

DEFAULT = ["asia", "cancer", "earthquake", "survey", "sachs", "child", "insurance", "alarm", "hailfinder",
           "hepar2", "win95pts", "water", "mildew", "pathfinder", "andes", "munin"]


def networks_dir() -> str:
    import pgmpy

    return os.path.join(os.path.dirname(pgmpy.__file__), "utils", "example_models")


def measure(name: str, heuristic: str, max_edges: int | None) -> dict:
    """Runs inside the subprocess: load, orders per heuristic, one compile."""
    import resource

    from iswhm_dsl.ac.compiler import compile_circuit
    from iswhm_dsl.ac.order import HEURISTICS, elimination_order
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.loader import load

    t0 = time.perf_counter()
    model = load(os.path.join(networks_dir(), f"{name}.bif.gz"))
    row = {"network": name, "vars": len(model), "load_s": time.perf_counter() - t0}
    for h in HEURISTICS:
        row[f"w:{h}"] = elimination_order(model, h).prediction.width
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        circuit = compile_circuit(model, heuristic=heuristic, max_edges=max_edges)
    except IswhmError as exc:
        row["error"] = str(exc)
        return row
    row["compile_s"] = time.perf_counter() - t0
    row["compile_cpu_s"] = time.process_time() - c0
    stats = circuit.stats()
    row.update({k: stats[k] for k in ("nodes", "edges", "ops", "arith_ops", "depth", "width")})
    row["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("networks", nargs="*")
    ap.add_argument("--all", action="store_true", help="every .bif.gz pgmpy ships")
    ap.add_argument("--heuristic", default="auto")
    ap.add_argument("--max-edges", type=int, default=50_000_000)
    ap.add_argument("--json", action="store_true", help="print one JSON object per network instead")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # internal: measure one network, print JSON
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(measure(args.one, args.heuristic, args.max_edges)))
        return 0
    names = args.networks or DEFAULT
    if args.all:
        names = sorted(p[: -len(".bif.gz")] for p in os.listdir(networks_dir()) if p.endswith(".bif.gz"))
    from iswhm_dsl.ac.order import HEURISTICS

    cols = ["network", "vars"] + [f"w:{h}" for h in HEURISTICS] + ["width", "nodes", "edges", "ops", "arith_ops", "depth",
                                                                   "compile_s", "compile_cpu_s", "maxrss_mb"]
    if not args.json:
        print(" | ".join(cols))
        print(" | ".join("---" for _ in cols))
    for name in names:
        run = subprocess.run([sys.executable, __file__, "--one", name, "--heuristic", args.heuristic,
                              "--max-edges", str(args.max_edges)], capture_output=True, text=True)
        if run.returncode != 0:
            print(f"{name} | failed: {run.stderr.strip().splitlines()[-1] if run.stderr.strip() else run.returncode}")
            continue
        row = json.loads(run.stdout)
        if args.json:
            print(json.dumps(row))
            continue
        if "error" in row:
            print(f"{name} | {row['vars']} | " + " | ".join(str(row[f"w:{h}"]) for h in HEURISTICS)
                  + f" | refused: {row['error']}")
            continue
        cells = []
        for c in cols:
            v = row.get(c, "")
            cells.append(f"{v:.3f}" if isinstance(v, float) else f"{v:,}" if isinstance(v, int) and c != "vars"
                         else str(v))
        print(" | ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
