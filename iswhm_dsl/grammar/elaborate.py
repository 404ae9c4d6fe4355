"""The elaborator: a spec document tree (from either front-end) -> a flat, validated Model.

It runs in named passes (the contract is /work/contracts/spec_schema.md, user docs in
docs/spec-format.md):

1. ``load imports``   — ``import:`` aliases -> the modules of other files (cycles and depth refused);
2. ``expand``         — top-level variables, module instances (params, ports, ``count``, nesting)
                        and flight rules become *pending* declarations with fully qualified names;
3. ``check names``    — every parent / port / sensor / rule reference names a declared variable;
4. ``infer states``   — sensor templates without ``states:`` take the read variable's states;
5. ``build CPTs``     — prior / keyed cpt / list cpt / function / sensor / rule -> exact rows;
6. ``normalise``      — rows within the declared tolerance are renormalised (W211);
7. ``Model.check()``  — the IR invariants (E2xx), reported with the declarations' spans.

Module expansion and imports are bounded by depth limits (and refuse cycles), never unbounded.
"""
from __future__ import annotations

import difflib
import itertools
import os
import re
from dataclasses import dataclass, field
from fractions import Fraction

from iswhm_dsl.errors import Diagnostic, Span, SpecError, warning
from iswhm_dsl.grammar import conditions as C
from iswhm_dsl.grammar.document import (DMap, DNode, DScalar, DSeq, check_keys, describe, expect_fraction,
                                        expect_map, expect_scalar, expect_seq, expect_str)
from iswhm_dsl.model import Kind, Model, Variable, normalise_rows

MAX_IMPORT_DEPTH = 16
MAX_MODULE_DEPTH = 32
MAX_COUNT = 4096
MAX_VARIABLES = 100_000
MAX_ROWS = 1 << 20
MAX_MATCH_WORK = 4_000_000  # rows x keys (keyed CPTs) or rows x comparisons (rules)

TOP_KEYS = frozenset({"iswhm", "model", "description", "tolerance", "telemetry_bits", "import", "modules",
                      "variables", "instances", "rules"})
TELEMETRY_BITS = range(1, 17)      # bits per health posterior in the telemetry packet (codegen/telemetry.py)
VAR_KEYS = frozenset({"kind", "description", "states", "parents", "prior", "cpt", "function", "sensor",
                      "instance", "clamp", "deterministic",
                      "evidence"})  # evidence mapping: iswhm_dsl/grammar/evidence.py
SOURCES = ("prior", "cpt", "function", "sensor")
MODULE_KEYS = frozenset({"description", "params", "ports", "variables", "instances", "rules"})
INSTANCE_KEYS = frozenset({"module", "description", "args", "ports", "count"})
RULE_KEYS = frozenset({"description", "if", "then", "weight"})
SENSOR_KEYS = frozenset({"reads", "health", "noise", "map", "faulty"})
RULE_STATES = ("holds", "violated")

_PLACEHOLDER = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")
_HEAD = re.compile(r"([^.\[\]]+)(?:\[(\d+)\])?\Z")


def _did_you_mean(word: str, options) -> str:
    close = difflib.get_close_matches(word, sorted(set(options)), n=1)
    return f"did you mean {close[0]!r}?" if close else ""


def _name_text(node: DNode, what: str) -> str:
    text = expect_str(node, what).strip()
    if not text:
        raise SpecError.at("E102", f"{what} must not be empty", node.span)
    return text


MAX_NUMBER_CHARS = 400
MAX_EXPONENT = 1000
_EXPONENT = re.compile(r"[eE]([+-]?\d+)")


def expect_number(node: DNode, what: str) -> Fraction:
    """An exact number, refusing texts whose exact value would be astronomically large to build
    (``1e-999999999`` would make :class:`Fraction` compute a billion-digit power of ten)."""
    if isinstance(node, DScalar) and not node.quoted:
        text = node.text.strip()
        exp = _EXPONENT.search(text)
        if len(text) > MAX_NUMBER_CHARS or exp and abs(int(exp.group(1))) > MAX_EXPONENT:
            raise SpecError.at("E107", f"{what} {text[:40]!r}{'...' if len(text) > 40 else ''} is not a usable "
                               f"number (more than {MAX_NUMBER_CHARS} characters or an exponent beyond "
                               f"±{MAX_EXPONENT})", node.span)
    return expect_fraction(node, what)


def declared_telemetry_bits(doc: DMap) -> int | None:
    """The spec's ``telemetry_bits`` (an integer in 1..16), or None when it declares none."""
    if "telemetry_bits" not in doc:
        return None
    node = doc.items["telemetry_bits"]
    value = expect_number(node, "telemetry_bits")
    if value.denominator != 1 or value not in TELEMETRY_BITS:
        raise SpecError.at("E102", f"telemetry_bits must be an integer in 1..16, found {value}", node.span,
                           "the bits per health posterior in the telemetry packet; 8 is the default")
    return int(value)


def _section(node: DNode, what: str) -> DMap:
    """A mapping-valued section; an empty value (``modules:`` with nothing after it) is empty."""
    if isinstance(node, DScalar) and node.is_null:
        return DMap({}, node.span, {})
    return expect_map(node, what)


def _bool(node: DNode, what: str) -> bool:
    text = expect_scalar(node, what).text.strip().lower()
    if text in ("true", "yes", "on"):
        return True
    if text in ("false", "no", "off"):
        return False
    raise SpecError.at("E102", f"{what} must be true or false, found {text!r}", node.span)


# ---- scopes ------------------------------------------------------------------------------------
@dataclass
class FileScope:
    """One spec file's reusable parts: its modules and the files it imports (by alias)."""

    path: str
    modules: dict[str, DMap] = field(default_factory=dict)
    imports: dict[str, "FileScope"] = field(default_factory=dict)


@dataclass
class Ref:
    """A reference to a variable, resolved to its flat name; checked once every name is known."""

    name: str
    text: str
    span: Span | None
    code: str
    what: str


@dataclass
class Scope:
    """Where a body (top level or one module instance) is expanded, and how its names resolve."""

    prefix: str
    instance: str | None
    file: FileScope
    module: str | None = None
    ports: dict[str, str] = field(default_factory=dict)
    locals: set[str] = field(default_factory=set)
    rules: set[str] = field(default_factory=set)
    subs: dict[str, int | None] = field(default_factory=dict)

    def resolve(self, text: str, span: Span | None, code: str, what: str) -> Ref:
        if self.module is None:
            return Ref(text, text, span, code, what)
        code = "E171" if code == "E171" else "E154"  # inside modules: unknown names are E154, in rules E171
        if text in self.ports:
            return Ref(self.ports[text], text, span, code, what)
        if text in self.locals:
            return Ref(self.prefix + text, text, span, code, what)
        if text.startswith("rule.") and text[5:] in self.rules:
            return Ref(self.prefix + text, text, span, code, what)
        head, dot, _rest = text.partition(".")
        m = _HEAD.match(head)
        if dot and m and m.group(1) in self.subs:
            count = self.subs[m.group(1)]
            index = m.group(2)
            if count is None and index is None or count is not None and index is not None and int(index) < count:
                return Ref(self.prefix + text, text, span, code, what)
            need = "no index" if count is None else f"an index below {count}, e.g. {m.group(1)}[0].x"
            raise SpecError.at(code, f"{what} {text!r}: instance {m.group(1)!r} takes {need}", span)
        options = list(self.ports) + list(self.locals) + list(self.subs)
        hint = _did_you_mean(text, options) or (
            "inside a module, name a port, a local variable or sub.x of a nested instance")
        raise SpecError.at(code, f"unknown name: {what} {text!r}, which is not a port, local variable or "
                           f"nested instance of module {self.module!r} (instance {self.instance!r})", span, hint)


# ---- pending declarations --------------------------------------------------------------------
@dataclass
class PendingVar:
    name: str
    span: Span
    node: DMap
    scope: Scope
    kind: Kind | None
    states: list[str] | None
    parents: list[Ref]
    source: str
    instance: str | None
    description: str = ""
    clamp: str | None = None
    deterministic: bool = False
    sensor: dict | None = None


@dataclass
class PendingRule:
    name: str
    span: Span
    scope: Scope
    cond_if: C.Cond | None
    cond_then: C.Cond
    refs: list[Ref]
    weight: Fraction
    description: str = ""
    # (span, quoted) of the if/then scalars, for errors at a column inside a condition
    places: tuple[tuple[Span | None, bool], tuple[Span | None, bool]] = ((None, False), (None, False))


Pending = PendingVar | PendingRule


# ---- the elaborator ---------------------------------------------------------------------------
class Elaborator:
    """Holds the state of one elaboration (loaded files, pending declarations, warnings)."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.root_dir = os.path.dirname(os.path.abspath(path)) if path else os.getcwd()
        self.files: dict[str, FileScope] = {}
        self.pending: list[Pending] = []
        self.warnings: list[Diagnostic] = []
        self._port_refs: list[Ref] = []
        self._sizes: dict[int, int] = {}

    # -- pass 1: imports ------------------------------------------------------------------------
    def load_file(self, doc: DMap, path: str, chain: tuple[str, ...]) -> FileScope:
        check_keys(doc, TOP_KEYS, "the spec")
        scope = FileScope(path)
        modules = doc.get("modules")
        if modules is not None:
            for name, body in _section(modules, "'modules'").items.items():
                body = _section(body, f"module {name!r}")
                check_keys(body, MODULE_KEYS, f"module {name!r}")
                scope.modules[name] = body
        if len(chain) > 1:
            for section in ("variables", "instances", "rules"):
                if section in doc:
                    self.warnings.append(warning(
                        "W164", f"the '{section}' of imported file {self._show(os.path.realpath(path))} are "
                        "ignored; only its modules are imported", doc.key_span(section),
                        "instantiate them from the importing file"))
        imports = doc.get("import")
        if imports is None:
            return scope
        base = os.path.dirname(os.path.abspath(path)) if path else os.getcwd()
        for alias, target_node in _section(imports, "'import'").items.items():
            if "." in alias or not alias.strip():
                raise SpecError.at("E102", f"import alias {alias!r} must be a plain name without dots",
                                   imports.key_span(alias) if isinstance(imports, DMap) else None)
            rel = _name_text(target_node, f"import {alias!r}")
            target = os.path.normpath(os.path.join(base, rel))
            real = os.path.realpath(target)
            if real in chain:
                loop = [self._show(p) for p in chain[chain.index(real):]] + [self._show(real)]
                raise SpecError.at("E156", "import cycle: " + " -> ".join(loop), target_node.span,
                                   "a file may not (indirectly) import itself")
            if len(chain) >= MAX_IMPORT_DEPTH:
                raise SpecError.at("E157", f"imports nest deeper than {MAX_IMPORT_DEPTH} files: "
                                   + " -> ".join(self._show(p) for p in chain + (real,)), target_node.span)
            if real in self.files:
                scope.imports[alias] = self.files[real]
                continue
            if not os.path.isfile(target):
                raise SpecError.at("E155", f"imported file {rel!r} not found (looked for {target})",
                                   target_node.span, "import paths are relative to the importing file")
            subdoc = _parse_file_doc(target, target_node.span)
            child = self.load_file(subdoc, target, chain + (real,))
            self.files[real] = child
            scope.imports[alias] = child
        return scope

    def _show(self, real: str) -> str:
        try:
            return os.path.relpath(real, self.root_dir)
        except ValueError:
            return real

    # -- pass 2: expansion ----------------------------------------------------------------------
    def expand_body(self, body: DMap, scope: Scope, chain: tuple[str, ...]) -> None:
        """Declare a body's variables, instances and rules, in the order its sections appear."""
        for section, node in body.items.items():
            if section == "variables":
                for name, child in _section(node, "'variables'").items.items():
                    self.declare_var(name, child, node.key_span(name), scope)
            elif section == "instances":
                for name, child in _section(node, "'instances'").items.items():
                    self.expand_instance(name, child, node.key_span(name), scope, chain)
            elif section == "rules":
                for name, child in _section(node, "'rules'").items.items():
                    self.declare_rule(name, child, node.key_span(name), scope)

    def _add(self, item: Pending) -> None:
        self.pending.append(item)
        if len(self.pending) > MAX_VARIABLES:
            raise SpecError.at("E163", f"module expansion makes more than {MAX_VARIABLES} variables",
                               item.span, "reduce 'count' or the nesting of instances")

    def declare_var(self, name: str, node: DNode, key_span: Span, scope: Scope) -> None:
        what = f"variable {name!r}"
        node = expect_map(node, what)
        check_keys(node, VAR_KEYS, what)
        full = scope.prefix + name
        kind = None
        if "kind" in node:
            text = expect_str(node.items["kind"], f"kind of {name!r}")
            try:
                kind = Kind.parse(text)
            except KeyError:
                raise SpecError.at("E106", f"unknown kind {text!r} for {name!r}", node.items["kind"].span,
                                   _did_you_mean(text.upper(), [k.value for k in Kind])
                                   or "kinds: " + ", ".join(k.value for k in Kind)) from None
        states = None
        if "states" in node:
            states = []
            for item in expect_seq(node.items["states"], f"states of {name!r}"):
                state = _name_text(item, f"a state of {name!r}")
                if state in states:
                    raise SpecError.at("E201", f"variable {full!r} lists state {state!r} twice", item.span)
                states.append(state)
        given = [k for k in SOURCES if k in node]
        if len(given) != 1:
            span = node.key_span(given[1]) if len(given) > 1 else key_span
            msg = (f"{what} gives both {given[0]!r} and {given[1]!r}" if len(given) > 1
                   else f"{what} needs one of prior, cpt, function or sensor")
            raise SpecError.at("E160", msg, span, "give exactly one of prior / cpt / function / sensor")
        source = given[0]
        parents: list[Ref] = []
        sensor = None
        if source == "sensor":
            if "parents" in node:
                raise SpecError.at("E162", f"{what}: the sensor template sets the parents itself",
                                   node.key_span("parents"), "remove 'parents'; use sensor.reads / sensor.health")
            sensor = self._sensor_spec(node.items["sensor"], full, scope)
            parents = [sensor["reads"]] + ([sensor["health"]] if sensor["health"] else [])
        elif "parents" in node:
            for item in expect_seq(node.items["parents"], f"parents of {name!r}"):
                parents.append(scope.resolve(_name_text(item, f"a parent of {name!r}"), item.span, "E202",
                                             f"{full!r} has the parent"))
        if source == "prior" and parents:
            raise SpecError.at("E161", f"{what} has parents, so it needs a 'cpt', not a 'prior'",
                               node.key_span("prior"), "write cpt: with one row per parent combination")
        if states is None and source != "sensor":
            raise SpecError.at("E104", f"{what} needs the key 'states'", key_span)
        instance = scope.instance
        if scope.module is None and "instance" in node:
            instance = _name_text(node.items["instance"], f"instance of {name!r}")
        clamp = _name_text(node.items["clamp"], f"clamp of {name!r}") if "clamp" in node else None
        determ = _bool(node.items["deterministic"], f"deterministic of {name!r}") if "deterministic" in node \
            else source == "function"
        desc = expect_scalar(node.items["description"], "description").text if "description" in node else ""
        self._add(PendingVar(full, key_span, node, scope, kind, states, parents, source, instance, desc,
                             clamp, determ, sensor))

    def _sensor_spec(self, node: DNode, full: str, scope: Scope) -> dict:
        what = f"sensor template of {full!r}"
        node = expect_map(node, what)
        check_keys(node, SENSOR_KEYS, what)
        if "reads" not in node:
            raise SpecError.at("E162", f"{what} needs 'reads:' (the variable the sensor reports)", node.span)
        reads_node = node.items["reads"]
        reads = scope.resolve(_name_text(reads_node, "sensor.reads"), reads_node.span, "E162",
                              f"sensor {full!r} reads")
        health = None
        if "health" in node:
            h = node.items["health"]
            health = scope.resolve(_name_text(h, "sensor.health"), h.span, "E162",
                                   f"sensor {full!r} has the health variable")
        noise = Fraction(0)
        if "noise" in node:
            noise = expect_number(node.items["noise"], f"noise of {full!r}")
            if not 0 <= noise <= 1:
                raise SpecError.at("E162", f"noise of {full!r} is {noise}, outside [0, 1]", node.items["noise"].span)
        mapping: dict[str, tuple[str, Span]] = {}
        if "map" in node:
            m = _section(node.items["map"], f"map of {full!r}")
            for k, v in m.items.items():
                mapping[k] = (_name_text(v, f"sensor map entry {k!r}"), v.span)
        faulty: dict[str, tuple[str | None, Span, Span]] = {}
        if "faulty" in node:
            f = _section(node.items["faulty"], f"faulty of {full!r}")
            for k, v in f.items.items():
                text = _name_text(v, f"faulty behaviour {k!r}")
                words = text.split()
                if words == ["uniform"]:
                    faulty[k] = (None, f.key_span(k), v.span)
                elif len(words) == 2 and words[0] == "stuck":
                    faulty[k] = (words[1], f.key_span(k), v.span)
                else:
                    raise SpecError.at("E162", f"faulty behaviour {text!r} of {full!r} is neither 'uniform' "
                                       "nor 'stuck STATE'", v.span)
            if health is None:
                raise SpecError.at("E162", f"{what} lists faulty behaviours but has no 'health:'",
                                   node.key_span("faulty"))
        return {"reads": reads, "health": health, "noise": noise, "map": mapping, "faulty": faulty,
                "span": node.span}

    def declare_rule(self, name: str, node: DNode, key_span: Span, scope: Scope) -> None:
        what = f"rule {name!r}"
        node = expect_map(node, what)
        check_keys(node, RULE_KEYS, what)
        if "then" not in node:
            raise SpecError.at("E104", f"{what} needs the key 'then'", key_span)
        full = scope.prefix + "rule." + name
        refs: list[Ref] = []

        def cond(key: str) -> C.Cond:
            scalar = expect_scalar(node.items[key], f"'{key}' of {what}")
            parsed = C.parse_condition(scalar.text, scalar.span, scalar.quoted)

            def rename(cmp: C.Cmp) -> str:
                ref = scope.resolve(cmp.var, C.offset_span(scalar.span, cmp.offset, scalar.quoted), "E171",
                                    f"{what} mentions")
                refs.append(ref)
                return ref.name

            return C.rename(parsed, rename)

        cond_if = cond("if") if "if" in node else None
        cond_then = cond("then")
        places = tuple((node.items[k].span, getattr(node.items[k], "quoted", False)) if k in node else (None, False)
                       for k in ("if", "then"))
        weight = Fraction(1)
        if "weight" in node:
            weight = expect_number(node.items["weight"], f"weight of {what}")
            if not 0 < weight <= 1:
                raise SpecError.at("E172", f"weight of {what} is {weight}; it must be in (0, 1]",
                                   node.items["weight"].span, "1 makes the rule a hard constraint")
        desc = expect_scalar(node.items["description"], "description").text if "description" in node else ""
        self._add(PendingRule(full, key_span, scope, cond_if, cond_then, refs, weight, desc, places))

    def expand_instance(self, name: str, node: DNode, key_span: Span, scope: Scope,
                        chain: tuple[str, ...]) -> None:
        what = f"instance {name!r}"
        node = expect_map(node, what)
        check_keys(node, INSTANCE_KEYS, what)
        if "module" not in node:
            raise SpecError.at("E104", f"{what} needs the key 'module'", key_span)
        mod_node = node.items["module"]
        mod_ref = _name_text(mod_node, f"module of {name!r}")
        body, file, qualified = self._lookup_module(mod_ref, mod_node.span, scope.file)
        if qualified in chain:
            loop = [c for c in chain[chain.index(qualified):]] + [qualified]
            raise SpecError.at("E158", "module recursion: " + " -> ".join(loop), mod_node.span,
                               "a module may not (indirectly) instantiate itself")
        if len(chain) >= MAX_MODULE_DEPTH:
            raise SpecError.at("E158", f"module instances nest deeper than {MAX_MODULE_DEPTH} levels",
                               mod_node.span)
        # parameters and arguments
        params: dict[str, DNode] = {}
        if "params" in body:
            pnode = _section(body.items["params"], f"params of module {mod_ref!r}")
            params = dict(pnode.items)
            for reserved in ("instance", "index"):
                if reserved in params:
                    raise SpecError.at("E102", f"module {mod_ref!r} declares the parameter {reserved!r}, a "
                                       "reserved built-in name", pnode.key_span(reserved), "rename the parameter")
        args = _section(node.items["args"], f"args of {what}") if "args" in node else DMap({}, node.span)
        for arg in args:
            if arg not in params:
                hint = _did_you_mean(arg, params) or ("module has parameters: " + ", ".join(params)
                                                      if params else "the module takes no parameters")
                raise SpecError.at("E152", f"module {mod_ref!r} has no parameter {arg!r}", args.key_span(arg), hint)
        values: dict[str, DNode] = {}
        for p, default in params.items():
            if p in args:
                values[p] = args.items[p]
            elif isinstance(default, DScalar) and default.is_null:
                raise SpecError.at("E151", f"{what} of module {mod_ref!r} is missing the argument {p!r}",
                                   key_span, f"add args: {{{p}: ...}}")
            else:
                values[p] = default
        # ports
        declared: list[str] = []
        if "ports" in body and not (isinstance(body.items["ports"], DScalar) and body.items["ports"].is_null):
            for item in expect_seq(body.items["ports"], f"ports of module {mod_ref!r}"):
                declared.append(_name_text(item, "a port name"))
        bind_node = _section(node.items["ports"], f"ports of {what}") if "ports" in node else DMap({}, node.span)
        bindings: dict[str, str] = {}
        for port, target in bind_node.items.items():
            if port not in declared:
                hint = _did_you_mean(port, declared) or ("ports: " + ", ".join(declared) if declared
                                                         else "the module has no ports")
                raise SpecError.at("E153", f"module {mod_ref!r} has no port {port!r}", bind_node.key_span(port),
                                   hint)
            ref = scope.resolve(_name_text(target, f"port {port!r}"), target.span, "E154",
                                f"port {port!r} of {what} is bound to")
            self._port_refs.append(ref)
            bindings[port] = ref.name
        for port in declared:
            if port not in bindings:
                raise SpecError.at("E153", f"port {port!r} of module {mod_ref!r} is not bound in {what}",
                                   node.key_span("ports") if "ports" in node else key_span,
                                   f"add ports: {{{port}: <variable>}}")
        count = None
        if "count" in node:
            cnode = expect_scalar(node.items["count"], f"count of {what}")
            text = cnode.text.strip()
            if cnode.quoted or not text.isdigit() or not 1 <= int(text) <= MAX_COUNT:
                raise SpecError.at("E163", f"count of {what} must be a whole number from 1 to {MAX_COUNT}, "
                                   f"found {cnode.text!r}", cnode.span)
            count = int(text)
        copies = count or 1
        if len(self.pending) + copies * self._size(body, file, 0) > MAX_VARIABLES:
            raise SpecError.at("E163", f"{what} would expand to more than {MAX_VARIABLES} variables",
                               node.items["count"].span if "count" in node else key_span,
                               "reduce 'count' or the nesting of instances")
        for index in range(copies):
            inst = scope.prefix + (name if count is None else f"{name}[{index}]")
            builtins = {"instance": DScalar(inst, key_span, True)}
            if count is not None:
                builtins["index"] = DScalar(str(index), key_span, False)
            env = {**values, **builtins}
            sections = {k: _substitute(v, env, mod_ref) for k, v in body.items.items()
                        if k in ("variables", "instances", "rules")}
            sub_body = DMap(sections, body.span, {k: body.key_span(k) for k in sections})
            inner = Scope(inst + ".", inst, file, mod_ref, dict(bindings))
            for key, target in (("variables", inner.locals), ("rules", inner.rules)):
                if key in sections:
                    target.update(_section(sections[key], f"'{key}' of module {mod_ref!r}").items)
            if "instances" in sections:
                for sub in _section(sections["instances"], f"'instances' of module {mod_ref!r}").items:
                    inner.subs[sub] = None
                    sub_count = sections["instances"].items[sub]
                    if isinstance(sub_count, DMap) and isinstance(sub_count.get("count"), DScalar):
                        txt = sub_count.items["count"].text.strip()
                        inner.subs[sub] = int(txt) if txt.isdigit() else None
            clash = sorted(set(bindings) & inner.locals)
            if clash:
                raise SpecError.at("E154", f"module {mod_ref!r} uses {clash[0]!r} both as a port and as a "
                                   "local variable", key_span)
            self.expand_body(sub_body, inner, chain + (qualified,))

    def _size(self, body: DMap, file: FileScope, depth: int) -> int:
        """A lower bound on the declarations one instance of ``body`` makes, to refuse an explosive
        expansion before doing it. Nested instances whose module or count is a ``${param}`` count 0
        (the running total in :meth:`_add` still bounds them). Bounded by the module depth limit."""
        key = id(body)
        if key in self._sizes:
            return self._sizes[key]
        self._sizes[key] = 0  # in progress: a recursive module counts 0 here; expansion reports it (E158)
        total = 0
        for section in ("variables", "rules"):
            if isinstance(body.get(section), DMap):
                total += len(body.items[section].items)
        subs = body.get("instances")
        if isinstance(subs, DMap) and depth < MAX_MODULE_DEPTH:
            for sub in subs.items.values():
                if not isinstance(sub, DMap) or not isinstance(sub.get("module"), DScalar):
                    continue
                ref = sub.items["module"].text.strip()
                cnode = sub.get("count")
                copies = 1
                if isinstance(cnode, DScalar) and cnode.text.strip().isdigit():
                    copies = int(cnode.text.strip())
                try:
                    inner, inner_file, _ = self._lookup_module(ref, sub.span, file)
                except SpecError:
                    continue  # reported with its span when that instance is expanded
                total += copies * self._size(inner, inner_file, depth + 1)
                if total > MAX_VARIABLES:
                    break
        self._sizes[key] = total
        return total

    def _lookup_module(self, ref: str, span: Span, file: FileScope) -> tuple[DMap, FileScope, str]:
        if "." in ref:
            alias, _, mod = ref.partition(".")
            if alias not in file.imports:
                raise SpecError.at("E150", f"unknown module {ref!r}: no import named {alias!r}", span,
                                   _did_you_mean(alias, file.imports) or "add it under 'import:'")
            target = file.imports[alias]
            if mod not in target.modules:
                raise SpecError.at("E150", f"unknown module {ref!r}: {self._show(target.path)} has no module "
                                   f"{mod!r}", span, _did_you_mean(mod, target.modules))
            return target.modules[mod], target, self._qualified(target, mod)
        if ref not in file.modules:
            options = list(file.modules) + [f"{a}.{m}" for a, f in file.imports.items() for m in f.modules]
            raise SpecError.at("E150", f"unknown module {ref!r}", span,
                               _did_you_mean(ref, options) or "declare it under 'modules:' or import it")
        return file.modules[ref], file, self._qualified(file, ref)

    def _qualified(self, file: FileScope, module: str) -> str:
        """A module's identity for recursion checks: its name, prefixed by its file when imported."""
        return module if file.path == self.path else f"{self._show(os.path.realpath(file.path))}:{module}"

    # -- pass 3: names --------------------------------------------------------------------------
    def check_names(self) -> None:
        names = {p.name for p in self.pending}
        refs: list[Ref] = list(self._port_refs)
        for p in self.pending:
            refs.extend(p.parents if isinstance(p, PendingVar) else p.refs)
        for ref in refs:
            if ref.name not in names:
                hint = _did_you_mean(ref.name, names) or "declare it, or fix the spelling"
                shown = ref.text if ref.text == ref.name else f"{ref.text} (= {ref.name})"
                raise SpecError.at(ref.code, f"{ref.what} {shown!r}, which is not a variable", ref.span, hint)

    # -- pass 4: states -------------------------------------------------------------------------
    def infer_states(self) -> dict[str, tuple[str, ...]]:
        states: dict[str, tuple[str, ...]] = {}
        waiting: list[PendingVar] = []
        for p in self.pending:
            if isinstance(p, PendingRule):
                states[p.name] = RULE_STATES
            elif p.states is not None:
                states[p.name] = tuple(p.states)
            else:
                waiting.append(p)
        while waiting:
            rest = []
            for p in waiting:
                reads = p.sensor["reads"].name
                if reads in states:
                    mapping = p.sensor["map"]
                    out: dict[str, None] = {}
                    for u in states[reads]:
                        out.setdefault(mapping[u][0] if u in mapping else u, None)
                    states[p.name] = tuple(out)
                else:
                    rest.append(p)
            if len(rest) == len(waiting):
                raise SpecError.at("E162", f"cannot infer the states of sensor {rest[0].name!r}: the sensors "
                                   "without 'states:' read each other in a cycle", rest[0].span,
                                   "give 'states:' explicitly")
            waiting = rest
        return states

    # -- pass 5: CPTs ---------------------------------------------------------------------------
    def build(self, p: Pending, states: dict[str, tuple[str, ...]]) -> Variable:
        if isinstance(p, PendingRule):
            return self._rule_variable(p, states)
        own = states[p.name]
        pnames = [r.name for r in p.parents]
        pstates = [states[n] for n in pnames]
        nrows = 1
        for s in pstates:
            nrows *= len(s)
        if nrows > MAX_ROWS:
            raise SpecError.at("E204", f"{p.name!r} has {nrows} parent combinations, over the limit of {MAX_ROWS}",
                               p.span)
        attrs: dict[str, object] = {}
        if p.source == "prior":
            row, span = _row(p.node.items["prior"], f"prior of {p.name!r}")
            rows, spans = [row], [span]
        elif p.source == "cpt":
            rows, spans = self._cpt_rows(p, pnames, pstates)
        elif p.source == "function":
            rows, spans = self._function_rows(p, pnames, pstates, own)
        else:
            rows, spans = _sensor_rows(p, pstates, own, states)
            attrs["sensor"] = {"reads": p.sensor["reads"].name,
                               "health": p.sensor["health"].name if p.sensor["health"] else None,
                               "noise": p.sensor["noise"]}
        if "evidence" in p.node:  # the signal and preprocessing that observe it (grammar/evidence.py)
            from iswhm_dsl.grammar.evidence import parse_evidence

            attrs["evidence"] = parse_evidence(p.node.items["evidence"], p.name,
                                               p.kind.value if p.kind else None, own)
        return Variable(p.name, own, tuple(pnames), tuple(rows), p.kind, p.instance, p.clamp, p.deterministic,
                        p.description, p.span, tuple(spans), attrs)

    def _cpt_rows(self, p: PendingVar, pnames, pstates):
        node = p.node.items["cpt"]
        what = f"cpt of {p.name!r}"
        if isinstance(node, DSeq):
            rows, spans = [], []
            for item in node:
                row, span = _row(item, f"a row of the {what}")
                rows.append(row)
                spans.append(span)
            return rows, spans
        if not isinstance(node, DMap):
            raise SpecError.at("E102", f"{what} must be a mapping of parent states to rows, or a list of rows, "
                               f"found {describe(node)}", node.span)
        cache: dict[int, tuple] = {}

        def value(v: DNode):
            if id(v) not in cache:
                cache[id(v)] = _row(v, f"a row of the {what}")
            return cache[id(v)]

        chosen = _keyed(node, p.name, pnames, pstates, what, p.node.key_span("cpt"))
        rows, spans = [], []
        for v in chosen:
            row, span = value(v)
            rows.append(row)
            spans.append(span)
        return rows, spans

    def _function_rows(self, p: PendingVar, pnames, pstates, own):
        node = expect_map(p.node.items["function"], f"function of {p.name!r}")
        chosen = _keyed(node, p.name, pnames, pstates, f"function of {p.name!r}", p.node.key_span("function"))
        rows, spans = [], []
        for v in chosen:
            state = _name_text(v, f"a value of the function of {p.name!r}")
            if state not in own:
                raise SpecError.at("E159", f"function of {p.name!r} gives {state!r}, which is not one of its "
                                   f"states {list(own)}", v.span, _did_you_mean(state, own))
            rows.append(tuple(Fraction(int(s == state)) for s in own))
            spans.append(v.span)
        return rows, spans

    def _rule_variable(self, p: PendingRule, states) -> Variable:
        parents: list[str] = []
        for cond, (base, quoted) in zip((p.cond_if, p.cond_then), p.places):
            if cond is None:
                continue
            for cmp in C.comparisons(cond):
                if cmp.state not in states[cmp.var]:
                    raise SpecError.at("E171", f"rule {p.name!r}: {cmp.state!r} is not a state of {cmp.var!r} "
                                       f"(states: {', '.join(states[cmp.var])})",
                                       C.offset_span(base, cmp.state_offset, quoted) or p.span,
                                       _did_you_mean(cmp.state, states[cmp.var]))
                if cmp.var not in parents:
                    parents.append(cmp.var)
        nrows = 1
        for v in parents:
            nrows *= len(states[v])
        work = nrows * sum(len(C.comparisons(c)) for c in (p.cond_if, p.cond_then) if c is not None)
        if nrows > MAX_ROWS or work > MAX_MATCH_WORK:
            raise SpecError.at("E204", f"rule {p.name!r} mentions variables with {nrows} combinations: too many "
                               "to tabulate", p.span, "split the rule into smaller rules")
        w = p.weight
        rows = []
        for config in itertools.product(*(states[v] for v in parents)):
            assignment = dict(zip(parents, config))
            holds = (p.cond_if is not None and not C.evaluate(p.cond_if, assignment)) or \
                C.evaluate(p.cond_then, assignment)
            rows.append((Fraction(1), Fraction(0)) if holds else (1 - w, w))
        attrs = {"rule": {"if": C.to_text(p.cond_if) if p.cond_if is not None else None,
                          "then": C.to_text(p.cond_then), "weight": w}}
        return Variable(p.name, RULE_STATES, tuple(parents), tuple(rows), Kind.BEHAVIOR, p.scope.instance,
                        "holds", w == 1, p.description, p.span, (), attrs)

    # -- driver ---------------------------------------------------------------------------------
    def run(self, doc: DMap) -> Model:
        check_keys(doc, TOP_KEYS, "the spec")
        if "iswhm" in doc:
            v = expect_scalar(doc.items["iswhm"], "iswhm (format version)")
            if v.text.strip() != "1":
                raise SpecError.at("E102", f"unsupported format version {v.text!r}; only 1 exists", v.span)
        if not doc.items:
            raise SpecError.at("E104", "the spec is empty", doc.span, "a spec needs at least 'variables:'")
        tolerance = Fraction(0)
        if "tolerance" in doc:
            tolerance = expect_number(doc.items["tolerance"], "tolerance")
            if not 0 <= tolerance < 1:
                raise SpecError.at("E102", f"tolerance must be in [0, 1), found {tolerance}",
                                   doc.items["tolerance"].span)
        name = os.path.splitext(os.path.basename(self.path))[0] or "model"
        if "model" in doc:
            name = _name_text(doc.items["model"], "model name")
        real = os.path.realpath(self.path) if self.path else ""
        file = self.load_file(doc, self.path, (real,))
        top = Scope("", None, file)
        self.expand_body(doc, top, ())
        self.check_names()
        states = self.infer_states()
        variables = []
        for p in self.pending:
            var = self.build(p, states)
            if tolerance:
                var, notes = normalise_rows(var, tolerance)
                self.warnings.extend(notes)
            variables.append(var)
        description = ""
        if "description" in doc:
            description = expect_str(doc.items["description"], "description")
        telemetry_bits = declared_telemetry_bits(doc)
        return Model(tuple(variables), name, self.path, tuple(self.warnings), description, telemetry_bits).check()


# ---- helpers -----------------------------------------------------------------------------------
def _parse_file_doc(path: str, span: Span | None) -> DMap:
    from iswhm_dsl.io import read_text

    ext = os.path.splitext(path.lower()[:-3] if path.lower().endswith(".gz") else path.lower())[1]
    if ext in (".yaml", ".yml"):
        from iswhm_dsl.grammar import yaml_spec as front
    elif ext == ".iswhm":
        from iswhm_dsl.grammar import lark_spec as front  # written by the .iswhm front-end
    else:
        raise SpecError.at("E155", f"cannot import {os.path.basename(path)!r}: imports must be .yaml, .yml or "
                           ".iswhm files", span)
    return front.parse_doc(read_text(path), path)


def _row(node: DNode, what: str) -> tuple[tuple[Fraction, ...], Span]:
    seq = expect_seq(node, what)
    return tuple(expect_number(x, "probability") for x in seq), seq.span


def _keyed(node: DMap, name: str, pnames: list[str], pstates: list[tuple[str, ...]], what: str,
           at: Span) -> list[DNode]:
    """For each parent configuration (product order), the value node of the key that covers it.

    A key lists one state or ``*`` per parent, joined by commas; the most specific matching key
    (most non-``*`` positions) wins; ``default`` covers rows no key matches. ``at`` is where an
    uncovered row is reported (the ``cpt:`` / ``function:`` key).
    """
    keys: list[tuple[tuple[int | None, ...], int, str, Span, DNode]] = []
    default = None
    seen: dict[tuple, str] = {}
    for key, value in node.items.items():
        span = node.key_span(key)
        if key.strip() == "default":
            default = value
            continue
        parts = [s.strip() for s in key.split(",")]
        if len(parts) != len(pnames):
            have = f"parents ({', '.join(pnames)})" if pnames else "no parents (use 'default:' only)"
            raise SpecError.at("E159", f"key {key!r} of the {what} names {len(parts)} parent state(s); "
                               f"{name!r} has {len(pnames)} {have}", span,
                               "list one state or * per parent, in parent order, joined by ', '")
        pattern: list[int | None] = []
        for part, pname, pst in zip(parts, pnames, pstates):
            if part == "*":
                pattern.append(None)
            elif part in pst:
                pattern.append(pst.index(part))
            else:
                raise SpecError.at("E159", f"key {key!r} of the {what}: {part!r} is not a state of parent "
                                   f"{pname!r} (states: {', '.join(pst)})", span,
                                   _did_you_mean(part, pst) or "use a state name or *")
        pat = tuple(pattern)
        if pat in seen:
            raise SpecError.at("E105", f"keys {seen[pat]!r} and {key!r} of the {what} are the same key", span)
        seen[pat] = key
        keys.append((pat, sum(p is not None for p in pat), key, span, value))
    nrows = 1
    for s in pstates:
        nrows *= len(s)
    # A key naming every parent's state is the most specific possible and unique, so it is looked
    # up directly; only keys with a '*' are scanned per row (keeps large keyed tables linear).
    exact = {k[0]: k for k in keys if k[1] == len(pnames)}
    wild = [k for k in keys if k[1] < len(pnames)]
    if nrows * max(len(wild), 1) > MAX_MATCH_WORK:
        raise SpecError.at("E204", f"the {what} has {nrows} rows and {len(wild)} keys with '*': too many to "
                           f"match (limit {MAX_MATCH_WORK} row-key pairs)", at, "write the rows as a list instead")
    chosen: list[DNode] = []
    for config in itertools.product(*(range(len(s)) for s in pstates)):
        hit = exact.get(config)
        if hit is not None:
            chosen.append(hit[4])
            continue
        best = None
        tie = None
        for k in wild:
            if all(p is None or p == c for p, c in zip(k[0], config)):
                if best is None or k[1] > best[1]:
                    best, tie = k, None
                elif k[1] == best[1]:
                    tie = k
        shown = ", ".join(pstates[i][c] for i, c in enumerate(config))
        if tie is not None:
            raise SpecError.at("E159", f"keys {best[2]!r} and {tie[2]!r} of the {what} both match the parent "
                               f"states ({shown}) equally specifically", tie[3],
                               f"add the key \"{shown}\" or make one key more specific")
        if best is None:
            if default is None:
                raise SpecError.at("E159", f"no key of the {what} covers the parent states ({shown})",
                                   at, f"add the key \"{shown}\" or a 'default:' row")
            chosen.append(default)
        else:
            chosen.append(best[4])
    return chosen


def _sensor_rows(p: PendingVar, pstates, own: tuple[str, ...], states) -> tuple[list, list]:
    spec = p.sensor
    reads = spec["reads"].name
    for u, (s, span) in spec["map"].items():
        if u not in states[reads]:
            raise SpecError.at("E162", f"sensor map of {p.name!r}: {u!r} is not a state of {reads!r}", span,
                               _did_you_mean(u, states[reads]))
        if s not in own:
            raise SpecError.at("E162", f"sensor map of {p.name!r}: {s!r} is not a state of {p.name!r}", span,
                               _did_you_mean(s, own))
    target = []
    for u in states[reads]:
        s = spec["map"][u][0] if u in spec["map"] else u
        if s not in own:
            raise SpecError.at("E162", f"sensor {p.name!r} has no state {s!r} to report {reads}={u!r}",
                               spec["span"], "add a 'map:' entry or the state")
        target.append(own.index(s))
    health_states: tuple[str, ...] = (None,)  # type: ignore[assignment]
    behaviours: list = [None]
    if spec["health"] is not None:
        hname = spec["health"].name
        health_states = states[hname]
        faulty = spec["faulty"]
        for k, (_, kspan, _) in faulty.items():
            if k != "default" and k not in health_states[1:]:
                raise SpecError.at("E162", f"faulty behaviour for {k!r}: not a faulty state of {hname!r} "
                                   f"(its first state {health_states[0]!r} is the healthy one)", kspan,
                                   _did_you_mean(k, health_states[1:]))
        fallback = faulty.get("default", (None, None, None))
        behaviours = [None] + [faulty.get(h, fallback) for h in health_states[1:]]
        for b in behaviours[1:]:
            if b[0] is not None and b[0] not in own:
                raise SpecError.at("E162", f"sensor {p.name!r} cannot be stuck at {b[0]!r}: not one of its states",
                                   b[2], _did_you_mean(b[0], own))
    n = len(own)
    eps = spec["noise"]
    rows, spans = [], []
    for t in target:
        for i, _h in enumerate(health_states):
            if i == 0:
                if n == 1:
                    row = (Fraction(1),)
                else:
                    row = tuple(1 - eps if j == t else eps / (n - 1) for j in range(n))
            elif behaviours[i][0] is None:
                row = tuple(Fraction(1, n) for _ in range(n))
            else:
                stuck = own.index(behaviours[i][0])
                row = tuple(Fraction(int(j == stuck)) for j in range(n))
            rows.append(row)
            spans.append(spec["span"])
    return rows, spans


def _substitute(node: DNode, env: dict[str, DNode], module: str) -> DNode:
    """A copy of ``node`` with ``${name}`` replaced in every scalar and key (explicit stack)."""

    def text_of(name: str, span: Span) -> str:
        if name not in env:
            raise SpecError.at("E154", f"unknown parameter ${{{name}}} in module {module!r}", span,
                               _did_you_mean(name, env) or "declare it under 'params:'")
        value = env[name]
        if not isinstance(value, DScalar):
            raise SpecError.at("E102", f"argument {name!r} is {describe(value)}; it can only replace a whole "
                               "value, not part of a text", span)
        return value.text

    def scalar(s: DScalar) -> DNode:
        if "${" not in s.text:
            return s
        m = _PLACEHOLDER.fullmatch(s.text.strip())
        if m:
            if m.group(1) not in env:
                text_of(m.group(1), s.span)  # raises E154 naming the unknown parameter
            return env[m.group(1)]
        return DScalar(_PLACEHOLDER.sub(lambda mm: text_of(mm.group(1), s.span), s.text), s.span, s.quoted)

    def fresh(n: DNode) -> DNode:
        if isinstance(n, DScalar):
            return scalar(n)
        if isinstance(n, DSeq):
            return DSeq([], n.span)
        return DMap({}, n.span, {})

    out = fresh(node)
    stack: list[tuple[DNode, DNode]] = [] if isinstance(node, DScalar) else [(node, out)]
    while stack:
        src, dst = stack.pop()
        if isinstance(src, DSeq):
            for child in src.items:
                new = fresh(child)
                dst.items.append(new)  # type: ignore[union-attr]
                if not isinstance(child, DScalar):
                    stack.append((child, new))
        elif isinstance(src, DMap):
            for key, child in src.items.items():
                kspan = src.key_span(key)
                new_key = _PLACEHOLDER.sub(lambda mm: text_of(mm.group(1), kspan), key) if "${" in key else key
                if new_key in dst.items:  # type: ignore[operator]
                    raise SpecError.at("E105", f"key {new_key!r} appears twice after substituting parameters",
                                       kspan)
                new = fresh(child)
                dst.items[new_key] = new  # type: ignore[index]
                dst.keys[new_key] = kspan  # type: ignore[union-attr]
                if not isinstance(child, DScalar):
                    stack.append((child, new))
    return out


def elaborate(doc: DMap, path: str) -> Model:
    """A parsed spec document -> flat validated :class:`Model` (imports resolved relative to ``path``)."""
    return Elaborator(path).run(doc)
