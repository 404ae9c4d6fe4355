"""What every check sees: the options of a run and the shared context (the model, and the circuit to
verify, loaded or compiled once and validated, with the findings that made it unusable)."""
from __future__ import annotations

from dataclasses import dataclass, field

from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.model import Model
from iswhm_dsl.verify.findings import Finding, Location


@dataclass
class VerifyOptions:
    """Options every check can read. ``extra`` holds the options a check adds itself (e.g. ``bits``, ``tables``)."""

    circuit_path: str | None = None
    strict: bool = False
    max_joint: int = 2 ** 16          # sympy path up to this many joint instantiations
    trials: int = 8                   # Schwartz-Zippel trials
    seed: int = 0
    max_observable_joint: int = 4096  # diagnosability: enumerate observables up to this many assignments
    extra: dict = field(default_factory=dict)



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
        self._compiled_json: str | None = None
        self._node_line = None
        self.results: list = []               # the CheckResults of the pipeline run so far (for reuse)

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

    def compiled_circuit(self):
        """(circuit JSON, circuit) when this context compiled the circuit from its model and it is usable, else
        None: what a release build of the same model in this process can reuse instead of compiling again."""
        if self._given is not None or self.options.circuit_path or self.circuit() is None:
            return None
        return (self._compiled_json, self._circuit) if self._compiled_json is not None else None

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
                self._compiled_json = text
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
    """The compiler's circuit for a model, as the public query API builds it."""
    from iswhm_dsl.infer.query import compile_model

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


