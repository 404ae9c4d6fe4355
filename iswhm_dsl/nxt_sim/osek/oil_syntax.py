"""OIL syntax: the tokenizer and the generic object tree of an nxtOSEK OIL file (no meaning attached).

Tolerant of what real samples contain: ``#include`` lines, ``/* */`` and ``//`` comments,
``OIL_VERSION``, whole ``IMPLEMENTATION`` blocks (skipped), descriptions (``: "text"``), hex numbers,
a missing ``;`` after ``}``, and C text after the CPU block (ignored with a warning W607). Syntax
errors are :class:`SpecError` E600, E601 and E607 with the path:line:col of the offending token;
:mod:`iswhm_dsl.nxt_sim.osek.oil` gives the tree its meaning.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from iswhm_dsl.errors import Diagnostic, Span, SpecError, warning

# ---------------------------------------------------------------------------------------------
# Tokens


@dataclass(frozen=True)
class Token:
    kind: str  # IDENT NUMBER STRING PUNCT OTHER EOF
    text: str
    line: int
    col: int


_TOKEN_RE = re.compile(
    r"""
    (?P<ws>[ \t\f\v]+)
  | (?P<nl>\n)
  | (?P<lcomment>//[^\n]*)
  | (?P<bcomment>/\*)
  | (?P<directive>\#[^\n]*)
  | (?P<string>")
  | (?P<number>0[xX][0-9a-fA-F]+|[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)
  | (?P<ident>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<punct>[{}=;:\[\],.])
  | (?P<other>.)
    """,
    re.VERBOSE,
)


def tokenize(text: str, path: str) -> tuple[list[Token], list[Diagnostic]]:
    """Tokens of an OIL text with 1-based line/column; comments and # lines are dropped."""
    tokens: list[Token] = []
    notes: list[Diagnostic] = []
    pos, line, line_start, n = 0, 1, 0, len(text)
    while pos < n:
        m = _TOKEN_RE.match(text, pos)
        assert m is not None  # the "other" alternative matches any character
        kind = m.lastgroup
        col = pos - line_start + 1
        if kind == "nl":
            line += 1
            line_start = m.end()
            pos = m.end()
            continue
        if kind in ("ws", "lcomment"):
            pos = m.end()
            continue
        if kind == "directive":
            if col != 1 and text[line_start:pos].strip():
                raise SpecError.at("E600", "'#' is only allowed at the start of a line (#include)",
                                   Span(path, line, col))
            pos = m.end()
            continue
        if kind == "bcomment":
            end = text.find("*/", pos + 2)
            if end < 0:
                raise SpecError.at("E601", "comment '/*' is never closed", Span(path, line, col),
                                   "add '*/'")
            chunk = text[pos:end + 2]
            nls = chunk.count("\n")
            if nls:
                line += nls
                line_start = pos + chunk.rfind("\n") + 1
            pos = end + 2
            continue
        if kind == "string":
            end = pos + 1
            while end < n and text[end] != '"':
                if text[end] == "\n":
                    break
                end += 1
            if end >= n or text[end] != '"':
                raise SpecError.at("E601", "string is never closed on its line", Span(path, line, col),
                                   'add the closing \'"\'')
            tokens.append(Token("STRING", text[pos + 1:end], line, col))
            pos = end + 1
            continue
        tokens.append(Token(kind.upper(), m.group(), line, col))
        pos = m.end()
    tokens.append(Token("EOF", "", line, pos - line_start + 1))
    return tokens, notes


# ---------------------------------------------------------------------------------------------
# Generic tree: objects with parameters, parameters with optional sub-parameters


@dataclass
class Param:
    name: str
    value: str
    value_kind: str  # IDENT NUMBER STRING
    span: Span
    children: list["Param"] = field(default_factory=list)


@dataclass
class OilObject:
    kind: str
    name: str
    span: Span
    params: list[Param] = field(default_factory=list)


@dataclass
class OilTree:
    cpu_name: str
    cpu_span: Span
    objects: list[OilObject]
    version: str = ""
    warnings: list[Diagnostic] = field(default_factory=list)


class _Cursor:
    def __init__(self, tokens: list[Token], path: str):
        self.tokens, self.i, self.path = tokens, 0, path

    def peek(self, k: int = 0) -> Token:
        return self.tokens[min(self.i + k, len(self.tokens) - 1)]

    def next(self) -> Token:
        tok = self.peek()
        self.i = min(self.i + 1, len(self.tokens) - 1)
        return tok

    def span(self, tok: Token) -> Span:
        return Span(self.path, tok.line, tok.col)

    def fail(self, tok: Token, what: str, hint: str = "") -> SpecError:
        got = "end of file" if tok.kind == "EOF" else repr(tok.text)
        return SpecError.at("E600", f"expected {what}, found {got}", self.span(tok), hint)

    def expect_ident(self, what: str) -> Token:
        tok = self.next()
        if tok.kind != "IDENT":
            raise self.fail(tok, what)
        return tok

    def expect(self, text: str, hint: str = "") -> Token:
        tok = self.next()
        if tok.text != text or tok.kind not in ("PUNCT",):
            raise self.fail(tok, f"'{text}'", hint)
        return tok

    def at(self, text: str) -> bool:
        tok = self.peek()
        return tok.kind == "PUNCT" and tok.text == text

    def skip_description(self) -> None:
        if self.at(":"):
            self.next()
            tok = self.next()
            if tok.kind != "STRING":
                raise self.fail(tok, 'a description string after ":"')

    def end_item(self, hint: str) -> None:
        """An item ends with ';' (tolerated missing after a closing brace)."""
        self.skip_description()
        if self.at(";"):
            self.next()
            return
        raise self.fail(self.peek(), "';'", hint)

    def end_block(self) -> None:
        self.skip_description()
        if self.at(";"):
            self.next()

    def skip_balanced_block(self, opener: Token) -> None:
        """Skip from just after '{' to just after its matching '}' (used for IMPLEMENTATION)."""
        depth = 1
        while depth:
            tok = self.next()
            if tok.kind == "EOF":
                raise SpecError.at("E600", "block is never closed: missing '}'", self.span(opener))
            if tok.kind == "PUNCT" and tok.text == "{":
                depth += 1
            elif tok.kind == "PUNCT" and tok.text == "}":
                depth -= 1


def parse_tree(text: str, path: str) -> OilTree:
    """The generic object tree of an OIL file (no meaning attached yet)."""
    tokens, notes = tokenize(text, path)
    cur = _Cursor(tokens, path)
    warnings = list(notes)
    version = ""
    tree: OilTree | None = None
    while cur.peek().kind != "EOF":
        tok = cur.peek()
        if tok.kind == "IDENT" and tok.text == "OIL_VERSION":
            cur.next()
            cur.expect("=")
            v = cur.next()
            if v.kind != "STRING":
                raise cur.fail(v, 'a version string such as "2.5"')
            version = v.text
            cur.end_item("end OIL_VERSION with ';'")
        elif tok.kind == "IDENT" and tok.text == "IMPLEMENTATION":
            cur.next()
            cur.expect_ident("an implementation name")
            opener = cur.expect("{")
            cur.skip_balanced_block(opener)
            cur.end_block()
        elif tok.kind == "IDENT" and tok.text == "CPU" and tree is None:
            tree = _parse_cpu(cur)
            tree.version = version
        elif tree is not None:
            warnings.append(warning("W607", "text after the CPU block is not OIL and is ignored",
                                    cur.span(tok)))
            break
        else:
            raise cur.fail(tok, "OIL_VERSION, IMPLEMENTATION or CPU")
    if tree is None:
        raise SpecError.at("E607", "no CPU block: an OIL application is 'CPU name { ... };'",
                           Span(path, 1, 1))
    tree.warnings = warnings + tree.warnings
    return tree


MAX_NESTING = 16


def _parse_cpu(cur: _Cursor) -> OilTree:
    cpu_tok = cur.next()
    name = cur.expect_ident("the CPU name")
    cur.expect("{", "a CPU block reads 'CPU name { ... };'")
    tree = OilTree(name.text, cur.span(cpu_tok), [])
    # Explicit stack of open blocks: ("cpu", None) or ("params", list-to-fill, opener token).
    stack: list[tuple[str, list, Token]] = [("cpu", tree.objects, cpu_tok)]
    while stack:
        level, items, opener = stack[-1]
        tok = cur.peek()
        if tok.kind == "EOF":
            raise SpecError.at("E600", "block opened here is never closed: missing '}'",
                               cur.span(opener))
        if cur.at("}"):
            cur.next()
            stack.pop()
            cur.end_block()
            continue
        if cur.at(";"):  # stray empty statement, tolerated
            cur.next()
            continue
        if level == "cpu":
            kind = cur.expect_ident("an object such as TASK, ALARM, RESOURCE, COUNTER or '}'")
            oname = cur.expect_ident(f"the name of the {kind.text}")
            obj = OilObject(kind.text, oname.text, cur.span(oname))
            items.append(obj)
            if cur.at("{"):
                brace = cur.next()
                stack.append(("params", obj.params, brace))
            else:
                cur.end_item(f"end '{kind.text} {oname.text}' with ';' or give a '{{ ... }}' body")
            continue
        pname = cur.expect_ident("an attribute name or '}'")
        if cur.at("["):  # IMPLEMENTATION-style index, e.g. RESOURCE[] -- tolerated
            cur.next()
            cur.expect("]")
        cur.expect("=", f"an attribute reads '{pname.text} = value;'")
        val = cur.next()
        if val.kind not in ("IDENT", "NUMBER", "STRING"):
            raise cur.fail(val, f"a value for {pname.text}")
        param = Param(pname.text, val.text, val.kind, cur.span(pname))
        items.append(param)
        if cur.at("{") and len(stack) > MAX_NESTING:
            raise SpecError.at("E600", f"attributes nested deeper than {MAX_NESTING} levels",
                               cur.span(stack[1][2]), "OIL attributes nest a level or two")
        if cur.at("{"):
            brace = cur.next()
            stack.append(("params", param.children, brace))
        else:
            cur.end_item(f"end '{pname.text} = {val.text}' with ';'")
    return tree
