"""Our compiler's own figures on pgmpy's networks: width per heuristic, AC size, compile time.

    python bench/compile_size.py                      # the default list
    python bench/compile_size.py alarm munin --heuristic min-fill
    python bench/compile_size.py --all                # every network pgmpy ships (munin1 may be refused)
    python bench/compile_size.py alarm hepar2 --heuristic auto,ops --ck   # default vs 'ops' vs compiled-knowledge

Each network is compiled in a fresh subprocess so that the peak memory (max RSS) column is its own.
``arith_ops`` (edges - op nodes) is the size compilers report as operations; ``--ck`` adds
compiled-knowledge's default compiler (in bench/compile_eval.py's Python >= 3.12 venv) and the
arith/ck ratio. The side-by-side speed benchmark against compiled-knowledge and pyAgrum is
bench/compile_eval.py.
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


def ck_row(name: str, timeout: int) -> dict:
    """compiled-knowledge's default compiler on the same model (a Hugin .net written by iswhm), in the
    peer venv of bench/compile_eval.py: compile time, op nodes, arcs and arithmetic operations."""
    import tempfile

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from compile_eval import peer_python, run_peer
    from iswhm_dsl.loader import dumps, load

    py, why = peer_python()
    if py is None:
        return {"error": why}
    with tempfile.TemporaryDirectory() as tmp:
        net = os.path.join(tmp, f"{name}.net")
        with open(net, "w") as fh:
            fh.write(dumps(load(os.path.join(networks_dir(), f"{name}.bif.gz")), ".net"))
        return run_peer(py, "ck_size", {"network": name, "net": net}, timeout)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("networks", nargs="*")
    ap.add_argument("--all", action="store_true", help="every .bif.gz pgmpy ships")
    ap.add_argument("--heuristic", default="auto", help="one or more, comma-separated (e.g. auto,ops)")
    ap.add_argument("--max-edges", type=int, default=50_000_000)
    ap.add_argument("--ck", action="store_true", help="also compiled-knowledge's default compiler (arith/ck column)")
    ap.add_argument("--timeout", type=int, default=900, help="seconds per compile (ours and compiled-knowledge's)")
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

    cols = ["network", "heuristic", "vars"] + [f"w:{h}" for h in HEURISTICS] + [
        "width", "nodes", "edges", "ops", "arith_ops", "arith/ck", "depth", "compile_s", "compile_cpu_s", "maxrss_mb"]
    if not args.json:
        print(" | ".join(cols))
        print(" | ".join("---" for _ in cols))
    for name in names:
        ck = ck_row(name, args.timeout) if args.ck else {}
        for heuristic in args.heuristic.split(","):
            print_row(name, heuristic, args, cols, ck)
        if args.ck and not args.json:
            what = (f"refused: {ck['error']}" if "error" in ck else
                    f"{ck['ops']:,} op nodes | {ck['arcs']:,} arcs | {ck['arith_ops']:,} arith_ops | "
                    f"{ck['compile_s']:.3f} s ({ck['compiler']})"
                    + (f" | its own copy of the network: {ck['example_arith_ops']:,} arith_ops in "
                       f"{ck['example_compile_s']:.3f} s" if "example_arith_ops" in ck else ""))
            print(f"{name} | compiled-knowledge | {what}", flush=True)
        elif args.ck:
            print(json.dumps(dict(ck, network=name, heuristic="compiled-knowledge")))
    return 0


def print_row(name: str, heuristic: str, args, cols: list[str], ck: dict) -> None:
    """Measure one network with one heuristic in a fresh subprocess and print its row."""
    from iswhm_dsl.ac.order import HEURISTICS

    try:
        run = subprocess.run([sys.executable, __file__, "--one", name, "--heuristic", heuristic,
                              "--max-edges", str(args.max_edges)], capture_output=True, text=True,
                             timeout=args.timeout)
    except subprocess.TimeoutExpired:
        print(f"{name} | {heuristic} | timed out after {args.timeout} s", flush=True)
        return
    if run.returncode != 0:
        print(f"{name} | {heuristic} | failed: "
              f"{run.stderr.strip().splitlines()[-1] if run.stderr.strip() else run.returncode}")
        return
    row = json.loads(run.stdout)
    row["heuristic"] = heuristic
    reference = ck.get("example_arith_ops") or ck.get("arith_ops")  # ck's own copy first, as compile_eval
    if reference and "arith_ops" in row:
        row["arith/ck"] = row["arith_ops"] / reference
    if args.json:
        print(json.dumps(row))
        return
    if "error" in row:
        print(f"{name} | {heuristic} | {row['vars']} | " + " | ".join(str(row[f"w:{h}"]) for h in HEURISTICS)
              + f" | refused: {row['error']}")
        return
    cells = []
    for c in cols:
        v = row.get(c, "")
        cells.append(f"{v:.3f}" if isinstance(v, float) else f"{v:,}" if isinstance(v, int) and c != "vars"
                     else str(v))
    print(" | ".join(cells), flush=True)


if __name__ == "__main__":
    sys.exit(main())
