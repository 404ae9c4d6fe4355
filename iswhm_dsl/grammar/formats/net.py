"""Read and write Hugin ``.net`` files (the ``net { }`` form and the ``class NAME { }`` form).

Reading: ``node`` blocks (``discrete`` chance nodes; ``states = ("a" "b");`` or numbered
``state_values``), ``potential (X | A B)`` blocks whose ``data`` lists rows with the first parent
slowest and the child fastest (any nesting of parentheses), ``%`` comments. Continuous, decision,
utility and function nodes and ``model_data`` expressions are refused (E311).
Writing: our metadata become node attributes ``iswhm_kind = "HEALTH";`` (and ``iswhm_instance``,
``iswhm_clamp``, ``iswhm_deterministic``, ``iswhm_description``); a name that is not a Hugin identifier
is written as one (``acc[2]`` -> ``acc_2_``) with the real name kept in ``iswhm_name``.
"""
from __future__ import annotations

import math
import re
from fractions import Fraction

from iswhm_dsl.errors import Diagnostic, Span, SpecError
from iswhm_dsl.grammar.formats import _common as c
from iswhm_dsl.grammar.formats import _peer
from iswhm_dsl.grammar.formats._tokens import compile_lexer, string_value, tokens
from iswhm_dsl.model import Model, Variable

SYNTAX = "E302"
_LEXER = compile_lexer(r"%[^\n]*", "{}()=;|", r'[^\s{}()=;|"%]+')
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_UNSUPPORTED = {"continuous", "decision", "utility", "function", "instance", "temporal"}
MAX_DEPTH = 64


class _Parser:
    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.lines = c.Lines(text, path)
        self._next = tokens(_LEXER, text, self.lines, SYNTAX, "a .net file").__next__
        self.kind, self.text, self.pos = self._next()
        self.notes: list[Diagnostic] = []
        self.network = ""
        self.net_meta: dict = {}
        self.nodes: dict[str, dict] = {}  # Hugin identifier -> Variable fields
        self.potentials: dict[str, tuple] = {}  # child id -> (parent ids, parent spans, data, spans)

    def advance(self) -> None:
        self.kind, self.text, self.pos = self._next()

    def here(self) -> Span:
        return self.lines.span(self.pos) if self.pos >= 0 else self.lines.end()

    def fail(self, message: str, hint: str = "") -> SpecError:
        got = "end of file" if self.kind == "eof" else repr(self.text)
        return SpecError.at(SYNTAX, f"{message}, found {got}", self.here(), hint)

    def at(self, ch: str) -> bool:
        return self.kind == "punct" and self.text == ch

    def punct(self, ch: str) -> None:
        if not self.at(ch):
            raise self.fail(f"expected {ch!r}")
        self.advance()

    def word(self, what: str) -> tuple[str, Span]:
        if self.kind != "word":
            raise self.fail(f"expected {what}")
        text, span = self.text, self.here()
        self.advance()
        return text, span

    # ---- attribute values: string | number | word | ( value* ) --------------------------------
    def value(self) -> object:
        """A value as a str (quoted text), ('word', text) or a list; iterative, depth-bounded."""
        if not self.at("("):
            return self.scalar()
        stack: list[list] = [[]]
        self.advance()
        while stack:
            if self.at("("):
                if len(stack) >= MAX_DEPTH:
                    raise self.fail(f"lists nest deeper than {MAX_DEPTH}")
                stack.append([])
                self.advance()
            elif self.at(")"):
                done = stack.pop()
                self.advance()
                if not stack:
                    return done
                stack[-1].append(done)
            else:
                stack[-1].append(self.scalar())
        raise AssertionError("unreachable")

    def scalar(self) -> object:
        if self.kind == "string":
            text = string_value(self.text)
        elif self.kind == "word":
            text = ("word", self.text, self.pos)
        else:
            raise self.fail("expected a value")
        self.advance()
        return text

    def attributes(self, owner: str) -> dict[str, tuple[object, Span]]:
        """``name = value ;`` pairs up to the closing ``}`` (consumed). Nested blocks are refused."""
        out: dict[str, tuple[object, Span]] = {}
        while not self.at("}"):
            key, span = self.word(f"an attribute name or '}}' in {owner}")
            if self.at("{"):
                raise SpecError.at("E311", f"{key!r} blocks are not supported inside {owner}", span)
            self.punct("=")
            out[key] = (self.value(), span)
            self.punct(";")
        self.advance()
        return out

    # ---- top level -----------------------------------------------------------------------------
    def parse(self) -> None:
        depth = 0  # inside a class block
        while self.kind != "eof" or depth:
            if self.at("}") and depth:
                depth -= 1
                self.advance()
                continue
            if self.at(";"):
                self.advance()
                continue
            if self.kind == "eof":
                raise self.fail("expected '}' to close the class block")
            word, span = self.word("'net', 'class', 'node' or 'potential'")
            low = word.lower()
            if low == "net":
                self.punct("{")
                attrs = self.attributes("the net block")
                for key in ("iswhm_network", "iswhm_description", "iswhm_telemetry_bits"):
                    if key in attrs:
                        _peer.apply_network_meta(self.net_meta, key, _text(attrs[key]), attrs[key][1], SYNTAX)
                self.network = self.network or _text(attrs.get("name"))
            elif low == "class":
                if depth:
                    raise SpecError.at("E311", "nested classes are not supported", span)
                name, _ = self.word("a class name")
                self.network = self.network or name
                self.punct("{")
                depth += 1
            elif low == "potential":
                self.parse_potential()
            elif low in ("node", "discrete", "chance"):
                while self.kind == "word" and self.text.lower() in ("discrete", "chance", "node"):
                    self.advance()
                self.parse_node(span)
            elif low in _UNSUPPORTED:
                raise SpecError.at("E311", f"{low} nodes are not supported (only discrete chance nodes)", span,
                                   "iswhm models are Bayesian networks of discrete variables")
            elif depth and (self.at("=")):
                self.advance()
                self.value()
                self.punct(";")
            else:
                raise SpecError.at(SYNTAX, f"expected 'net', 'class', 'node' or 'potential', found {word!r}",
                                   span)

    def parse_node(self, keyword_span: Span) -> None:
        ident, span = self.word("a node name")
        if ident in self.nodes:
            raise SpecError.at("E307", f"node {ident!r} is declared twice (first at {self.nodes[ident]['span']})",
                               span)
        self.punct("{")
        attrs = self.attributes(f"node {ident!r}")
        fields: dict = {"span": span}
        name = c.unpct(_text(attrs.get("iswhm_name")), span, SYNTAX) or ident
        fields["name"] = c.clean_name(name, "node", span, self.notes)
        states_value = attrs.get("states") or attrs.get("state_values")
        if states_value is None:
            raise SpecError.at(SYNTAX, f"node {ident!r} has no 'states = (...);' attribute", span)
        raw, sspan = states_value
        if not isinstance(raw, list) or any(isinstance(s, list) for s in raw):
            raise SpecError.at(SYNTAX, f"states of node {ident!r} must be a flat list of strings", sspan)
        fields["states"] = tuple(c.clean_name(_text((s, sspan)), f"state of {ident!r}", sspan, self.notes)
                                 for s in raw)
        extra = {}
        for key, (value, vspan) in attrs.items():
            if key.startswith("iswhm_") and key not in ("iswhm_name", "iswhm_network"):
                text = _text((value, vspan))
                if key in ("iswhm_kind", "iswhm_deterministic"):
                    c.apply_meta(fields, key[len("iswhm_"):], text, vspan, SYNTAX)
                elif not _peer.apply_peer_meta(fields, key, text, vspan, SYNTAX) or key not in _peer.PEER_KEYS + (
                        "iswhm_instance", "iswhm_clamp", "iswhm_description"):
                    raise SpecError.at(SYNTAX, f"unknown attribute {key!r}", vspan,
                                       "iswhm_ attributes are " + ", ".join(k[6:] for k in _peer.PEER_KEYS))
            elif key == "label" and isinstance(value, str):
                extra["label"] = value
        fields.setdefault("attrs", {}).update(extra)
        self.nodes[ident] = fields

    def parse_potential(self) -> None:
        self.punct("(")
        head, head_span = self.word("the node of the potential")
        parents, parent_spans, bar = [], [], False
        while not self.at(")"):
            if self.at("|"):
                if bar:
                    raise self.fail("a potential has one '|'")
                bar = True
                self.advance()
                continue
            if not bar:
                raise SpecError.at("E311", "potentials over several nodes are not supported", self.here(),
                                   "write one potential (X | parents) per node")
            p, s = self.word("a parent name")
            parents.append(p)
            parent_spans.append(s)
        self.advance()
        if head in self.potentials:
            raise SpecError.at("E307", f"node {head!r} has two potentials (first at {self.potentials[head][4]})",
                               head_span)
        self.punct("{")
        attrs = self.attributes(f"the potential of {head!r}")
        if "data" not in attrs:
            if "model_data" in attrs:
                raise SpecError.at("E311", f"the potential of {head!r} uses model_data expressions", head_span,
                                   "expand them to a data table in Hugin before exporting")
            raise SpecError.at("E308", f"the potential of {head!r} has no data", head_span)
        data, dspan = attrs["data"]
        self.potentials[head] = (parents, parent_spans, data, dspan, head_span)

    # ---- resolution ----------------------------------------------------------------------------
    def model(self) -> Model:
        for head, (parents, pspans, _, _, hspan) in self.potentials.items():
            if head not in self.nodes:
                raise SpecError.at("E305", f"potential for undeclared node {head!r}", hspan)
            for p, s in zip(parents, pspans):
                if p not in self.nodes:
                    raise SpecError.at("E305", f"parent {p!r} of {head!r} is not a declared node", s)
        variables = []
        for ident, fields in self.nodes.items():
            if ident not in self.potentials:
                raise SpecError.at("E308", f"node {ident!r} has no potential", fields["span"],
                                   f"add 'potential ({ident} | ...) {{ data = (...); }}'")
            parents, _, data, dspan, _ = self.potentials[ident]
            card = len(fields["states"])
            n_rows = math.prod(len(self.nodes[p]["states"]) for p in parents)
            if n_rows * card > c.MAX_CELLS:
                raise SpecError.at("E313", f"potential of {ident!r} is too large ({n_rows * card} entries)",
                                   dspan)
            values, offsets = _flatten_numbers(data, dspan)
            if len(values) != n_rows * card:
                raise SpecError.at("E306", f"data of {ident!r} has {len(values)} numbers; {card} states x "
                                   f"{n_rows} parent configurations need {n_rows * card}", dspan)
            cpt = tuple(tuple(values[r * card:(r + 1) * card]) for r in range(n_rows))
            names = tuple(self.nodes[p]["name"] for p in parents)
            spans = tuple(self.lines.span(offsets[r * card]) if offsets[r * card] >= 0 else dspan
                          for r in range(n_rows))
            variables.append(Variable(parents=names, cpt=cpt, row_spans=spans, **fields))
        return _peer.finish(variables, self.network, self.path, self.notes, SYNTAX, self.net_meta)


def _text(entry) -> str:
    """A scalar attribute value as text ('' when absent)."""
    if entry is None:
        return ""
    value = entry[0]
    if isinstance(value, tuple):
        return value[1]
    if isinstance(value, str):
        return value
    raise SpecError.at(SYNTAX, "expected a string or a word, not a list", entry[1])


def _flatten_numbers(data, span: Span) -> tuple[list[Fraction], list[int]]:
    """The numbers of a (nested) data list in order, with the text offset of each (-1 if unknown)."""
    out: list[Fraction] = []
    offsets: list[int] = []
    stack = [iter(data if isinstance(data, list) else [data])]
    while stack:
        item = next(stack[-1], None)
        if item is None:
            stack.pop()
        elif isinstance(item, list):
            stack.append(iter(item))
        elif isinstance(item, str):     # a quoted string: text, even when it reads as a number
            raise SpecError.at("E310", f"the string {item[:40]!r} in data is not a number", span,
                               "write the numbers without quotes")
        else:
            text = item[1]
            value = c.number_or_none(text)
            if value is None:
                raise SpecError.at("E310", f"{text[:40]!r} in data is not a number", span)
            out.append(value)
            offsets.append(item[2])
    return out, offsets


def parse(text: str, path: str) -> Model:
    """Parse Hugin .net text into a Model (not yet checked; the loader checks it)."""
    parser = _Parser(text, path)
    parser.parse()
    return parser.model()


# ---- writing ---------------------------------------------------------------------------------------
def identifiers(model: Model) -> dict[str, str]:
    """Variable name -> Hugin identifier: the name itself when it is one, else a unique sanitised form."""
    taken = {v.name for v in model.variables if _IDENT.fullmatch(v.name) and v.name.lower() not in c.RESERVED}
    out: dict[str, str] = {}
    for v in model.variables:
        if _IDENT.fullmatch(v.name) and v.name.lower() not in c.RESERVED:
            out[v.name] = v.name
            continue
        base = re.sub(r"[^A-Za-z0-9_]", "_", v.name)
        if not base or not (base[0].isalpha() or base[0] == "_") or base.lower() in c.RESERVED:
            base = "n_" + base
        ident, k = base, 2
        while ident in taken:
            ident, k = f"{base}_{k}", k + 1
        taken.add(ident)
        out[v.name] = ident
    return out


def _data(model: Model, var: Variable, rows: list[list[str]]) -> str:
    """``( ... )`` with one group per first-parent state, ..., one row per configuration."""
    cards = [model[p].card for p in var.parents]
    if not cards:
        return "(" + " ".join(rows[0]) + ")" if rows else "()"
    parts = ["("]
    for r, row in enumerate(rows):
        digits, rest = [], r
        for card in reversed(cards):
            digits.append(rest % card)
            rest //= card
        digits.reverse()
        opens = sum(1 for j in range(1, len(cards)) if all(d == 0 for d in digits[j:]))
        closes = sum(1 for j in range(1, len(cards)) if all(d == cards[i] - 1 for i, d in enumerate(digits)
                                                            if i >= j))
        indent = "\n         " if r else ""
        parts.append(indent + "(" * opens + "(" + " ".join(row) + ")" + ")" * closes)
    parts.append(")")
    return "".join(parts)


def write(model: Model, decimal_digits: int | None = None) -> str:
    """Hugin .net text that pgmpy and pyAgrum read: identifiers for node names, peer-safe state names,
    shortest float decimals; iswhm's exact values, real names and metadata as ``iswhm_*`` attributes
    (percent-encoded text, no backslash escapes)."""
    from iswhm_dsl.grammar.formats.bif import cells

    ids = identifiers(model)
    cache: dict = {}
    out = ["% written by iswhm: decimals for every reader; exact values and metadata are iswhm_* attributes",
           "net", "{"]
    out += [f'    {key} = "{value}";' for key, value in _peer.network_meta(model, "")]
    out.append("}")
    tables = {}
    for var in model.variables:
        texts, exact = cells(var, c.rows_to_write(var), decimal_digits, cache)
        tables[var.name] = texts
        states = c.peer_names(var.states, c.PEER_STATE)
        out += ["", f"node {ids[var.name]}", "{", f'    label = "{c.pct(var.name)}";',
                "    states = (" + " ".join(f'"{s}"' for s in states) + ");"]
        pairs = _peer.peer_meta(var, states, ids[var.name])
        if exact:
            pairs.append(("iswhm_exact", exact))
        for key, value in pairs:
            key = key if key.startswith("iswhm_") else "iswhm_" + key
            out.append(f'    {key} = "{value}";')
        out.append("}")
    for var in model.variables:
        head = ids[var.name] + " |" + "".join(" " + ids[p] for p in var.parents)
        out += ["", f"potential ({head})", "{", f"    data = {_data(model, var, tables[var.name])};", "}"]
    return "\n".join(out) + "\n"


def losses(model: Model) -> list:
    """The W332 warning ``iswhm convert`` prints when Hugin .net cannot hold part of ``model`` (empty when it holds all)."""
    return _peer.losses(model, "Hugin .net")
