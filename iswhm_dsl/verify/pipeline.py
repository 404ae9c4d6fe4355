"""The verification pipeline: an ordered list of named checks run on a shared context.

Each check is a :class:`Check` with a ``name``, the documented :class:`~iswhm_dsl.verify.findings.Rule`
set it enforces, and ``run(ctx) -> list[Finding]``. The pipeline runs the checks in order, skips those
whose prerequisites are missing (an invalid model, an unusable circuit, an option not given) and
collects a :class:`CheckResult` per check. Verdict: failed when any finding is an error (or, with
``strict``, a warning), or when a check that had to run could not.

Extension point: a later check (fixed-point bounds ``ISW6xx``, tables ``ISW7xx``) is a module with a
``Check`` subclass listed in :data:`OPTIONAL_CHECKS`; it is picked up when the module exists, may add
its own command-line options (:meth:`Check.add_arguments` / :meth:`Check.options_from_args`, stored in
``VerifyOptions.extra``) and decides with :meth:`Check.enabled` whether it runs.
"""
from __future__ import annotations

import argparse
import importlib
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

from iswhm_dsl.errors import CircuitError, IswhmError, Span
from iswhm_dsl.model import Model
from iswhm_dsl.verify.findings import Finding, Location, Rule, sort_key

# Checks that live in modules written later; "module:Class". Missing modules are skipped.
OPTIONAL_CHECKS: tuple[str, ...] = (
    "iswhm_dsl.verify.checks.bounds:BoundsCheck",
    "iswhm_dsl.verify.checks.tables:TablesCheck",
)

CORE_CHECKS: tuple[str, ...] = (
    "iswhm_dsl.verify.checks.model:ModelCheck",
    "iswhm_dsl.verify.checks.kinds:KindsCheck",
    "iswhm_dsl.verify.checks.structure:StructureCheck",
    "iswhm_dsl.verify.checks.equivalence:EquivalenceCheck",
    "iswhm_dsl.verify.checks.diagnosability:DiagnosabilityCheck",
)


@dataclass
class VerifyOptions:
    """Options every check can read. ``extra`` holds options of plug-in checks (e.g. ``bits``)."""

    circuit_path: str | None = None
    strict: bool = False
    max_joint: int = 2 ** 16          # sympy path up to this many joint instantiations
    trials: int = 8                   # Schwartz-Zippel trials
    seed: int = 0
    max_observable_joint: int = 4096  # diagnosability: enumerate observables up to this many assignments
    extra: dict = field(default_factory=dict)


class SkipCheck(Exception):
    """Raised by a check that cannot run on this input; the message says why."""


class VerifyContext:
    """What checks share: the model, the circuit (loaded or compiled once, lazily), options, facts."""

    def __init__(self, model: Model | None, options: VerifyOptions | None = None, spec_path: str | None = None,
                 circuit=None, load_diagnostics: list | None = None):
        self.model = model                     # None when the loader refused the model (see load_spec)
        self.load_diagnostics = list(load_diagnostics or [])
        self.options = options or VerifyOptions()
        self.spec_path = spec_path or (model.source if model is not None else None)
        self.facts: dict[str, dict] = {}      # check name -> facts for machine reports (method, bounds...)
        self._given = circuit             # an in-memory circuit (tests, API); still validated
        self._circuit = None
        self._circuit_done = False
        self._circuit_findings: list[Finding] = []
        self._valid: bool | None = None
        self._text: str | None = None
        self._node_line = None

    # ---- model ---------------------------------------------------------------------------------
    @property
    def model_valid(self) -> bool:
        """True when the model satisfies every Model invariant (checks on the graph can run)."""
        if self._valid is None:
            self._valid = self.model is not None and not any(d.severity == "error" for d in self.model.problems())
        return self._valid

    # ---- circuit -------------------------------------------------------------------------------
    @property
    def circuit_source(self) -> str:
        if self._given is not None:
            return "<in memory>"
        return self.options.circuit_path or "<compiled from the spec, round-tripped through JSON>"

    def circuit(self):
        """The circuit to verify, or None when it is unusable (see :meth:`circuit_findings`).

        With ``--circuit FILE`` it is read from disk (``serialize.from_json``); otherwise the model is
        compiled and the result round-tripped through JSON, so what is checked is what is shipped.
        """
        if not self._circuit_done:
            self._circuit_done = True
            self._circuit = self._load_circuit()
        return self._circuit

    def circuit_findings(self) -> list[Finding]:
        """Findings that made the circuit unusable (unreadable file, broken invariants, other model)."""
        self.circuit()
        return list(self._circuit_findings)

    def _fail(self, code: str, message: str, span: Span | None = None, hint: str = "", node: int | None = None,
              variable: str | None = None):
        if span is None and node is not None:
            span = self.node_span(node)
        loc = Location(span=span, file=self.options.circuit_path, node=node, variable=variable)
        self._circuit_findings.append(Finding(code, "error", "structure", message, loc, hint))
        return None

    def _load_circuit(self):
        if self._given is not None:
            return self._validate(self._given)
        from iswhm_dsl.ac import serialize

        path = self.options.circuit_path
        text = None
        try:
            if path:
                from iswhm_dsl.io import read_text

                text = read_text(path)      # missing/unreadable file: usage error, exit 2 (not caught)
            else:
                text = serialize.to_json(_compile(self.model))
                path = "<compiled>"
            circuit = serialize.from_json(text, path)
        except (OverflowError, ValueError, TypeError, KeyError, IndexError, RecursionError) as exc:
            # the reader (or compiler) should have raised CircuitError; report, never a traceback
            what = "circuit file could not be read" if self.options.circuit_path else "spec could not be compiled"
            return self._fail("ISW400", f"the {what}: {type(exc).__name__}: {exc}",
                              hint="regenerate it with `iswhm compile`")
        except IswhmError as exc:
            if exc.code == "E001" and self.options.circuit_path:
                raise
            d = exc.diagnostics[0] if exc.diagnostics else None
            message = d.message if d else str(exc)
            what = "could not be compiled" if not self.options.circuit_path else "is not a usable circuit file"
            node = _json_node(message)
            span = d.span if d else None
            if node is not None and self.node_span(node, text if path else None) is not None:
                span = self.node_span(node, text)
            variable = None
            if "no indicator node for " in message:
                named = message.split("no indicator node for ", 1)[1].rsplit("=", 1)[0]
                variable = named if self.model is not None and named in self.model else None
            return self._fail(READ_CODES.get(exc.code, "ISW400"), f"the circuit {what}: [{exc.code}] {message}",
                              span, d.hint if d else "", node=node, variable=variable)
        self._text = text if self.options.circuit_path else None
        return self._validate(circuit)

    def node_span(self, node: int, text: str | None = None) -> Span | None:
        """File, line and column of node ``node`` in the circuit file (one node per line in iswhm-ac/1)."""
        text = text if text is not None else self._text
        if text is None or not self.options.circuit_path:
            return None
        if self._node_line is None or self._node_line[0] is not text:
            lines = text.split("\n")
            start = next((k for k, line in enumerate(lines) if line.strip().startswith('"nodes": [')), None)
            self._node_line = (text, start, len(lines))
        _, start, count = self._node_line
        if start is None or not (0 <= start + 1 + node < count):
            return None
        return Span(self.options.circuit_path, start + 2 + node, 3)

    def _validate(self, circuit):
        try:
            problems = circuit.problems()
        except (OverflowError, ValueError, TypeError) as exc:
            problems = [f"the circuit's arrays cannot be checked: {type(exc).__name__}: {exc}"]
        if problems:
            for msg in problems[:10]:
                node = _node_of(msg)
                ind = "indicator" in msg and ("no indicator node" in msg or "second indicator" in msg)
                self._fail("ISW404" if ind else "ISW401", f"the circuit breaks its invariants: {msg}",
                           node=node, hint="regenerate it with `iswhm compile`")
            return None
        m = self.model
        names = tuple(v.name for v in m.variables)
        states = tuple(tuple(v.states) for v in m.variables)
        if circuit.var_names != names or circuit.var_states != states:
            diff = _first_difference(circuit.var_names, circuit.var_states, names, states)
            return self._fail("ISW403", f"the circuit was compiled from a different model: {diff}",
                              hint="recompile the circuit from this spec")
        return circuit


def _compile(model: Model):
    """The compiler's circuit for a model (through the public API when it exists)."""
    try:
        from iswhm_dsl.infer.query import compile_model
    except ModuleNotFoundError as exc:
        if exc.name != "iswhm_dsl.infer.query":
            raise
        from iswhm_dsl.ac.compiler import compile_circuit

        return compile_circuit(model)
    return compile_model(model).circuit


# serialize.from_json error codes -> verifier codes
READ_CODES = {"E406": "ISW401", "E408": "ISW404", "E409": "ISW401"}


def _json_node(message: str) -> int | None:
    """Node index named as ``$.nodes[i]`` in a from_json message."""
    key = "$.nodes["
    at = message.find(key)
    if at < 0:
        return None
    digits = message[at + len(key):].split("]", 1)[0]
    return int(digits) if digits.isdigit() else None


def _node_of(message: str) -> int | None:
    if message.startswith("node "):
        head = message[5:].split(":", 1)[0]
        if head.isdigit():
            return int(head)
    return None


def _first_difference(cn, cs, mn, ms) -> str:
    for i in range(max(len(cn), len(mn))):
        a = cn[i] if i < len(cn) else None
        b = mn[i] if i < len(mn) else None
        if a != b:
            return f"variable {i} is {a!r} in the circuit but {b!r} in the model"
        if cs[i] != ms[i]:
            return f"variable {a!r} has states {list(cs[i])} in the circuit but {list(ms[i])} in the model"
    return "variables differ"


class Check:
    """Base class of a named check. Subclasses set ``name``, ``title``, ``rules`` and ``run``."""

    name: str = ""
    title: str = ""
    rules: tuple[Rule, ...] = ()
    needs_valid_model: bool = True     # skip when the model breaks its invariants
    needs_circuit: bool = False        # skip when the circuit is unusable

    def enabled(self, options: VerifyOptions) -> bool:
        """Whether the check runs with these options (plug-ins run only when asked for)."""
        return True

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add the check's own command-line options (plug-in checks override)."""

    @classmethod
    def options_from_args(cls, args: argparse.Namespace) -> dict:
        """Values for ``VerifyOptions.extra`` taken from parsed arguments."""
        return {}

    def rule(self, code: str) -> Rule:
        for r in self.rules:
            if r.code == code:
                return r
        raise KeyError(f"{self.name}: no rule {code}")

    def finding(self, code: str, message: str, location: Location | None = None, hint: str = "",
                severity: str | None = None) -> Finding:
        rule = self.rule(code)
        return Finding(code, severity or rule.severity, self.name, message, location or Location(),
                       hint or "")

    def run(self, ctx: VerifyContext) -> list[Finding]:  # pragma: no cover - abstract
        raise NotImplementedError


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
        return 0 if self.passed else 1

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

    def run(self, ctx: VerifyContext, progress: Callable[[str], None] | None = None) -> Report:
        results = []
        for check in self.checks:
            if not check.enabled(ctx.options):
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
            findings.sort(key=sort_key)
            status = "skipped" if reason else ("failed" if any(f.severity == "error" for f in findings)
                                               else "passed")
            results.append(CheckResult(check.name, check.title, status, findings,
                                       time.perf_counter() - t0, reason, check.rules,
                                       ctx.facts.get(check.name, {})))
        return Report(ctx.spec_path or (ctx.model.name if ctx.model else "?"), ctx.circuit_source, results,
                      ctx.options.strict)


PLUGIN_ERRORS: dict[str, str] = {}     # optional check -> why it could not be loaded (shown by the CLI)


def _load(spec: str) -> type[Check] | None:
    modname, _, cls = spec.partition(":")
    try:
        module = importlib.import_module(modname)
        return getattr(module, cls)
    except ModuleNotFoundError as exc:
        if exc.name == modname:
            return None                          # not written yet
        if spec in CORE_CHECKS:
            raise
        PLUGIN_ERRORS[spec] = f"{type(exc).__name__}: {exc}"
    except (ImportError, AttributeError) as exc:
        if spec in CORE_CHECKS:
            raise
        PLUGIN_ERRORS[spec] = f"{type(exc).__name__}: {exc}"
    return None


def check_classes() -> list[type[Check]]:
    """Core checks in order, then the optional plug-ins whose modules exist."""
    out = []
    for spec in CORE_CHECKS + OPTIONAL_CHECKS:
        cls = _load(spec)
        if cls is not None:
            out.append(cls)
    return out


def default_pipeline() -> Pipeline:
    return Pipeline(cls() for cls in check_classes())


def all_rules() -> list[tuple[str, Rule]]:
    """(check name, rule) for every rule of every available check, in code order."""
    out = [(cls.name, r) for cls in check_classes() for r in cls.rules]
    return sorted(out, key=lambda t: t[1].code)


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


__all__ = ["Check", "CheckResult", "CircuitError", "Pipeline", "Report", "SkipCheck", "VerifyContext",
           "VerifyOptions", "all_rules", "check_classes", "default_pipeline", "verify"]
