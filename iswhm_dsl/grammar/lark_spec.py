"""The .iswhm front-end: compact spec text -> the same document tree the YAML front-end builds.

The grammar lives in ``iswhm.lark`` (LALR(1), contextual lexer, built once per process). A
transformer with one method per rule turns lark's parse tree into :class:`DMap` / :class:`DSeq` /
:class:`DScalar` nodes whose spans come from ``propagate_positions``; scalars keep their text so
numbers stay exact. Lark's exceptions become :class:`SpecError` E110 at one boundary
(:func:`parse_doc`); errors raised inside the transformer are unwrapped from ``VisitError``.
Elaboration (modules, templates, rules, imports) is shared with YAML: :func:`parse` hands the tree
to :func:`iswhm_dsl.grammar.elaborate.passes.elaborate`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, VisitError
from lark.visitors import Transformer_NonRecursive, v_args

from iswhm_dsl.errors import IswhmError, Span, SpecError
from iswhm_dsl.grammar.document import DMap, DNode, DScalar, DSeq

GRAMMAR_PATH = Path(__file__).with_name("iswhm.lark")
MAX_DEPTH = 100  # same nesting bound as the YAML front-end
MAX_CHARS = 64 * 1024 * 1024  # read_text already bounds files; this bounds direct calls

_PARSER: Lark | None = None


def parser() -> Lark:
    """The LALR parser for ``iswhm.lark``, built on first use and then shared."""
    global _PARSER
    if _PARSER is None:
        _PARSER = Lark(GRAMMAR_PATH.read_text(encoding="utf-8"), parser="lalr", lexer="contextual",
                       propagate_positions=True, maybe_placeholders=True)
    return _PARSER


# ---- quoted strings ---------------------------------------------------------------------------
_ESCAPE = re.compile(r"\\(?:u([0-9A-Fa-f]{4})|U([0-9A-Fa-f]{8})|x([0-9A-Fa-f]{2})|(.))", re.S)
_SIMPLE_ESCAPES = {"\\": "\\", '"': '"', "n": "\n", "t": "\t", "r": "\r", "0": "\0", "/": "/"}


def unquote(token: str, span: Span) -> str:
    """The text of a ``"..."`` token: ``\\" \\\\ \\n \\t \\r \\0 \\/ \\xHH \\uHHHH \\UHHHHHHHH``."""
    body = token[1:-1]

    def one(m: re.Match) -> str:
        hex_text = m.group(1) or m.group(2) or m.group(3)
        if hex_text is not None:
            code = int(hex_text, 16)
            if code > 0x10FFFF:
                raise SpecError.at("E111", f"escape {m.group(0)!r} is beyond U+10FFFF", span)
            return chr(code)
        char = m.group(4)
        if char in _SIMPLE_ESCAPES:
            return _SIMPLE_ESCAPES[char]
        raise SpecError.at("E111", f"unknown escape {m.group(0)!r} in a quoted string", span,
                           'write \\\\ for a backslash and \\" for a quote')

    return _ESCAPE.sub(one, body) if "\\" in body else body


# ---- spans ------------------------------------------------------------------------------------
def _token_span(path: str, tok: Token) -> Span:
    return Span(path, tok.line or 0, tok.column or 0, tok.end_line or 0, tok.end_column or 0)


def _meta_span(path: str, meta) -> Span:
    if getattr(meta, "empty", True):
        return Span(path)
    return Span(path, meta.line, meta.column, meta.end_line, meta.end_column)


@dataclass
class _Part:
    """One key of a mapping being built; ``section`` names the sub-mapping it belongs to, if any."""

    key: str
    node: DNode
    key_span: Span
    section: str | None = None


@dataclass
class _Cond:
    """A flight-rule condition rebuilt as text for the shared condition parser.

    ``start``/``end`` delimit its source; ``literal`` marks a condition given as one quoted string.
    """

    text: str
    span: Span
    depth: int
    start: int = 0
    end: int = 0
    literal: bool = False


# Plain state words of the condition language (iswhm_dsl/grammar/conditions.py); others get quotes.
_PLAIN_COND_STATE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\[\]+\-]*\Z")


def _collect(parts: list[_Part], span: Span, what: str) -> DMap:
    """A mapping from parts, in order; a key twice is E105; sectioned parts go into sub-mappings."""
    out = DMap({}, span, {})
    for part in parts:
        target = out
        if part.section is not None:
            section = out.items.get(part.section)
            if section is None:
                section = DMap({}, part.node.span, {})
                out.items[part.section] = section
                out.keys[part.section] = part.key_span
            assert isinstance(section, DMap)
            target = section
        if part.key in target.items:
            first = target.keys[part.key]
            where = f" (first at line {first.line})" if first.line > 0 else ""
            name = f"{part.section[:-1]} " if part.section else ""
            raise SpecError.at("E105", f"duplicate {name}{part.key!r} in {what}{where}", part.key_span,
                               "each name may be declared once in a scope")
        target.items[part.key] = part.node
        target.keys[part.key] = part.key_span
    return out


@v_args(meta=True)
class _ToDocument(Transformer_NonRecursive):
    """Parse tree -> document tree; one method per grammar rule, bottom-up without recursion."""

    def __init__(self, path: str, text: str) -> None:
        super().__init__()
        self.path, self.text = path, text
        self.depth: dict[int, int] = {}  # id(container node) -> nesting depth

    # ---- helpers ---------------------------------------------------------------------------
    def _span(self, meta) -> Span:
        return _meta_span(self.path, meta)

    def _scalar(self, tok: Token) -> DScalar:
        span = _token_span(self.path, tok)
        if tok.type == "STRING":
            return DScalar(unquote(str(tok), span), span, quoted=True)
        return DScalar(str(tok), span)

    def _nest(self, node: DNode, children: list) -> DNode:
        depth = 1 + max((self.depth.get(id(c), 0) for c in children), default=0)
        if depth > MAX_DEPTH:
            raise SpecError.at("E112", f"nesting deeper than {MAX_DEPTH} levels", node.span,
                               "specs need no deeply nested lists or mappings")
        self.depth[id(node)] = depth
        return node

    @staticmethod
    def _present(children: list) -> list:
        return [c for c in children if c is not None]

    # ---- top level ---------------------------------------------------------------------------
    def start(self, meta, children):
        return _collect(children, Span(self.path, 1, 1), "the spec")

    def version(self, meta, children):
        return _Part("iswhm", self._scalar(children[0]), self._span(meta))

    def model_name(self, meta, children):
        return _Part("model", children[0], self._span(meta))

    def description(self, meta, children):
        return _Part("description", self._scalar(children[0]), self._span(meta))

    def tolerance(self, meta, children):
        return _Part("tolerance", self._scalar(children[0]), self._span(meta))

    def telemetry_bits(self, meta, children):
        return _Part("telemetry_bits", self._scalar(children[0]), self._span(meta))

    def import_(self, meta, children):
        path_tok, alias = children
        return _Part(alias.text, self._scalar(path_tok), alias.span, "import")

    # ---- modules ---------------------------------------------------------------------------
    def module(self, meta, children):
        name, params, ports, description, *items = children
        parts = [p for p in (params, ports, description) if p is not None] + items
        body = _collect(parts, self._span(meta), f"module {name.text!r}")
        return _Part(name.text, body, name.span, "modules")

    def params(self, meta, children):
        if not self._present(children):
            return None  # `name()` is the same as no parameter list
        node = _collect(self._present(children), self._span(meta), "the parameters")
        return _Part("params", node, self._span(meta))

    def param(self, meta, children):
        name, default = children
        if default is None:
            default = DScalar("null", name.span)
        return _Part(name.text, default, name.span)

    def ports(self, meta, children):
        return _Part("ports", DSeq(self._present(children), self._span(meta)), self._span(meta))

    # ---- variables -------------------------------------------------------------------------
    def variable(self, meta, children):
        name, *rest = children
        parts = []
        for c in self._present(rest):
            if isinstance(c, DMap):  # a bare keyed table after `given`
                c = _Part("cpt", c, c.span)
            parts.append(c)
        body = _collect(parts, self._span(meta), f"variable {name.text!r}")
        return _Part(name.text, body, name.span, "variables")

    def kind(self, meta, children):
        return _Part("kind", children[0], self._span(meta))

    def states(self, meta, children):
        return _Part("states", DSeq(self._present(children), self._span(meta)), self._span(meta))

    def states_param(self, meta, children):
        return _Part("states", self._scalar(children[0]), self._span(meta))

    def parents(self, meta, children):
        return _Part("parents", DSeq(children, self._span(meta)), self._span(meta))

    def instance_of(self, meta, children):
        return _Part("instance", children[0], self._span(meta))

    def clamp(self, meta, children):
        return _Part("clamp", children[0], self._span(meta))

    def deterministic(self, meta, children):
        flag = self._present(children)
        value = self._scalar(flag[0]) if flag else DScalar("true", self._span(meta))
        return _Part("deterministic", value, self._span(meta))

    # evidence mapping (grammar/evidence.py): the same keys as YAML's `evidence:` mapping
    def evidence(self, meta, children):
        signal, window, thresholds, hysteresis, states = children
        parts = [_Part("signal", signal, signal.span)]
        if window is not None:
            parts.append(window)
        parts.append(_Part("thresholds", thresholds, thresholds.span))
        parts.extend(p for p in (hysteresis, states) if p is not None)
        return _Part("evidence", _collect(parts, self._span(meta), "the evidence mapping"), self._span(meta))

    def _ev_window(self, op: str, meta, children) -> _Part:
        span = self._span(meta)
        node = DMap({op: self._scalar(children[0])}, span, {op: span})
        return _Part("window", node, span)

    def ev_avg(self, meta, children):
        return self._ev_window("avg", meta, children)

    def ev_min(self, meta, children):
        return self._ev_window("min", meta, children)

    def ev_max(self, meta, children):
        return self._ev_window("max", meta, children)

    def ev_rate(self, meta, children):
        return self._ev_window("rate", meta, children)

    def ev_count(self, meta, children):
        return self._ev_window("count", meta, children)

    def ev_hysteresis(self, meta, children):
        return _Part("hysteresis", self._scalar(children[0]), self._span(meta))

    def ev_states(self, meta, children):
        return _Part("states", DSeq(self._present(children), self._span(meta)), self._span(meta))

    def prior(self, meta, children):
        return _Part("prior", children[0], self._span(meta))

    def cpt(self, meta, children):
        value = children[0]
        if isinstance(value, Token):
            value = self._scalar(value)
        return _Part("cpt", value, self._span(meta))

    def keyed_cpt(self, meta, children):
        return _collect(children, self._span(meta), "the CPT")

    def cpt_entry(self, meta, children):
        key, row = children
        return _Part(key.text, row, key.span)

    def row_list(self, meta, children):
        rows = [self._scalar(c) if isinstance(c, Token) else c for c in self._present(children)]
        return DSeq(rows, self._span(meta))

    def bracket_row(self, meta, children):
        return DSeq([self._scalar(t) for t in self._present(children)], self._span(meta))

    def bare_row(self, meta, children):
        if len(children) == 1 and children[0].type == "SUBST":
            return self._scalar(children[0])  # `${row}`: the argument is the whole row
        return DSeq([self._scalar(t) for t in children], self._span(meta))

    def key(self, meta, children):
        text = ", ".join(self._scalar(t).text for t in children)
        return DScalar(text, self._span(meta), quoted=True)

    def function(self, meta, children):
        value = children[0]
        if isinstance(value, Token):
            value = self._scalar(value)
        return _Part("function", value, self._span(meta))

    def function_table(self, meta, children):
        return _collect(children, self._span(meta), "the function table")

    def function_entry(self, meta, children):
        key, state = children
        return _Part(key.text, state, key.span)

    def sensor(self, meta, children):
        return self._mapping_or_param("sensor", meta, children, "the sensor template")

    def reads(self, meta, children):
        return _Part("reads", children[0], self._span(meta))

    def health(self, meta, children):
        return _Part("health", children[0], self._span(meta))

    def noise(self, meta, children):
        return _Part("noise", self._scalar(children[0]), self._span(meta))

    def _mapping_or_param(self, key: str, meta, children, what: str) -> _Part:
        if len(children) == 1 and isinstance(children[0], Token):  # a `${param}` for the whole mapping
            return _Part(key, self._scalar(children[0]), self._span(meta))
        return _Part(key, _collect(self._present(children), self._span(meta), what), self._span(meta))

    def state_map(self, meta, children):
        return self._mapping_or_param("map", meta, children, "the sensor map")

    def map_pair(self, meta, children):
        key, value = children
        return _Part(key.text, value, key.span)

    def faulty(self, meta, children):
        return self._mapping_or_param("faulty", meta, children, "the faulty modes")

    def faulty_pair(self, meta, children):
        key, word, state = children
        if state is None:
            value = word
        else:  # `stuck STATE`
            value = DScalar(f"{word.text} {state.text}", Span(self.path, word.span.line, word.span.col,
                                                                 state.span.end_line, state.span.end_col))
        return _Part(key.text, value, key.span)

    # ---- instances -------------------------------------------------------------------------
    def instance(self, meta, children):
        name, description, module, *rest = children
        module_part = _Part("module", module, module.span)
        parts = self._present([description, module_part] + rest)
        body = _collect(parts, self._span(meta), f"instance {name.text!r}")
        return _Part(name.text, body, name.span, "instances")

    def args(self, meta, children):
        if not self._present(children):
            return None
        return _Part("args", _collect(self._present(children), self._span(meta), "the arguments"),
                     self._span(meta))

    def arg(self, meta, children):
        name, value = children
        return _Part(name.text, value, name.span)

    def bindings(self, meta, children):
        if not self._present(children):
            return None
        return _Part("ports", _collect(self._present(children), self._span(meta), "the port bindings"),
                     self._span(meta))

    def binding(self, meta, children):
        port, target = children
        return _Part(port.text, target, port.span)

    def count(self, meta, children):
        return _Part("count", self._scalar(children[0]), self._span(meta))

    # ---- flight rules ----------------------------------------------------------------------
    def rule(self, meta, children):
        name, *parts = children
        flat: list[_Part] = []
        for p in parts:
            flat.extend(p if isinstance(p, list) else [p])
        body = _collect(flat, self._span(meta), f"rule {name.text!r}")
        return _Part(name.text, body, name.span, "rules")

    def weight(self, meta, children):
        return _Part("weight", self._scalar(children[0]), self._span(meta))

    def _cond_part(self, key: str, cond: _Cond) -> _Part:
        """The condition as a scalar. A bare condition on one line keeps its source text, so the
        condition parser's column offsets land exactly; otherwise (line breaks, comments, escapes)
        the rebuilt canonical text is used."""
        if cond.literal:
            return _Part(key, DScalar(cond.text, cond.span, quoted=True), cond.span)
        source = self.text[cond.start:cond.end]
        if any(mark in source for mark in ("\n", "\r", "#", "//", "\\")):
            source = cond.text
        return _Part(key, DScalar(source, cond.span), cond.span)

    def if_then(self, meta, children):
        return [self._cond_part("if", children[0]), self._cond_part("then", children[1])]

    def then_only(self, meta, children):
        return [self._cond_part("then", children[0])]

    def _cond(self, text: str, meta, children: list) -> _Cond:
        depth = 1 + max((c.depth for c in children if isinstance(c, _Cond)), default=0)
        span = self._span(meta)
        if depth > MAX_DEPTH:
            raise SpecError.at("E112", f"condition nests deeper than {MAX_DEPTH} levels", span)
        return _Cond(text, span, depth, meta.start_pos, meta.end_pos)

    def cond_text(self, meta, children):
        scalar = self._scalar(children[0])
        return _Cond(scalar.text, scalar.span, 0, literal=True)

    def comparison(self, meta, children):
        var, op, state = children
        text = state.text
        if state.quoted or not _PLAIN_COND_STATE.match(text) or text in ("and", "or", "not"):
            if '"' not in text:
                text = f'"{text}"'
            elif "'" not in text:
                text = f"'{text}'"
            else:
                raise SpecError.at("E113", f"state {state.text!r} holds both quote characters and cannot "
                                   "be named in a condition", state.span)
        return self._cond(f"{var} {op} {text}", meta, [])

    def negation(self, meta, children):
        return self._cond(f"not {children[0].text}", meta, children)

    def parenthesised(self, meta, children):
        return self._cond(f"({children[0].text})", meta, children)

    def cond_and(self, meta, children):
        return self._cond(" and ".join(c.text for c in children), meta, children)

    def cond_or(self, meta, children):
        return self._cond(" or ".join(c.text for c in children), meta, children)

    # ---- generic values --------------------------------------------------------------------
    def scalar(self, meta, children):
        return self._scalar(children[0])

    def list(self, meta, children):
        items = self._present(children)
        return self._nest(DSeq(items, self._span(meta)), items)

    def map(self, meta, children):
        items = self._present(children)
        node = _collect(items, self._span(meta), "the mapping")
        return self._nest(node, [p.node for p in items])

    def map_item(self, meta, children):
        key, value = children
        return _Part(key.text, value, key.span)

    def name(self, meta, children):
        return self._scalar(children[0])

    def state(self, meta, children):
        return self._scalar(children[0])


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


def _syntax_error(exc: UnexpectedInput, text: str, path: str) -> SpecError:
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


def parse_doc(text: str, path: str) -> DMap:
    """.iswhm text -> the document's top-level mapping (the same tree YAML gives)."""
    if len(text) > MAX_CHARS:
        raise SpecError.at("E114", f".iswhm document is {len(text)} characters, over the limit of "
                           f"{MAX_CHARS}", Span(path), "split it into files that import each other")
    try:
        tree = parser().parse(text)
        return _ToDocument(path, text).transform(tree)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, path) from None
    except VisitError as exc:
        if isinstance(exc.orig_exc, IswhmError):
            raise exc.orig_exc from None
        raise


def parse(text: str, path: str):
    """.iswhm text -> flat :class:`~iswhm_dsl.model.Model` (modules, templates and rules expanded)."""
    from iswhm_dsl.grammar.elaborate.passes import elaborate

    return elaborate(parse_doc(text, path), path)


def write(model) -> str:
    """Model -> .iswhm text such that ``parse(write(m)) == m``."""
    from iswhm_dsl.grammar.iswhm_writer import write as _write

    return _write(model)
