"""Module instances: a module's parameters bound to an instance's arguments, its ports to the
instance's variables, ``count`` copies, and each copy's body with ``${param}`` substituted."""
from __future__ import annotations

import re

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar.document import DMap, DNode, DScalar, DSeq, describe, expect_scalar, expect_seq
from iswhm_dsl.grammar.elaborate.schema import MAX_COUNT
from iswhm_dsl.grammar.elaborate.scope import FileScope, Ref, Scope
from iswhm_dsl.grammar.elaborate.values import as_section, did_you_mean, name_text
from iswhm_dsl.numbers import whole_number

_PLACEHOLDER = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


def arguments(body: DMap, node: DMap, what: str, mod_ref: str, key_span: Span) -> dict[str, DNode]:
    """Each parameter of the module -> the instance's argument for it, or the parameter's default."""
    params: dict[str, DNode] = {}
    if "params" in body:
        pnode = as_section(body.items["params"], f"params of module {mod_ref!r}")
        params = dict(pnode.items)
        for reserved in ("instance", "index"):
            if reserved in params:
                raise SpecError.at("E102", f"module {mod_ref!r} declares the parameter {reserved!r}, a "
                                   "reserved built-in name", pnode.key_span(reserved), "rename the parameter")
    args = as_section(node.items["args"], f"args of {what}") if "args" in node else DMap({}, node.span)
    for arg in args:
        if arg not in params:
            hint = did_you_mean(arg, params) or ("module has parameters: " + ", ".join(params)
                                                  if params else "the module takes no parameters")
            raise SpecError.at("E152", f"module {mod_ref!r} has no parameter {arg!r}", args.key_span(arg), hint)
    values: dict[str, DNode] = {}
    for p, default in params.items():
        if p in args:
            values[p] = args.items[p]
        elif isinstance(default, DScalar) and default.is_null:
            raise SpecError.at("E151", f"{what} of module {mod_ref!r} is missing the argument {p!r}",
                               key_span, f"add ({p} = ...) after the module name" if key_span.path.endswith(".iswhm") else f"add args: {{{p}: ...}}")
        else:
            values[p] = default
    return values


def port_bindings(body: DMap, node: DMap, what: str, mod_ref: str, key_span: Span,
                  scope: Scope) -> dict[str, Ref]:
    """Each port the module declares -> the variable the instance binds it to (resolved in ``scope``)."""
    declared: list[str] = []
    if "ports" in body and not (isinstance(body.items["ports"], DScalar) and body.items["ports"].is_null):
        for item in expect_seq(body.items["ports"], f"ports of module {mod_ref!r}"):
            declared.append(name_text(item, "a port name"))
    bind_node = as_section(node.items["ports"], f"ports of {what}") if "ports" in node else DMap({}, node.span)
    bindings: dict[str, Ref] = {}
    for port, target in bind_node.items.items():
        if port not in declared:
            hint = did_you_mean(port, declared) or ("ports: " + ", ".join(declared) if declared
                                                     else "the module has no ports")
            raise SpecError.at("E153", f"module {mod_ref!r} has no port {port!r}", bind_node.key_span(port),
                               hint)
        bindings[port] = scope.resolve(name_text(target, f"port {port!r}"), target.span, "E154",
                                       f"port {port!r} of {what} is bound to")
    for port in declared:
        if port not in bindings:
            raise SpecError.at("E153", f"port {port!r} of module {mod_ref!r} is not bound in {what}",
                               node.key_span("ports") if "ports" in node else key_span,
                               f"add ports ({port} = <variable>) after the module's arguments"
                               if key_span.path and key_span.path.endswith(".iswhm")
                               else f"add ports: {{{port}: <variable>}}")
    return bindings


def instance_count(node: DMap, what: str) -> int | None:
    """The instance's ``count`` (1..MAX_COUNT), or None for a single unindexed instance."""
    if "count" not in node:
        return None
    cnode = expect_scalar(node.items["count"], f"count of {what}")
    text = cnode.text.strip()
    value = None if cnode.quoted else whole_number(text)
    if value is None or not 1 <= value <= MAX_COUNT:
        shown = text if len(text) <= 40 else text[:40] + f"... ({len(text)} characters)"
        raise SpecError.at("E163", f"count of {what} must be a whole number from 1 to {MAX_COUNT}, "
                           f"found {shown!r}", cnode.span)
    return value


def instance_copy(body: DMap, file: FileScope, mod_ref: str, inst: str, env: dict[str, DNode],
                  bindings: dict[str, str], key_span: Span) -> tuple[DMap, Scope]:
    """One copy of a module's body with ``env`` substituted, and the scope its names resolve in."""
    sections = {k: substitute(v, env, mod_ref, key_span) for k, v in body.items.items()
                if k in ("variables", "instances", "rules")}
    sub_body = DMap(sections, body.span, {k: body.key_span(k) for k in sections})
    inner = Scope(inst + ".", inst, file, mod_ref, dict(bindings))
    for key, target in (("variables", inner.locals), ("rules", inner.rules)):
        if key in sections:
            target.update(as_section(sections[key], f"'{key}' of module {mod_ref!r}").items)
    if "instances" in sections:
        for sub in as_section(sections["instances"], f"'instances' of module {mod_ref!r}").items:
            inner.subs[sub] = None
            sub_count = sections["instances"].items[sub]
            if isinstance(sub_count, DMap) and isinstance(sub_count.get("count"), DScalar):
                txt = sub_count.items["count"].text.strip()
                inner.subs[sub] = whole_number(txt)
    clash = sorted(set(bindings) & inner.locals)
    if clash:
        raise SpecError.at("E154", f"module {mod_ref!r} uses {clash[0]!r} both as a port and as a "
                           "local variable", key_span)
    return sub_body, inner


def substitute(node: DNode, env: dict[str, DNode], module: str, instance: Span | None = None) -> DNode:
    """A copy of ``node`` with ``${name}`` replaced in every scalar and key (explicit stack). ``instance``:
    where the instance being copied is declared (an unknown ``${index}`` is that instance's fault)."""

    def text_of(name: str, span: Span) -> str:
        if name not in env:
            if name == "index" and instance is not None:
                used = f" (used at {span.path}:{span.line}:{span.col})" if span is not None and span.line else ""
                raise SpecError.at("E154", f"module {module!r} uses ${{index}}{used}, which this instance does not "
                                   "define", instance, "${index} is defined only in instances with 'count: N': add "
                                   "count to this instance")
            raise SpecError.at("E154", f"unknown parameter ${{{name}}} in module {module!r}", span,
                               did_you_mean(name, env) or ("${index} is defined only in instances with 'count: N': "
                                                           "add count to the instance that uses this module"
                                                           if name == "index" else "declare it under 'params:'"))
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

