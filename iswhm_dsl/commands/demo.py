"""``iswhm demo``: the main job on the bundled specs.

Loads and validates every spec under ``specs/`` (the rover model, its modules and the examples) and
prints a one-line summary of each; then runs every scenario under ``specs/scenarios`` on the
simulated rover (the ISWHM task on the bit-exact fixed-point emulation) and prints a scorecard:
scenario, expected culprit, diagnosed nodes, detection latency, false alarms, pass/fail. Exit
status 1 when a spec fails to load or a scenario fails.
"""
from __future__ import annotations

import argparse
from pathlib import Path

SPEC_SUFFIXES = (".yaml", ".yml", ".iswhm")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="validate the bundled specs and run the rover demo")
    p.add_argument("--specs", default=None, help="directory of specs (default: the bundled specs/)")
    p.add_argument("--target", default="bfp32", choices=("bfp32", "q31", "q15", "float32"),
                   help="arithmetic of the ISWHM task's emulation (default bfp32)")
    p.add_argument("--no-scenarios", action="store_true", help="only validate the specs")
    p.add_argument("--json", action="store_true", help="print one iswhm-demo/1 JSON document (specs, scenarios, cases)")
    p.set_defaults(func=run)


def find_specs_dir(explicit: str | None) -> Path:
    if explicit:
        return Path(explicit)
    here = Path("specs")
    if here.is_dir():
        return here
    from iswhm_dsl.bundled import SPECS

    return SPECS


def declares_model(path: Path) -> bool:
    """True for a spec whose document has a top-level ``model:``; module libraries, cost files and
    scenarios have none and are checked through the specs that use them. Unparseable files count as
    model specs so that their errors are reported."""
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.grammar import lark_spec, yaml_spec
    from iswhm_dsl.io import read_text

    front = lark_spec if path.suffix == ".iswhm" else yaml_spec
    try:
        doc = front.parse_doc(read_text(path), str(path))
    except IswhmError:
        return True
    return "model" in doc


def model_specs(root: Path) -> list[Path]:
    """Top-level model specs under ``root``, in sorted path order."""
    return [p for p in sorted(root.rglob("*")) if p.suffix in SPEC_SUFFIXES and declares_model(p)
            and p.parent.name != "scenarios"]


def summary(model) -> str:
    from collections import Counter

    kinds = Counter(v.kind.value if v.kind else "-" for v in model.variables)
    parts = ", ".join(f"{n} {k}" for k, n in sorted(kinds.items()))
    return f"{len(model.variables)} variables ({parts}), {len(model.instances)} module instances"


def run(args: argparse.Namespace) -> int:
    if not getattr(args, "json", False):
        return _run(args, {})
    import contextlib
    import io
    import json
    import sys

    doc: dict = {"format": "iswhm-demo/1", "specs": [], "scenarios": []}
    with contextlib.redirect_stdout(io.StringIO()):      # the human text is not part of the JSON
        status = _run(args, doc)
    doc["exit_status"] = status
    sys.stdout.write(json.dumps(doc, indent=1, sort_keys=True, ensure_ascii=False) + "\n")
    return status


def _run(args: argparse.Namespace, doc: dict) -> int:
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.loader import load

    root = find_specs_dir(args.specs)
    failures = 0
    for path in model_specs(root):
        try:
            model = load(path)
        except IswhmError as exc:
            failures += 1
            print(exc.format())
            doc.setdefault("specs", []).append({"path": str(path), "ok": False, "error": exc.format()})
            continue
        for w in model.warnings:
            print(w.format())
        print(f"ok  {path}: {model.name}: {summary(model)}")
        doc.setdefault("specs", []).append({"path": str(path), "ok": True, "model": model.name,
                                            "variables": len(model)})
    if not args.no_scenarios and (root / "scenarios").is_dir():
        failures += run_scenarios(root / "scenarios", args.target, doc.setdefault("scenarios", []))
    if not args.no_scenarios:
        from iswhm_dsl.commands.testcases import run_example_cases

        failed_cases = run_example_cases(root)
        doc["cases_passed"] = not failed_cases
        failures += failed_cases
    return 1 if failures else 0


def scorecard_rows(outcomes) -> list[list[str]]:
    rows = [["scenario", "expected", "diagnosed", "latency", "false alarms", "result"]]
    for o in outcomes:
        latency = f"{o.latency_ms:g} ms" if o.latency_ms is not None else "-"
        alarms = ", ".join(f"{n}@{t:g}" for n, t, _ in o.false_alarms) or "0"
        rows.append([o.scenario, o.culprit or "none", ", ".join(o.diagnosed) or "none", latency, alarms,
                     "PASS" if o.passed else "FAIL"])
    return rows


def run_scenarios(directory: Path, target: str, collect: list | None = None) -> int:
    """Run every scenario spec of ``directory``; print the scorecard; return the number failed."""
    import time

    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.nxt_sim.rover.scenario import load_scenario, prepare, run_scenario, scenario_files

    outcomes, failed, scenarios = [], 0, []
    for path in scenario_files(directory):
        try:
            scenarios.append(load_scenario(path))
            prepare(scenarios[-1], target)  # model, circuit and certificate floor, once per process
        except IswhmError as exc:
            failed += 1
            print(exc.format())
    t0, c0 = time.perf_counter(), time.process_time()
    for scenario in scenarios:
        outcomes.append(run_scenario(scenario, target=target))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if collect is not None:
        collect.extend({"scenario": o.scenario, "expected": o.culprit, "diagnosed": list(o.diagnosed),
                        "latency_ms": o.latency_ms, "false_alarms": [[n, t] for n, t, _ in o.false_alarms],
                        "passed": bool(o.passed)} for o in outcomes)
    rows = scorecard_rows(outcomes)
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    print()
    for k, r in enumerate(rows):
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
        if k == 0:
            print("  ".join("-" * w for w in widths))
    failed += sum(not o.passed for o in outcomes)
    simulated = sum(o.sim_ms for o in outcomes) / 1000
    engine = outcomes[0].engine if outcomes else target
    passed = len(outcomes) - sum(not o.passed for o in outcomes)
    speed = f"{simulated / wall:.0f}x" if wall > 0 else "-"
    cpu_speed = f"{simulated / cpu:.0f}x" if cpu > 0 else "-"
    print(f"\n{passed}/{len(outcomes)} scenarios passed; {simulated:.0f} s simulated in {wall:.1f} s wall "
          f"({speed} real time), {cpu:.1f} s CPU ({cpu_speed}); {engine}")
    return failed
