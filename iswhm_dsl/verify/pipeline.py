"""The verification pipeline: an ordered list of named checks run on a shared context.

Each check is a :class:`~iswhm_dsl.verify.check_base.Check` with a ``name``, the documented
:class:`~iswhm_dsl.verify.findings.Rule` set it enforces, and ``run(ctx) -> list[Finding]``. The
pipeline runs the checks in order, skips those whose prerequisites are missing (an invalid model, an
unusable circuit, an option not given) and collects a :class:`CheckResult` per check. Verdict: failed
when any finding is an error (or, with ``strict``, a warning), or when a check that had to run could not.

:data:`CHECKS` lists the verifier's checks in order. A check may add its own command-line options
(:meth:`Check.add_arguments` / :meth:`Check.options_from_args`, stored in ``VerifyOptions.extra``) and
decides with :meth:`Check.enabled` whether it runs (the fixed-point ``bounds`` check, ISW6xx, only when
asked for). A later layer adds its own checks with :meth:`Pipeline.add` (``iswhm verify --tables``
adds the release's tables check, ISW7xx).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable, Iterable

from iswhm_dsl.model import Model
from iswhm_dsl.verify.check_base import Check, SkipCheck
from iswhm_dsl.verify.checks.bounds import BoundsCheck
from iswhm_dsl.verify.checks.diagnosability import DiagnosabilityCheck
from iswhm_dsl.verify.checks.equivalence import EquivalenceCheck
from iswhm_dsl.verify.checks.kinds import KindsCheck
from iswhm_dsl.verify.checks.model import ModelCheck
from iswhm_dsl.verify.checks.structure import StructureCheck
from iswhm_dsl.verify.context import VerifyContext, VerifyOptions
from iswhm_dsl.verify.findings import Finding, Location, Rule, sort_key

CHECKS: tuple[type[Check], ...] = (ModelCheck, KindsCheck, StructureCheck, EquivalenceCheck, DiagnosabilityCheck,
                                   BoundsCheck)


@dataclass
class CheckResult:
    """The outcome of one check: status is passed | failed | skipped."""

    name: str
    title: str
    status: str
    findings: list[Finding]
    seconds: float
    reason: str = ""
    rules: tuple[Rule, ...] = ()
    facts: dict = field(default_factory=dict)

    def count(self, severity: str) -> int:
        return sum(1 for f in self.findings if f.severity == severity)


@dataclass
class Report:
    """Everything a reporter needs: the results in pipeline order and the verdict."""

    spec: str
    circuit: str
    results: list[CheckResult]
    strict: bool = False
    unusable_input: bool = False     # the spec (or an option) could not be used: exit status 2


    @property
    def findings(self) -> list[Finding]:
        return [f for r in self.results for f in r.findings]

    def failing(self, f: Finding) -> bool:
        return f.severity == "error" or (self.strict and f.severity == "warning")

    @property
    def passed(self) -> bool:
        return not any(self.failing(f) for f in self.findings)

    @property
    def exit_status(self) -> int:
        if self.unusable_input:
            return 2
        return 0 if self.passed else 1

    def check_failed(self, r: CheckResult) -> bool:
        """A check fails the run when one of its findings does (an error, or a warning under strict)."""
        return r.status == "failed" or any(self.failing(f) for f in r.findings)

    def strict_failures(self) -> int:
        """Warnings that fail the run only because of ``strict``."""
        return sum(1 for f in self.findings if self.strict and f.severity == "warning")

    def totals(self) -> dict:
        return {s: sum(r.count(s) for r in self.results) for s in ("error", "warning", "note")}


class Pipeline:
    """An ordered list of checks; ``run`` returns a :class:`Report`."""

    def __init__(self, checks: Iterable[Check]):
        self.checks: list[Check] = list(checks)

    def add(self, check: Check, after: str | None = None) -> None:
        """Register a check at the end, or right after the check named ``after``."""
        if after is None:
            self.checks.append(check)
            return
        for i, c in enumerate(self.checks):
            if c.name == after:
                self.checks.insert(i + 1, check)
                return
        raise KeyError(f"no check named {after!r}")

    def names(self) -> list[str]:
        return [c.name for c in self.checks]

    def run(self, ctx: VerifyContext, progress: Callable[[str], None] | None = None,
            reuse: dict | None = None) -> Report:
        """Run the checks; ``reuse`` maps a check name to the :class:`CheckResult` of the same check run in this
        process on the same model, circuit and options (see :func:`reusable_results`), taken instead of a rerun."""
        results = ctx.results
        results.clear()
        for check in self.checks:
            if not check.enabled(ctx.options):
                continue
            if reuse and check.name in reuse:
                r = reuse[check.name]
                ctx.facts[check.name] = dict(r.facts)
                results.append(CheckResult(r.name, r.title, r.status, list(r.findings), r.seconds, r.reason,
                                           r.rules, ctx.facts[check.name]))
                continue
            t0 = time.perf_counter()
            reason = ""
            findings: list[Finding] = []
            if check.needs_valid_model and not ctx.model_valid:
                reason = "the model breaks its invariants (see the model check)"
            elif check.needs_circuit and ctx.circuit() is None:
                reason = "no usable circuit (see the structure check)"
            else:
                if progress:
                    progress(check.name)
                try:
                    findings = list(check.run(ctx))
                except SkipCheck as exc:
                    reason = str(exc)
            findings = [_with_variable_span(f, ctx.model) for f in findings]
            findings.sort(key=sort_key)
            status = "skipped" if reason else ("failed" if any(f.severity == "error" for f in findings)
                                               else "passed")
            results.append(CheckResult(check.name, check.title, status, findings,
                                       time.perf_counter() - t0, reason, check.rules,
                                       ctx.facts.get(check.name, {})))
        return Report(ctx.spec_path or (ctx.model.name if ctx.model else "?"), ctx.circuit_source, list(results),
                      ctx.options.strict)


# Checks whose result is a function of the model, the circuit compiled from it and these VerifyOptions fields
# only (none of them reads ``extra`` or ``strict``; diagnosability reads the equivalence facts, which travel
# with them). The bounds and tables checks read ``extra`` and are never reused.
REUSABLE_CHECKS = ("model", "kinds", "structure", "equivalence", "diagnosability")
REUSE_OPTIONS = ("circuit_path", "max_joint", "trials", "seed", "max_observable_joint")


def reusable_results(prior: VerifyContext | None, model: Model, spec_path: str | None,
                     options: VerifyOptions) -> dict:
    """{check name: CheckResult} a pipeline run on ``model`` with ``options`` can take from ``prior``, the
    context of a run in this process: only when it ran on the same Model object and spec path, compiled its
    circuit from that model (no --circuit file, no circuit given), had no load diagnostics, and every option
    in :data:`REUSE_OPTIONS` is equal; otherwise {} and every check runs again."""
    if prior is None or prior.model is not model or model is None or prior.spec_path != spec_path:
        return {}
    if prior.load_diagnostics or prior.compiled_circuit() is None or options.circuit_path:
        return {}
    if any(getattr(prior.options, k) != getattr(options, k) for k in REUSE_OPTIONS):
        return {}
    return {r.name: r for r in prior.results if r.name in REUSABLE_CHECKS}


def _with_variable_span(f: Finding, model: Model | None) -> Finding:
    """A finding about a variable (or one of its CPT rows) without a span points at its declaration."""
    loc = f.location
    if loc.span is not None or loc.variable is None or model is None or loc.variable not in model:
        return f
    var = model[loc.variable]
    span = var.row_span(loc.row) if loc.row is not None else var.span
    if span is None:
        return f
    return replace(f, location=replace(loc, span=span))


def unusable_input_report(spec: str, exc, strict: bool = False) -> Report:
    """The report of a run whose input could not be used (unreadable, unparsable or unelaborated spec,
    a missing circuit file, ...): one failed ``load`` check whose findings are the error's diagnostics,
    with their locations, and exit status 2 - so CI still gets its JUnit / SARIF / JSON files."""
    from iswhm_dsl.errors import CODES, Span

    findings, rules = [], {}
    for d in exc.diagnostics:
        span = d.span if d.span is not None else Span(spec)
        findings.append(Finding(d.code, d.severity if d.severity in ("error", "warning", "note") else "error",
                                "load", d.message, Location(span=span), d.hint))
        rules.setdefault(d.code, Rule(d.code, "error", CODES.get(d.code, "unusable input"),
                                      f"{CODES.get(d.code, 'unusable input')} (an input error)"))
    if not findings:
        findings.append(Finding("E010", "error", "load", str(exc) or "unusable input", Location(span=Span(spec))))
        rules["E010"] = Rule("E010", "error", CODES["E010"], CODES["E010"])
    result = CheckResult("load", "Read, parse and elaborate the spec", "failed", findings, 0.0,
                         rules=tuple(rules.values()))
    return Report(spec, "<none: the spec could not be used>", [result], strict, unusable_input=True)


def default_pipeline() -> Pipeline:
    """The verifier's checks (:data:`CHECKS`) in order."""
    return Pipeline(cls() for cls in CHECKS)


MODEL_INVARIANT_CODES = frozenset({f"E2{k:02d}" for k in range(11)} | {"W211"})


def load_spec(path: str) -> tuple[Model | None, list]:
    """Load a spec for verification: (model, []) or, when the loader refuses the model only because it
    breaks Model invariants (E200-E210), (None, those diagnostics) so they become ISW1xx findings.
    Anything else (unreadable file, syntax, unknown names) raises: that input is unusable (exit 2).
    """
    from iswhm_dsl.errors import SpecError
    from iswhm_dsl.loader import load

    try:
        return load(path, check=False), []
    except SpecError as exc:
        if exc.diagnostics and all(d.code in MODEL_INVARIANT_CODES for d in exc.diagnostics):
            return None, list(exc.diagnostics)
        raise


def verify(model: Model, options: VerifyOptions | None = None, spec_path: str | None = None,
           circuit=None) -> Report:
    """Run the default pipeline on a model (and a given in-memory circuit, if any)."""
    ctx = VerifyContext(model, options, spec_path, circuit)
    return default_pipeline().run(ctx)


__all__ = ["CHECKS", "REUSABLE_CHECKS", "REUSE_OPTIONS", "CheckResult", "Pipeline", "Report", "default_pipeline",
           "load_spec", "reusable_results", "unusable_input_report", "verify"]
