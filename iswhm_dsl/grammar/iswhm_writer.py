"""Model -> .iswhm text: every variable explicit (keyed rows when possible), numbers exact.

``loader.parse(write(m), 'm.iswhm') == m`` for every valid flat model: names and states that are not
plain words are quoted, numbers are written by :func:`iswhm_dsl.numbers.format_fraction`, and
``kind``/``instance``/``clamp``/``deterministic``/``description`` are kept.
"""
from __future__ import annotations

import re

from iswhm_dsl.grammar.iswhm_grammar import keywords
from iswhm_dsl.grammar.writer_common import is_prior, keyed_configs, rule_comment
from iswhm_dsl.model import Model, Variable
from iswhm_dsl.numbers import format_fraction

# The NAME token of iswhm.lark without `${...}` groups (a flat model has no parameters).
_PLAIN = re.compile(r"(?:[^\W\d]|_)(?:[\w.+\-]|\[[^\]\s,\"#$]*\])*\Z")
_SIMPLE = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}
MAX_KEY_PAD = 32
# Bare words the document tree reads as null (iswhm_dsl.grammar.document.DScalar.is_null).
_NULL_WORDS = frozenset({"null", "Null", "NULL"})


def quote(text: str) -> str:
    """A ``"..."`` literal that reads back as ``text`` (escapes for quotes, backslashes, controls)."""
    out = []
    for ch in text:
        if ch in _SIMPLE:
            out.append(_SIMPLE[ch])
        elif not ch.isprintable():
            code = ord(ch)
            out.append(f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def word(text: str) -> str:
    """A name or state as a bare word when it lexes as one NAME, else quoted."""
    if _PLAIN.match(text) and text not in keywords() and text not in _NULL_WORDS:
        return text
    return quote(text)


def _row(row) -> list[str]:
    return [format_fraction(x) for x in row]


def _bracket(row) -> str:
    return "[" + ", ".join(_row(row)) + "]"


def _header(var: Variable) -> str:
    head = f"variable {word(var.name)}"
    if var.kind is not None:
        head += f" : {var.kind.value}"
    head += " { " + ", ".join(word(s) for s in var.states) + " }" if var.states else " { }"
    if var.parents:
        head += " given " + ", ".join(word(p) for p in var.parents)
    return head


def _attrs(var: Variable) -> list[str]:
    out = []
    if var.description:
        out.append(f"description {quote(var.description)}")
    if var.instance is not None:
        out.append(f"instance {word(var.instance)}")
    if var.clamp is not None:
        out.append(f"clamp {word(var.clamp)}")
    if var.deterministic:
        out.append("deterministic")
    evidence = var.attrs.get("evidence") if isinstance(var.attrs, dict) else None
    if evidence is not None:
        from iswhm_dsl.grammar.evidence import iswhm_text

        out.append(iswhm_text(evidence, word))
    return out


def _keyed_lines(configs, rows, indent: str) -> list[str]:
    keys = [", ".join(word(s) for s in config) for config in configs]
    pad = min(max((len(k) for k in keys), default=0), MAX_KEY_PAD)
    return [f"{indent}{k.ljust(pad)} : {' '.join(_row(row))}" for k, row in zip(keys, rows)]


def write_variable(model: Model, var: Variable) -> str:
    comment = rule_comment(var)
    lines = ([comment] if comment else []) + [_header(var)]
    attrs = _attrs(var)
    lines.extend("    " + a for a in attrs)
    configs = keyed_configs(model, var)
    if is_prior(var):
        lines.append(f"    prior {_bracket(var.cpt[0])}")
    elif configs is not None:
        if attrs:
            lines.append("    cpt {")
            lines.extend(_keyed_lines(configs, var.cpt, "        "))
            lines.append("    }")
        else:
            lines[-1] += " {"
            lines.extend(_keyed_lines(configs, var.cpt, "    "))
            lines.append("}")
    else:
        lines.append("    cpt [")
        lines.extend(f"        {_bracket(row)}" for row in var.cpt)
        lines.append("    ]")
    return "\n".join(lines)


def write(model: Model) -> str:
    parts = ["# iswhm spec (.iswhm), written from a flat model; numbers are exact",
             "iswhm 1", f"model {word(model.name)}"]
    if model.description:
        parts.append(f"description {quote(model.description)}")
    if model.telemetry_bits is not None:
        parts.append(f"telemetry_bits {model.telemetry_bits}")
    text = "\n".join(parts) + "\n"
    for var in model.variables:
        text += "\n" + write_variable(model, var) + "\n"
    return text
