"""Readers for the scalar values a spec holds (names, exact numbers, booleans, sections), with
the E1xx errors that point at the offending node."""
from __future__ import annotations

import difflib
import re
from fractions import Fraction

from iswhm_dsl.errors import SpecError
from iswhm_dsl.grammar.document import DMap, DNode, DScalar, expect_fraction, expect_map, expect_scalar, expect_str
from iswhm_dsl.grammar.elaborate.schema import TELEMETRY_BITS


def did_you_mean(word: str, options) -> str:
    """A 'did you mean ...?' hint naming the closest option, or empty."""
    close = difflib.get_close_matches(word, sorted(set(options)), n=1)
    return f"did you mean {close[0]!r}?" if close else ""


def name_text(node: DNode, what: str) -> str:
    """A non-empty name, stripped of surrounding blanks."""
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


def as_section(node: DNode, what: str) -> DMap:
    """A mapping-valued section; an empty value (``modules:`` with nothing after it) is empty."""
    if isinstance(node, DScalar) and node.is_null:
        return DMap({}, node.span, {})
    return expect_map(node, what)


def boolean(node: DNode, what: str) -> bool:
    """true/yes/on or false/no/off."""
    text = expect_scalar(node, what).text.strip().lower()
    if text in ("true", "yes", "on"):
        return True
    if text in ("false", "no", "off"):
        return False
    raise SpecError.at("E102", f"{what} must be true or false, found {text!r}", node.span)

