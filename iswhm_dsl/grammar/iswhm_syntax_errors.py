"""Lark's exceptions -> one E110 syntax error: what was found, what was expected, where, and a hint."""
from __future__ import annotations

from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar.iswhm_grammar import parser

# ---- the error boundary -----------------------------------------------------------------------
_TERMINAL_NAMES = {"NAME": "a name", "STRING": 'a "quoted string"', "NUMBER": "a number",
                   "SUBST": "a ${parameter}", "CMP": "'==' or '!='", "$END": "the end of the file"}


def _end_position(text: str) -> tuple[int, int]:
    """1-based line and column just after the last character of ``text`` (the caller strips
    trailing blanks, so an unexpected end of file points just after the last token)."""
    line = text.count("\n") + 1
    col = len(text) - (text.rfind("\n") + 1) + 1
    return line, col


def _describe_expected(names) -> str:
    terminals = {t.name: t for t in parser().terminals}
    words = []
    for name in sorted(set(names or ())):
        if name in _TERMINAL_NAMES:
            words.append(_TERMINAL_NAMES[name])
        elif name in terminals and terminals[name].pattern.type == "str":
            words.append(repr(terminals[name].pattern.value))
        else:
            words.append(name.lower())
    words = sorted(set(words), key=lambda w: (w.startswith("'"), w))
    if not words:
        return ""
    if len(words) > 10:
        words = words[:10] + ["..."]
    return "; expected " + (words[0] if len(words) == 1 else "one of " + ", ".join(words))


def _describe_token(tok: Token) -> str:
    if tok.type in ("NAME", "SUBST"):
        return f"name {str(tok)!r}"
    if tok.type == "NUMBER":
        return f"number {str(tok)}"
    if tok.type == "STRING":
        return f"string {str(tok)}"
    return repr(str(tok))


_ANNOTATIONS = frozenset({"description", "clamp", "deterministic", "evidence"})
_HEADERS = frozenset({"iswhm", "model", "tolerance", "telemetry_bits", "import"})
_DEFAULT_HINT = "see docs/spec-format-iswhm.md for the syntax"


def _hint(token, expected) -> str:
    kind = str(token) if isinstance(token, Token) else ""
    if {"EQUAL", "DESCRIPTION"} <= set(expected or ()):  # just after `instance NAME`
        return ("`instance NAME = MODULE(...)` declares an instance; as a variable's annotation, "
                "`instance PATH` goes before the variable's prior/cpt/function/sensor")
    if kind in _ANNOTATIONS:
        return ("annotations (description, instance, clamp, deterministic) go after a variable's header "
                "and before its prior/cpt/function/sensor; a file's or module's description comes first")
    if kind in _HEADERS:
        return "header statements (iswhm, model, description, tolerance, telemetry_bits, import) come before all declarations"
    return _DEFAULT_HINT


def _caret(text: str, line: int, col: int) -> str:
    lines = text.split("\n")
    src = lines[line - 1] if 1 <= line <= len(lines) else ""
    return f"\n    {src}\n    {' ' * max(col - 1, 0)}^"


def syntax_error(exc: UnexpectedInput, text: str, path: str) -> SpecError:
    token = getattr(exc, "token", None)
    at_end = isinstance(exc, UnexpectedEOF) or (isinstance(token, Token) and token.type == "$END") \
        or exc.line in (None, -1)
    expected = getattr(exc, "accepts", None) or getattr(exc, "expected", None) or getattr(exc, "allowed", None)
    if at_end:
        line, col = _end_position(text.rstrip())
        found, context = "unexpected end of file", _caret(text, line, col)
    else:
        line, col = exc.line, exc.column
        if isinstance(exc, UnexpectedCharacters):
            char = text[exc.pos_in_stream] if 0 <= exc.pos_in_stream < len(text) else ""
            found = f"unexpected character {char!r}"
            if char == '"':
                found += " (a string that is not closed on its line?)"
            expected = None  # the lexer's list is per state and misleading here
        else:
            found = f"unexpected {_describe_token(token)}" if isinstance(token, Token) else "syntax error"
        context = "\n" + "\n".join("    " + ln for ln in exc.get_context(text).rstrip("\n").split("\n"))
    message = f"syntax error: {found}{_describe_expected(expected)}{context}"
    return SpecError.at("E110", message, Span(path, line, col), _hint(None if at_end else token, expected))
