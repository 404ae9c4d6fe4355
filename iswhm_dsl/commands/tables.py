"""``iswhm tables SPEC --target T -o DIR``: certified runtime tables, portable C evaluator, telemetry, certificate.

Compiles the spec, runs the verifier (model, kinds, structure, equivalence, diagnosability, and the
fixed-point bounds of the target), refuses to write anything when verification fails (exit 1), and
otherwise writes every file into DIR all or nothing. See docs/tables.md.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from fractions import Fraction

from iswhm_dsl.numbers import unit_fraction_arg

DEFAULT_EPS = Fraction(1, 10_000)
DEFAULT_SEARCH = 256


def _int_in(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if not (lo <= value <= hi):
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}: {text}")
        return value
    return parse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tables", help="generate certified runtime tables and the C evaluator",
                       description="Compile, verify and bound a spec, then write <model>_tables.c/.h, iswhm_eval.c/.h, "
                       "iswhm_telemetry.c/.h, <model>.circuit.json and <model>.cert.json; see docs/tables.md.")
    p.add_argument("spec", help="the spec (.yaml, .iswhm, .bif, ...)")
    p.add_argument("--target", required=True, metavar="T",
                   help="q15 | q31 | float32 | bfp32; q15/q31 alone take the most fractional bits that do not "
                        "overflow the circuit, qW@F names them (e.g. q31@30)")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="directory to write (all or nothing)")
    p.add_argument("--bits", type=_int_in(1, 31), metavar="N", help="fractional bits of a q format (default: the most that do not overflow, at most 15/31)")
    p.add_argument("--target-error", type=unit_fraction_arg, default=DEFAULT_EPS, metavar="EPS",
                   help="certified error required on every health posterior (q formats: sets the P(e) floor; "
                   "default 1e-4)")
    p.add_argument("--floor", type=unit_fraction_arg, metavar="P", help="q formats: certify at this P(e) floor instead")
    p.add_argument("--telemetry-bits", type=_int_in(1, 16), default=None, metavar="N",
                   help="bits per posterior in the telemetry packet (default: the spec's telemetry_bits, else 8)")
    p.add_argument("--bounds-search", type=int, default=DEFAULT_SEARCH, metavar="N",
                   help=f"evidence sets searched for the worst real error (default {DEFAULT_SEARCH}; 0 = off)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the verifier's random choices")
    p.add_argument("--derivatives", choices=("health", "all"), default="health",
                   help="whose derivatives the downward pass computes: the health variables' (posteriors; "
                   "default) or every variable's (also retracted marginals of observed sensors)")
    p.add_argument("--report", action="store_true",
                   help="also print sizes, the ARM7TDMI build (arm-none-eabi-gcc) and the cycle estimate (qemu-arm)")
    p.set_defaults(func=run)


@dataclass
class Artifacts:
    """Everything one run produces (files by name, plus what the summary prints)."""

    files: dict
    tables: object
    bounds: object
    report: object
    model: object
    layout: object
    eps: Fraction | None

    @property
    def passed(self) -> bool:
        return bool(self.report.passed) and self.bounds_ok

    @property
    def bounds_ok(self) -> bool:
        if self.eps is None:
            return True
        if self.tables.target.kind == "fixed":          # the floor was chosen for eps (bounds.analyse)
            return bool(self.bounds.achievable)
        return all(s.bound <= self.eps for s in self.bounds.slots)


def resolve_target(name: str, bits: int | None):
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.targets.base import FixedTarget, get_target

    try:
        target = get_target(name)
    except ValueError as exc:
        raise IswhmError.at("E504", f"--target: {exc}", hint="use q15, q31, float32 or bfp32") from None
    if bits is not None:
        if target.kind != "fixed":
            raise IswhmError.at("E504", f"--bits applies to q15/q31, not {target.name}")
        if not (1 <= bits < target.word_bits):
            raise IswhmError.at("E504", f"--bits {bits}: a {target.word_bits}-bit word has 1..{target.word_bits - 1} "
                                "fractional bits")
        target = FixedTarget(word_bits=target.word_bits, frac_bits=bits, base=target.base)
    return target


def health_of(model) -> list[int]:
    from iswhm_dsl.model import Kind

    return [i for i, v in enumerate(model.variables) if v.kind == Kind.HEALTH] or list(range(len(model.variables)))


def telemetry_bits_of(model, option: int | None) -> int:
    """--telemetry-bits, else the spec's ``telemetry_bits`` (checked to 1..16 by the elaborator), else 8."""
    from iswhm_dsl.codegen.telemetry import DEFAULT_BITS

    if option is not None:
        return option
    return model.telemetry_bits if model.telemetry_bits is not None else DEFAULT_BITS


def build_artifacts(model, spec_path: str, target, eps: Fraction | None = DEFAULT_EPS, floor: Fraction | None = None,
                    telemetry_bits: int = 8, bounds_search: int = DEFAULT_SEARCH, seed: int = 0,
                    derivatives: str = "health", widest_safe: bool = False) -> Artifacts:
    """Compile, verify, bound and render (nothing is written). ``widest_safe``: a q target given without
    its fractional bits (``q31``) gets the largest count whose ranges do not overflow this circuit."""
    from iswhm_dsl.ac import serialize
    from iswhm_dsl.infer.query import compile_model
    from iswhm_dsl.codegen import c_render, certificate, telemetry
    from iswhm_dsl.tables.emulate import clamps_of
    from iswhm_dsl.tables.layout import build_tables
    from iswhm_dsl.verify.analysis import bounds
    from iswhm_dsl.verify.context import VerifyContext, VerifyOptions
    from iswhm_dsl.verify.pipeline import default_pipeline

    circuit_json = serialize.to_json(compile_model(model).circuit)
    circuit = serialize.from_json(circuit_json, "<compiled>")
    health = health_of(model)
    if widest_safe and target.kind == "fixed":
        target = bounds.widest_safe_target(circuit, target, bounds.served_of(health, derivatives))
    tb = bounds.analyse(circuit, target, health, eps, floor, derivatives)
    extra = {"bits": (target.name,), "target_error": None, "floor": tb.floor, "bounds_search": bounds_search}
    options = VerifyOptions(seed=seed, extra=extra)
    report = default_pipeline().run(VerifyContext(model, options, spec_path=spec_path, circuit=circuit))
    tables = build_tables(circuit, target, model.name or "model", clamps_of(model), health,
                          tb.floor_raw if target.kind == "fixed" else 0, derivatives)
    meta = {"model": tables.model, "target": target.name,
            "spec_sha256": certificate.sha256(certificate.normalised_spec(model)),
            "circuit_sha256": certificate.sha256(circuit_json)}
    files = c_render.render_all(tables, meta)
    layout = telemetry.layout_for(tables, telemetry_bits)
    files.update(telemetry.render_c(layout, tables.model, c_render.banner("iswhm_telemetry", meta)))
    from iswhm_dsl.codegen import preprocess, preprocess_c  # the spec's evidence preprocessing, beside the tables

    pp_plan = preprocess.plan_of(model)
    if pp_plan.vars:
        files.update(preprocess_c.render(pp_plan))
    files[f"{tables.model}.circuit.json"] = circuit_json
    sizes = tables.sizes()
    cert = certificate.build(model, tables, circuit_json, files, report, tb, layout.to_dict(), eps,
                             {"ram_bytes": sizes["ram_total"], "flash_bytes": sizes["flash_total"],
                              "ram": sizes["ram"], "flash": sizes["flash"], "method": "table bytes computed from "
                              "the C types (docs/tables.md); `iswhm tables --report` measures the ARM build"})
    files[f"{tables.model}.cert.json"] = cert
    return Artifacts(files, tables, tb, report, model, layout, eps)


def summary(a: Artifacts) -> list[str]:
    t, tb = a.tables, a.bounds
    s = t.sizes()
    worst = max(x.bound for x in tb.slots)
    lines = [f"{t.model}: target {t.target.name}, {t.n_nodes} nodes, {len(t.child)} edges, {len(t.param)} parameters, "
             f"{t.n_slots} indicator slots, {len(t.health)} health outputs",
             f"  verification: {'passed' if a.report.passed else 'FAILED'} "
             f"({', '.join(r.name + ' ' + r.status for r in a.report.results)})",
             f"  certified bound on every health posterior: <= {float(worst):.3g}"
             + (f" when P(e) >= {float(tb.floor):.4g} (runtime flag: f < {tb.floor_raw} raw)"
                if t.target.kind == "fixed" else " for every evidence set"),
             f"  RAM {s['ram_total']} B (v, d, scratch, observed), flash {s['flash_total']} B (const tables)",
             f"  downward pass: derivatives of {t.derivatives} variables ({len(t.down)} of "
             f"{t.n_nodes - len(t.param) - t.n_slots} inner nodes)",
             f"  telemetry: {a.layout.n_bytes} bytes/cycle ({len(a.layout.faults)} fault slots x {a.layout.bits} bits)"]
    return lines


def run(args: argparse.Namespace) -> int:
    from iswhm_dsl.io import atomic_write_dir
    from iswhm_dsl.loader import load

    model = load(args.spec)
    target = resolve_target(args.target, args.bits)
    widest = target.kind == "fixed" and "@" not in args.target and args.bits is None
    art = build_artifacts(model, args.spec, target, args.target_error, args.floor,
                          telemetry_bits_of(model, args.telemetry_bits), args.bounds_search, args.seed,
                          args.derivatives, widest_safe=widest)
    if art.tables.target.name != target.name:
        print(f"note: {target.name} overflows this circuit; using {art.tables.target.name}, the most fractional bits "
              f"that do not (--target {target.name}@{target.frac_bits} insists)")
    for line in summary(art):
        print(line)
    if not art.report.passed:
        for f in art.report.findings:
            if art.report.failing(f):
                print(f"  {f.format()}", file=sys.stderr)
        print(f"iswhm tables: verification failed; nothing written to {args.output}", file=sys.stderr)
        return 1
    if not art.bounds_ok:
        worst = max(art.bounds.slots, key=lambda s: s.bound)
        name = model.variables[worst.var].name
        print(f"iswhm tables: the certified bound {float(worst.bound):.3g} on {name} exceeds --target-error "
              f"{float(art.eps):.3g}; nothing written (raise --target-error, or use q31@F / bfp32)", file=sys.stderr)
        return 1
    atomic_write_dir(args.output, art.files)
    print(f"  wrote {len(art.files)} files to {args.output}: {', '.join(sorted(art.files))}")
    if args.report:
        print_report(art)
    return 0


def print_report(art: Artifacts) -> None:
    from iswhm_dsl.codegen import arm_report

    t = art.tables
    s = t.sizes()
    print("report:")
    print("  table bytes: " + ", ".join(f"{k} {v}" for k, v in s["flash"].items()))
    print("  work buffer: " + ", ".join(f"{k} {v}" for k, v in s["ram"].items()))
    print(f"  telemetry: {art.layout.n_bytes} bytes per cycle")
    sampled = arm_report.observe_all_evidence(art.model, 0)
    evidences = {"observe all (sampled, seed 0)": sampled, "no evidence": [-1] * t.n_vars,
                 "observe all, unchanged since the last cycle": sampled}
    rep = arm_report.report(art.files, t.model, t.n_vars, evidences,
                            warm=("observe all, unchanged since the last cycle",))
    for line in arm_report.format_report(rep):
        print("  " + line)
