"""Where one reasoning cycle of the generated C spends its ARM7TDMI cycles: per source line, and per
function of iswhm_eval.c (kernels are inlined into their pass, so the line view is the precise one).

Same method as `iswhm tables --report` (docs/tables.md): the qemu-arm instruction trace of the cycle
harness, each executed instruction charged its ARM7TDMI class cost; here built with -g as well and
mapped back to lines with arm-none-eabi-addr2line. For tuning the renderer, not a test.

Usage: python bench/arm_profile.py [--target q31] [--sample N | --none] [--top 30] [--opt -O2] [SPEC]
"""
from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
from collections import Counter
from fractions import Fraction
from pathlib import Path

from iswhm_dsl.bundled import ROVER_SPEC
from iswhm_dsl.release.build import build_artifacts, resolve_target, telemetry_bits_of
from iswhm_dsl.loader import load
from iswhm_dsl.codegen import arm_report

_FUNC = re.compile(r"^(?:static\s+)?(?:inline\s+)?[\w ]*?\**\b(iswhm_\w+)\(", re.M)


def line_costs(elf: Path, work: Path) -> Counter:
    """ARM7TDMI cycles per "file:line" between the cycle markers."""
    pcs, start, stop = arm_report.trace_pcs(elf, work)
    insns = arm_report.disassemble(elf)
    per_pc: Counter = Counter()
    for k in range(start, stop):
        insn = insns.get(pcs[k])
        if insn is not None:
            per_pc[pcs[k]] += arm_report.classify(insn, pcs[k + 1] != pcs[k] + insn.size)[1]
    addrs = sorted(per_pc)
    where = subprocess.run(["arm-none-eabi-addr2line", "-e", str(elf), *(hex(a) for a in addrs)],
                           capture_output=True, text=True, check=True).stdout.splitlines()
    out: Counter = Counter()
    for a, w in zip(addrs, where):
        out[w.split("/")[-1].split(" ")[0]] += per_pc[a]
    return out


def by_function(lines: Counter, source: str) -> Counter:
    """Fold the iswhm_eval.c lines into the function they sit in (other files: by file)."""
    starts = [(source.count("\n", 0, m.start()) + 1, m.group(1)) for m in _FUNC.finditer(source)]
    out: Counter = Counter()
    for loc, cyc in lines.items():
        name, _, num = loc.partition(":")
        if name == "iswhm_eval.c" and num.isdigit():
            owner = [f for s, f in starts if s <= int(num)]
            out[owner[-1] if owner else "(word ops, defines)"] += cyc
        else:
            out[name] += cyc
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("spec", nargs="?", default=str(ROVER_SPEC))
    ap.add_argument("--target", default="q31")
    ap.add_argument("--sample", type=int, default=0, help="seed of the forward-sampled observe-all evidence")
    ap.add_argument("--none", action="store_true", help="no evidence instead")
    ap.add_argument("--opt", default=None, help="optimisation flag (default: the target's, arm_report.OPT_LEVEL)")
    ap.add_argument("--top", type=int, default=30)
    args = ap.parse_args()
    missing = arm_report.missing_tools()
    if missing:
        raise SystemExit(f"needs {', '.join(missing)} (Debian: gcc-arm-none-eabi qemu-user)")
    model = load(args.spec)
    eps = Fraction(1, 20) if args.target.startswith("q15") else Fraction(1, 10_000)
    art = build_artifacts(model, args.spec, resolve_target(args.target, None), eps, None,
                          telemetry_bits_of(model, None), widest_safe=True)
    t = art.tables
    evidence = [-1] * t.n_vars if args.none else arm_report.observe_all_evidence(model, args.sample)
    flags = arm_report.cflags_for(art.files)
    if args.opt:
        flags = arm_report.CFLAGS + (args.opt,)
    with tempfile.TemporaryDirectory(prefix="iswhm-profile-") as tmp:
        work = Path(tmp)
        for name, text in art.files.items():
            if name.endswith((".c", ".h")):
                (work / name).write_text(text)
        elf = arm_report.build_harness(work, t.model, t.n_vars, evidence, False, work, flags + ("-g",))
        lines = line_costs(elf, work)
    source = art.files["iswhm_eval.c"]
    text = source.splitlines()
    total = sum(lines.values())
    print(f"{t.target.name}, {'no evidence' if args.none else f'observe all (seed {args.sample})'}, "
          f"{' '.join(flags)}: {total:,} cycles")
    print("\nby function:")
    for name, cyc in by_function(lines, source).most_common():
        print(f"  {cyc:8,} {100 * cyc / total:5.1f} %  {name}")
    print(f"\ntop {args.top} lines:")
    for loc, cyc in lines.most_common(args.top):
        name, _, num = loc.partition(":")
        code = text[int(num) - 1].strip()[:88] if name == "iswhm_eval.c" and num.isdigit() else ""
        print(f"  {cyc:8,} {100 * cyc / total:5.1f} %  {loc:20s} {code}")


if __name__ == "__main__":
    main()
