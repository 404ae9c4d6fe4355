"""Read and write the Bayesian Interchange Format (BIF 0.15, as pgmpy and the bnlearn repository use it).

Reading: ``network``, ``variable`` (``type discrete [ n ] { ... }``, ``property``) and ``probability``
blocks with explicit rows ``(a, b) p, q;``, ``default`` and ``table`` entries; ``//`` and ``/* */``
comments; ``,`` and ``|`` are separators; names may be quoted. Explicit rows override ``default`` or
``table`` regardless of order. A ``table`` lists the child's state slowest (as pgmpy reads it).
Writing: our metadata (kind, instance, clamp, ...) goes into ``property key = value;`` lines, so our
own models round-trip exactly; values are exact decimal (or ``p/q``) text.
"""
from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from fractions import Fraction

from iswhm_dsl.errors import Diagnostic, Span, SpecError
from iswhm_dsl.grammar.formats import _common as c
from iswhm_dsl.grammar.formats import _peer
from iswhm_dsl.grammar.formats._tokens import compile_lexer, string_value, tokens
from iswhm_dsl.model import Model, Variable

SYNTAX = "E301"
_WORD = r'(?:[^\s{}()\[\];,|"/]|/(?![/*]))+'
_LEXER = compile_lexer(r"//[^\n]*|/\*.*?\*/", "{}()[];,|", _WORD)
_BARE = re.compile(_WORD)
_COUNT = re.compile(r"[0-9]{1,9}")
_NUMBER_LIST = re.compile(r'([^;{}()\[\]"/|]*);')
_SEPARATORS = re.compile(r"[\s,]+")


@dataclass
class _Block:
    """A parsed ``probability`` block before it is checked against the declared variables."""

    child: str
    parents: list[str]
    span: Span
    parent_spans: list[Span]
    rows: list[tuple[tuple[str, ...], list[Fraction], Span]] = field(default_factory=list)
    default: tuple[list[Fraction], Span] | None = None
    table: tuple[list[Fraction], Span] | None = None


class _Parser:
    def __init__(self, text: str, path: str) -> None:
        self.path = path
        self.lines = c.Lines(text, path)
        self.source = text
        self.restart(0)
        self.notes: list[Diagnostic] = []
        self.network = ""
        self.declared: dict[str, dict] = {}  # name -> Variable fields
        self.net_meta: dict = {}  # iswhm_network, iswhm_description, iswhm_telemetry_bits
        self.blocks: dict[str, _Block] = {}

    # ---- token helpers -------------------------------------------------------------------------
    def advance(self) -> None:
        self.kind, self.text, self.pos = self._next()

    def restart(self, offset: int) -> None:
        """Continue tokenizing at ``offset`` (after a fast path consumed text directly)."""
        self._next = tokens(_LEXER, self.source, self.lines, SYNTAX, "BIF", offset).__next__
        self.advance()

    def here(self) -> Span:
        return self.lines.span(self.pos) if self.pos >= 0 else self.lines.end()

    def fail(self, message: str, hint: str = "") -> SpecError:
        got = "end of file" if self.kind == "eof" else repr(self.text)
        return SpecError.at(SYNTAX, f"{message}, found {got}", self.here(), hint)

    def punct(self, ch: str) -> None:
        if self.kind != "punct" or self.text != ch:
            raise self.fail(f"expected {ch!r}")
        self.advance()

    def at(self, ch: str) -> bool:
        return self.kind == "punct" and self.text == ch

    def name(self, what: str) -> tuple[str, Span]:
        if self.kind == "word":
            text = self.text
        elif self.kind == "string":
            text = string_value(self.text)
        else:
            raise self.fail(f"expected {what}")
        span = self.here()
        self.advance()
        return text, span

    def number(self) -> Fraction:
        value = c.number_or_none(self.text) if self.kind == "word" else None
        if value is None:
            if self.kind == "word":
                raise SpecError.at("E310", f"{self.text[:40]!r} is not a number", self.here(),
                                   "write decimals such as 0.25, 1e-5 or 1.0E-2")
            raise self.fail("expected a number")
        self.advance()
        return value

    def numbers(self) -> list[Fraction]:
        """Numbers separated by optional commas, up to and including the ``;``."""
        if self.kind == "word":
            # Fast path for the bulk of every file: a plain list of numbers up to ';' is split and
            # parsed directly; anything unusual (comments, bad numbers) takes the token path below.
            m = _NUMBER_LIST.match(self.source, self.pos)
            if m is not None:
                values = [c.number_or_none(w) for w in _SEPARATORS.split(m.group(1)) if w]
                if values and None not in values:
                    self.restart(m.end())
                    return values
        out = []
        while not self.at(";"):
            if self.at(","):
                self.advance()
                continue
            out.append(self.number())
        self.advance()
        return out

    def raw_until_semicolon(self, start: int, text: str) -> str:
        while not self.at(";"):
            if self.kind == "eof" or self.at("}"):
                raise self.fail("expected ';' to end the property")
            self.advance()
        raw = text[start:self.pos]
        self.advance()
        return raw

    # ---- blocks --------------------------------------------------------------------------------
    def parse(self, text: str) -> None:
        while self.kind != "eof":
            if self.at(";"):
                self.advance()
                continue
            word = self.text.lower() if self.kind == "word" else ""
            if word == "network":
                self.advance()
                self.parse_network(text)
            elif word == "variable":
                self.advance()
                self.parse_variable(text)
            elif word == "probability":
                self.advance()
                self.parse_probability(text)
            else:
                raise self.fail("expected a network, variable or probability block")

    def parse_network(self, text: str) -> None:
        parts = []
        while not self.at("{"):
            if self.kind not in ("word", "string"):
                raise self.fail("expected the network name and '{'")
            parts.append(self.name("network name")[0])
        self.advance()
        self.network = " ".join(parts)
        while not self.at("}"):
            if self.kind == "word" and self.text.lower() == "property":
                start = self.pos + len(self.text)
                pspan = self.here()
                self.advance()
                key, eq, value = self.raw_until_semicolon(start, text).strip().partition("=")
                if eq and key.strip().lower().startswith("iswhm_"):
                    _peer.apply_network_meta(self.net_meta, key, c.unquote(value, pspan, SYNTAX), pspan, SYNTAX)
            else:
                raise self.fail("expected 'property' or '}' in the network block")
        self.advance()

    def parse_variable(self, text: str) -> None:
        raw, span = self.name("a variable name")
        name = c.clean_name(raw, "variable", span, self.notes)
        if name in self.declared:
            first = self.declared[name]["span"]
            raise SpecError.at("E307", f"variable {name!r} is declared twice (first at {first})", span)
        self.punct("{")
        fields: dict = {"name": name, "span": span}
        props: dict[str, str] = {}
        while not self.at("}"):
            word = self.text.lower() if self.kind == "word" else ""
            if word == "type":
                self.advance()
                fields["states"] = self.parse_type(name)
            elif word == "property":
                start = self.pos + len(self.text)
                pspan = self.here()
                self.advance()
                raw = self.raw_until_semicolon(start, text).strip()
                if len(raw) > 1 and raw[0] == raw[-1] == '"':  # JavaBayes: property "key = value" ;
                    raw = string_value(raw)
                key, _, value = raw.partition("=")
                value = c.unquote(value, pspan, SYNTAX)
                if not _peer.apply_peer_meta(fields, key, value, pspan, SYNTAX):
                    props[key.strip()] = value
            else:
                raise self.fail(f"expected 'type', 'property' or '}}' in variable {name!r}")
        self.advance()
        if "states" not in fields:
            raise SpecError.at(SYNTAX, f"variable {name!r} has no 'type discrete [ n ] {{ ... }};' line",
                               span)
        fields.setdefault("attrs", {})
        if props:
            fields["attrs"]["bif_properties"] = props
        self.declared[name] = fields

    def parse_type(self, var: str) -> tuple[str, ...]:
        if not (self.kind == "word" and self.text.lower() == "discrete"):
            raise SpecError.at("E311", f"variable {var!r}: only 'type discrete' is supported", self.here())
        self.advance()
        self.punct("[")
        count_span = self.here()
        if self.kind != "word" or not _COUNT.fullmatch(self.text):
            raise self.fail("expected the number of states")
        count = int(self.text)
        self.advance()
        self.punct("]")
        self.punct("{")
        states = []
        while not self.at("}"):
            if self.at(","):
                self.advance()
                continue
            raw, span = self.name("a state name")
            states.append(c.clean_name(raw, f"state of {var!r}", span, self.notes))
        self.advance()
        self.punct(";")
        if count != len(states):
            raise SpecError.at("E306", f"variable {var!r} declares {count} states but lists {len(states)}",
                               count_span)
        return tuple(states)

    def parse_probability(self, text: str) -> None:
        self.punct("(")
        names: list[tuple[str, Span]] = []
        while not self.at(")"):
            if self.at("|") or self.at(","):
                self.advance()
                continue
            raw, span = self.name("a variable name")
            names.append((c.clean_name(raw, "variable", span, []), span))
        self.advance()
        if not names:
            raise self.fail("a probability block names its variable, e.g. 'probability ( X | A )'")
        (child, span), parents = names[0], names[1:]
        if child in self.blocks:
            first = self.blocks[child].span
            raise SpecError.at("E307", f"variable {child!r} has two probability blocks (first at {first})",
                               span, "merge them into one")
        block = _Block(child, [p for p, _ in parents], span, [s for _, s in parents])
        self.punct("{")
        while not self.at("}"):
            word = self.text.lower() if self.kind == "word" else ""
            entry_span = self.here()
            if self.at("("):
                self.advance()
                key = []
                while not self.at(")"):
                    if self.at(","):
                        self.advance()
                        continue
                    raw, _ = self.name("a parent state")
                    key.append(c.clean_name(raw, "state", None, []))
                self.advance()
                block.rows.append((tuple(key), self.numbers(), entry_span))
            elif word in ("table", "default"):
                self.advance()
                if getattr(block, word) is not None:
                    raise SpecError.at("E307", f"probability block of {child!r} has two '{word}' entries",
                                       entry_span)
                setattr(block, word, (self.numbers(), entry_span))
            elif word == "property":
                start = self.pos + len(self.text)
                self.advance()
                self.raw_until_semicolon(start, text)
            else:
                raise self.fail(f"expected '(', 'table', 'default' or '}}' in the probability of {child!r}")
        self.advance()
        self.blocks[child] = block

    # ---- resolution ----------------------------------------------------------------------------
    def model(self) -> Model:
        for child, block in self.blocks.items():
            if child not in self.declared:
                raise SpecError.at("E305", f"probability block for undeclared variable {child!r}", block.span,
                                   "declare it with a variable block")
            for p, s in zip(block.parents, block.parent_spans):
                if p not in self.declared:
                    raise SpecError.at("E305", f"parent {p!r} of {child!r} is not a declared variable", s)
        variables = []
        for name, fields in self.declared.items():
            block = self.blocks.get(name)
            if block is None:
                raise SpecError.at("E308", f"variable {name!r} has no probability block", fields["span"],
                                   f"add 'probability ( {name} ) {{ table ...; }}'")
            cpt, row_spans = self.cpt(fields, block)
            variables.append(Variable(parents=tuple(block.parents), cpt=cpt, row_spans=row_spans, **fields))
        return _peer.finish(variables, self.network, self.path, self.notes, SYNTAX, self.net_meta)

    def cpt(self, fields: dict, block: _Block) -> tuple[tuple, tuple]:
        name, card = fields["name"], len(fields["states"])
        parent_states = [self.declared[p]["states"] for p in block.parents]
        n_rows = math.prod(len(s) for s in parent_states)
        if n_rows * card > c.MAX_CELLS:
            raise SpecError.at("E313", f"CPT of {name!r} would have {n_rows * card} entries, over the limit "
                               f"of {c.MAX_CELLS}", block.span)
        rows: list = [None] * n_rows
        spans: list = [block.span] * n_rows
        if block.table is not None:
            values, span = block.table
            if len(values) != n_rows * card:
                raise SpecError.at("E306", f"table of {name!r} has {len(values)} values; its "
                                   f"{card} states x {n_rows} parent configurations need {n_rows * card}", span)
            rows = c.rows_from_child_major(values, card)
            spans = [span] * n_rows
        if block.default is not None:
            values, span = block.default
            if len(values) != card:
                raise SpecError.at("E306", f"default row of {name!r} has {len(values)} values; "
                                   f"{name!r} has {card} states", span)
            rows = [tuple(values)] * n_rows
            spans = [span] * n_rows
        if block.rows:
            index = {}
            for i, states in enumerate(parent_states):
                index[i] = {s: k for k, s in enumerate(states)}
            strides = [math.prod(len(s) for s in parent_states[i + 1:]) for i in range(len(parent_states))]
            given: dict[int, Span] = {}
            for key, values, span in block.rows:
                if len(key) != len(block.parents):
                    raise SpecError.at("E306", f"row of {name!r} names {len(key)} parent states; "
                                       f"{name!r} has {len(block.parents)} parents", span)
                r = 0
                for i, state in enumerate(key):
                    k = index[i].get(state)
                    if k is None:
                        raise SpecError.at("E309", f"{state!r} is not a state of {block.parents[i]!r} "
                                           f"(states: {', '.join(parent_states[i])})", span)
                    r += k * strides[i]
                if r in given:
                    raise SpecError.at("E307", f"row ({', '.join(key)}) of {name!r} is given twice "
                                       f"(first at {given[r]})", span)
                if len(values) != card:
                    raise SpecError.at("E306", f"row ({', '.join(key)}) of {name!r} has {len(values)} values; "
                                       f"{name!r} has {card} states", span)
                given[r] = span
                rows[r] = tuple(values)
                spans[r] = span
        missing = [r for r, row in enumerate(rows) if row is None]
        if missing:
            config = next(itertools.islice(itertools.product(*parent_states), missing[0], None))
            raise SpecError.at("E308", f"{len(missing)} of {n_rows} rows of {name!r} are missing, the first "
                               f"for ({', '.join(config)})", block.span, "add them, or a 'default' row")
        return tuple(rows), tuple(spans)


def parse(text: str, path: str) -> Model:
    """Parse BIF text into a Model (not yet checked; :func:`iswhm_dsl.loader.load` checks it)."""
    parser = _Parser(text, path)
    parser.parse(text)
    return parser.model()


# ---- writing ---------------------------------------------------------------------------------------
def cells(var: Variable, rows, decimal_digits: int | None, cache: dict) -> tuple[list[list[str]], str]:
    """Row texts and the iswhm_exact text: shortest float decimals (default) or ``decimal_digits``."""
    if decimal_digits is None:
        return c.peer_cells(var, rows, cache)
    num = cache.setdefault("num", c.number_writer(decimal_digits))
    return [[num(x) for x in row] for row in rows], ""


def write(model: Model, decimal_digits: int | None = None) -> str:
    """BIF text for ``model`` that pgmpy and pyAgrum read: bare identifiers (a name that is not one is
    written as one, the real name kept in ``property iswhm_name``), decimals that read back as the
    nearest float, and iswhm's exact values and metadata in ``property`` lines peers skip."""
    names = [v.name for v in model.variables]
    ids = dict(zip(names, c.peer_names(names)))
    states = {v.name: c.peer_names(v.states, c.PEER_STATE) for v in model.variables}
    net = c.peer_names([model.name or "model"])[0]
    cache: dict = {}
    out = ["// written by iswhm: decimals for every reader; exact values, real names and metadata are "
           "iswhm_* properties", f"network {net} {{"]
    out += [f'  property {key} = "{value}";' for key, value in _peer.network_meta(model, net)]
    out.append("}")
    tables = {}
    for var in model.variables:
        texts, exact = cells(var, c.rows_to_write(var), decimal_digits, cache)
        tables[var.name] = texts
        out.append(f"variable {ids[var.name]} {{")
        out.append(f"  type discrete [ {var.card} ] {{ {', '.join(states[var.name])} }};")
        pairs = _peer.peer_meta(var, states[var.name], ids[var.name])
        if exact:
            pairs.append(("iswhm_exact", exact))
        for key, value in pairs:
            text = value if key in ("kind", "deterministic") else f'"{value}"'
            out.append(f"  property {key} = {text};")
        out.append("}")
    for var in model.variables:
        head = ids[var.name]
        if var.parents:
            head += " | " + ", ".join(ids.get(p, p) for p in var.parents)
        out.append(f"probability ( {head} ) {{")
        rows = tables[var.name]
        if not var.parents:
            out.append("  table " + ", ".join(rows[0] if rows else ()) + ";")
        else:
            parent_states = [states.get(p) or list(model[p].states) for p in var.parents]
            for config, row in zip(itertools.product(*parent_states), rows):
                out.append(f"  ({', '.join(config)}) " + ", ".join(row) + ";")
        out.append("}")
    return "\n".join(out) + "\n"


def losses(model: Model) -> list:
    """The W332 warning ``iswhm convert`` prints when BIF cannot hold part of ``model`` (empty when it holds all)."""
    return _peer.losses(model, "BIF")
