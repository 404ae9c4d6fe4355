"""Model -> YAML spec text (docs/spec-format.md), exact and deterministic.

Scalars are written by hand rather than by ``yaml.dump``: numbers go out as the exact text of
:func:`iswhm_dsl.numbers.format_fraction` (unquoted, never rounded), and a name is left plain only
when no YAML reader could take it for anything but a string; otherwise it is double-quoted with
escapes. ``loader.parse(write(m), 'm.yaml') == m`` for every valid flat model.
"""
from __future__ import annotations

import re

from iswhm_dsl.grammar.writer_common import is_prior, keyed_configs, rule_comment
from iswhm_dsl.model import Model, Variable
from iswhm_dsl.numbers import format_fraction

# Plain scalars that are strings in every YAML version and in flow context ([...], {...}).
_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
# YAML 1.1 booleans and nulls (PyYAML resolves these even though iswhm keeps the text).
_RESERVED = frozenset({"y", "n", "yes", "no", "on", "off", "true", "false", "null", "~"})
_SIMPLE = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r", "\0": "\\0"}
# Printable in YAML yet line breaks or BOM inside a double-quoted scalar: always escaped.
_BREAKS = {"\x85", "\u2028", "\u2029", "\ufeff"}


def quote(text: str) -> str:
    """A YAML double-quoted scalar whose value is ``text``."""
    out = []
    for ch in text:
        code = ord(ch)
        if ch in _SIMPLE:
            out.append(_SIMPLE[ch])
        elif ch in _BREAKS or code < 0x20 or 0x7F <= code <= 0x9F or 0xD800 <= code <= 0xDFFF \
                or code in (0xFFFE, 0xFFFF):
            out.append(f"\\x{code:02x}" if code <= 0xFF else f"\\u{code:04x}" if code <= 0xFFFF
                       else f"\\U{code:08x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def scalar(text: str) -> str:
    """``text`` as a plain YAML scalar when that is unambiguous, else double-quoted."""
    if _PLAIN.match(text) and text.lower() not in _RESERVED:
        return text
    return quote(text)


# YAML limits an implicit ("key: value") key to 1024 characters on one line; longer keys are
# written as explicit "? key" / ": value" pairs.
MAX_IMPLICIT_KEY = 1000


def _entry(indent: str, key: str, body: list[str]) -> list[str]:
    """``key:`` followed by a nested block (lines indented two more than ``indent``)."""
    if len(key) <= MAX_IMPLICIT_KEY:
        return [f"{indent}{key}:"] + body
    inner = len(indent) + 2
    return [f"{indent}? {key}", f"{indent}: {body[0][inner:]}"] + body[1:]


def _flow(items) -> str:
    return "[" + ", ".join(items) + "]"


def _row(row) -> str:
    return _flow(format_fraction(x) for x in row)


def write_variable(model: Model, var: Variable) -> list[str]:
    lines: list[str] = []
    if var.kind is not None:
        lines.append(f"    kind: {var.kind.value}")
    if var.description:
        lines.append(f"    description: {quote(var.description)}")
    if var.instance is not None:
        lines.append(f"    instance: {scalar(var.instance)}")
    lines.append(f"    states: {_flow(scalar(s) for s in var.states)}")
    if var.parents:
        lines.append(f"    parents: {_flow(scalar(p) for p in var.parents)}")
    if var.clamp is not None:
        lines.append(f"    clamp: {scalar(var.clamp)}")
    if var.deterministic:
        lines.append("    deterministic: true")
    evidence = var.attrs.get("evidence") if isinstance(var.attrs, dict) else None
    if evidence is not None:
        from iswhm_dsl.grammar.evidence import yaml_lines

        lines.extend(yaml_lines(evidence, scalar))
    configs = keyed_configs(model, var)
    if is_prior(var):
        lines.append(f"    prior: {_row(var.cpt[0])}")
    elif configs is not None:
        lines.append("    cpt:")
        keys = [quote(", ".join(config)) for config in configs]
        pad = min(max(len(k) for k in keys) + 1, 34)
        for k, row in zip(keys, var.cpt):
            if len(k) <= MAX_IMPLICIT_KEY:
                lines.append(f"      {(k + ':').ljust(pad)} {_row(row)}")
            else:
                lines.extend([f"      ? {k}", f"      : {_row(row)}"])
    elif var.cpt:
        lines.append("    cpt:")
        lines.extend(f"      - {_row(row)}" for row in var.cpt)
    else:
        lines.append("    cpt: []")
    comment = rule_comment(var)
    return ([f"  {comment}"] if comment else []) + _entry("  ", scalar(var.name), lines)


def write(model: Model) -> str:
    lines = ["# iswhm spec (YAML), written from a flat model; numbers are exact",
             "iswhm: 1", f"model: {scalar(model.name)}"]
    if model.description:
        lines.append(f"description: {quote(model.description)}")
    if model.telemetry_bits is not None:
        lines.append(f"telemetry_bits: {model.telemetry_bits}")
    if not model.variables:
        lines.append("variables: {}")
        return "\n".join(lines) + "\n"
    lines.append("variables:")
    for var in model.variables:
        lines.extend(write_variable(model, var))
    return "\n".join(lines) + "\n"
