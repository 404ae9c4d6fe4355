"""Where declarations are made and how their names resolve: files, module-instance scopes, and
the references and pending declarations that expansion produces before any CPT is built."""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from fractions import Fraction

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar import conditions as C
from iswhm_dsl.grammar.document import DMap
from iswhm_dsl.grammar.elaborate.values import did_you_mean
from iswhm_dsl.model import Kind
from iswhm_dsl.numbers import whole_number

_HEAD = re.compile(r"([^.\[\]]+)(?:\[([0-9]+)\])?\Z")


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
            at = whole_number(index) if index is not None else None
            if count is None and index is None or count is not None and at is not None and at < count:
                return Ref(self.prefix + text, text, span, code, what)
            need = "no index" if count is None else f"an index below {count}, e.g. {m.group(1)}[0].x"
            raise SpecError.at(code, f"{what} {text!r}: instance {m.group(1)!r} takes {need}", span)
        options = list(self.ports) + list(self.locals) + list(self.subs)
        hint = did_you_mean(text, options) or (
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

