"""The .iswhm grammar (``iswhm.lark``): its LALR parser, built once per process, and its keywords."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from lark import Lark

GRAMMAR_PATH = Path(__file__).with_name("iswhm.lark")

_PARSER: Lark | None = None


def parser() -> Lark:
    """The LALR parser for ``iswhm.lark``, built on first use and then shared."""
    global _PARSER
    if _PARSER is None:
        _PARSER = Lark(GRAMMAR_PATH.read_text(encoding="utf-8"), parser="lalr", lexer="contextual",
                       propagate_positions=True, maybe_placeholders=True)
    return _PARSER


@lru_cache(maxsize=1)
def keywords() -> frozenset[str]:
    """Every keyword of the grammar; names equal to one are quoted to stay unambiguous."""
    return frozenset(t.pattern.value for t in parser().terminals
                     if t.pattern.type == "str" and t.pattern.value.isalpha())
