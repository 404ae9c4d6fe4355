"""Read and write XMLBIF 0.3 (``VARIABLE``/``OUTCOME``/``PROPERTY``, ``DEFINITION``/``FOR``/``GIVEN``/``TABLE``).

The XML is parsed with expat (the parser behind ``xml.etree``) so every element keeps its line and
column; a document with a DOCTYPE, an entity declaration or an external entity is refused before any
expansion can happen (the precautions ``defusedxml`` takes). Tag names are matched case-insensitively;
``PROBABILITY`` (XMLBIF 0.2) is accepted for ``DEFINITION``. A ``TABLE`` lists one row per parent
configuration (first ``GIVEN`` slowest) with the ``FOR`` variable fastest, as pgmpy writes it.
Our metadata travel as ``<PROPERTY>kind = HEALTH</PROPERTY>``.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from xml.parsers import expat
from xml.sax.saxutils import escape

from iswhm_dsl.errors import Diagnostic, Span, SpecError
from iswhm_dsl.grammar.formats import _common as c
from iswhm_dsl.grammar.formats import _peer
from iswhm_dsl.model import Model, Variable

CODE = "E303"
MAX_DEPTH = 64


@dataclass
class _Element:
    tag: str
    attrs: dict[str, str]
    span: Span
    text_parts: list[str] = field(default_factory=list)
    # (line, column) where each text chunk starts, for locating words inside the text
    chunk_starts: list[tuple[int, int]] = field(default_factory=list)
    children: list["_Element"] = field(default_factory=list)

    @property
    def text(self) -> str:
        return "".join(self.text_parts)

    def words(self) -> list[tuple[str, Span]]:
        """The white-space separated words of the text, each with its own line and column.

        expat may split the text anywhere (buffer ends, entity references), so a chunk that starts
        with a non-space right after one that ended with a non-space continues the previous word."""
        out: list[tuple[str, Span]] = []
        glued = False
        for chunk, (line, col) in zip(self.text_parts, self.chunk_starts):
            for m in re.finditer(r"\S+", chunk):
                if glued and m.start() == 0:
                    word, where = out.pop()
                    out.append((word + m.group(), where))
                    continue
                before = chunk.count("\n", 0, m.start())
                if before:
                    where = Span(self.span.path, line + before, m.start() - chunk.rfind("\n", 0, m.start()))
                else:
                    where = Span(self.span.path, line, col + m.start())
                out.append((m.group(), where))
            if chunk:
                glued = not chunk[-1].isspace()
        return out

    def all(self, tag: str) -> list["_Element"]:
        return [e for e in self.children if e.tag == tag]

    def one(self, tag: str, owner: str) -> "_Element":
        found = self.all(tag)
        if len(found) != 1:
            raise SpecError.at(CODE, f"{owner} needs exactly one <{tag}>, has {len(found)}", self.span)
        return found[0]


def _tree(text: str, path: str) -> _Element:
    """The element tree of ``text``, with spans; iterative (expat callbacks), no entity expansion."""
    parser = expat.ParserCreate()
    root = _Element("#document", {}, Span(path, 1, 1))
    stack = [root]

    def refuse(*_args) -> None:
        raise SpecError.at(CODE, "entity and notation declarations are not accepted in XMLBIF",
                           Span(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1),
                           "remove the <!ENTITY ...> declarations")

    def start(tag: str, attrs: dict[str, str]) -> None:
        if len(stack) > MAX_DEPTH:
            raise SpecError.at(CODE, f"elements nest deeper than {MAX_DEPTH}",
                               Span(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))
        el = _Element(tag.upper(), {k.upper(): v for k, v in attrs.items()},
                      Span(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))
        stack[-1].children.append(el)
        stack.append(el)

    def end(_tag: str) -> None:
        stack.pop()

    def data(chunk: str) -> None:
        stack[-1].text_parts.append(chunk)
        stack[-1].chunk_starts.append((parser.CurrentLineNumber, parser.CurrentColumnNumber + 1))

    def doctype(_name, system_id, public_id, _internal) -> None:
        # An internal subset of ELEMENT/ATTLIST declarations (the XMLBIF 0.3 reference example,
        # JavaBayes) is harmless; an external DTD is fetched by some parsers (XXE), so it is refused.
        if system_id or public_id:
            raise SpecError.at(CODE, "an external DTD is not accepted in XMLBIF",
                               Span(path, parser.CurrentLineNumber, parser.CurrentColumnNumber + 1),
                               "remove the SYSTEM/PUBLIC identifier of <!DOCTYPE ...>")

    parser.StartDoctypeDeclHandler = doctype
    parser.NotationDeclHandler = refuse
    parser.SkippedEntityHandler = refuse
    parser.EntityDeclHandler = refuse
    parser.UnparsedEntityDeclHandler = refuse
    parser.ExternalEntityRefHandler = refuse
    parser.SetParamEntityParsing(expat.XML_PARAM_ENTITY_PARSING_NEVER)
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = data
    parser.buffer_text = False  # keep each chunk's own position (see _Element.words)
    try:
        parser.Parse(text, True)
    except expat.ExpatError as exc:
        raise SpecError.at(CODE, f"malformed XML: {expat.errors.messages.get(exc.code, str(exc))}",
                           Span(path, exc.lineno, exc.offset + 1)) from None
    except RecursionError:  # pragma: no cover - expat is iterative; guard anyway
        raise SpecError.at(CODE, "XML nests too deeply", Span(path)) from None
    return root


def _name(el: _Element, owner: str, notes: list[Diagnostic], what: str) -> str:
    text = el.text.strip()
    if not text:
        raise SpecError.at(CODE, f"empty <{el.tag}> in {owner}", el.span)
    return c.clean_name(text, what, el.span, notes)


def parse(text: str, path: str) -> Model:
    """Parse XMLBIF text into a Model (not yet checked; the loader checks it)."""
    root = _tree(text, path)
    if len(root.children) != 1 or root.children[0].tag != "BIF":
        raise SpecError.at(CODE, "the document element must be <BIF>", root.children[0].span if root.children
                           else root.span)
    bif = root.children[0]
    network = bif.one("NETWORK", "<BIF>")
    notes: list[Diagnostic] = []
    names = network.all("NAME")
    net_name = names[0].text.strip() if names else ""
    declared: dict[str, dict] = {}
    for el in network.all("VARIABLE"):
        vtype = el.attrs.get("TYPE", "nature").lower()
        if vtype != "nature":
            raise SpecError.at("E311", f"VARIABLE TYPE={vtype!r} is not supported (only nature)", el.span)
        name = _name(el.one("NAME", "<VARIABLE>"), "<VARIABLE>", notes, "variable")
        if name in declared:
            raise SpecError.at("E307", f"variable {name!r} is declared twice", el.span)
        states = tuple(_name(o, f"variable {name!r}", notes, f"state of {name!r}") for o in el.all("OUTCOME"))
        fields: dict = {"name": name, "states": states, "span": el.span}
        props = {}
        for prop in el.all("PROPERTY"):
            if not prop.text.strip():
                continue
            key, eq, value = prop.text.partition("=")
            if eq and _peer.apply_peer_meta(fields, key, c.unquote(value, prop.span, CODE), prop.span, CODE):
                continue
            props[key.strip()] = value.strip()
        fields.setdefault("attrs", {})
        if props:
            fields["attrs"]["xmlbif_properties"] = props
        declared[name] = fields
    definitions: dict[str, tuple[_Element, list[str]]] = {}
    for el in network.all("DEFINITION") + network.all("PROBABILITY"):
        child_el = el.one("FOR", f"<{el.tag}>")
        child = _name(child_el, f"<{el.tag}>", [], "variable")
        if child not in declared:
            raise SpecError.at("E305", f"definition for undeclared variable {child!r}", child_el.span)
        if child in definitions:
            raise SpecError.at("E307", f"variable {child!r} has two definitions", el.span)
        parents = []
        for g in el.all("GIVEN"):
            p = _name(g, f"<{el.tag}>", [], "variable")
            if p not in declared:
                raise SpecError.at("E305", f"parent {p!r} of {child!r} is not a declared variable", g.span)
            parents.append(p)
        definitions[child] = (el, parents)
    variables = []
    for name, fields in declared.items():
        if name not in definitions:
            raise SpecError.at("E308", f"variable {name!r} has no DEFINITION", fields["span"])
        el, parents = definitions[name]
        table = el.one("TABLE", f"the definition of {name!r}")
        card = len(fields["states"])
        n_rows = math.prod(len(declared[p]["states"]) for p in parents)
        if n_rows * card > c.MAX_CELLS:
            raise SpecError.at("E313", f"table of {name!r} is too large ({n_rows * card} entries)", table.span)
        values, spans = [], []
        for word, where in table.words():
            value = c.number_or_none(word)
            if value is None:
                raise SpecError.at("E310", f"{word[:40]!r} in the table of {name!r} is not a number", where)
            values.append(value)
            spans.append(where)
        if len(values) != n_rows * card:
            raise SpecError.at("E306", f"table of {name!r} has {len(values)} numbers; {card} states x {n_rows} "
                               f"parent configurations need {n_rows * card}", table.span)
        cpt = tuple(tuple(values[r * card:(r + 1) * card]) for r in range(n_rows))
        row_spans = tuple(spans[r * card] if card else table.span for r in range(n_rows))
        variables.append(Variable(parents=tuple(parents), cpt=cpt, row_spans=row_spans, **fields))
    net_meta: dict = {}
    for prop in network.all("PROPERTY"):
        key, eq, value = prop.text.partition("=")
        if eq and key.strip().lower().startswith("iswhm_"):
            _peer.apply_network_meta(net_meta, key, c.unquote(value, prop.span, CODE), prop.span, CODE)
    return _peer.finish(variables, net_name, path, notes, CODE, net_meta)


def write(model: Model, decimal_digits: int | None = None) -> str:
    """XMLBIF 0.3 text that pgmpy and pyAgrum read: peer identifiers for names and states (as the BIF
    writer makes them: no spaces, control characters or markup; the real ones in ``iswhm_name`` /
    ``iswhm_states``), shortest float decimals, every ``PROPERTY`` one ``key = value`` (pgmpy splits
    it at '='), iswhm's exact values and metadata percent-encoded."""
    from iswhm_dsl.grammar.formats.bif import cells

    names = [v.name for v in model.variables]
    ids = dict(zip(names, c.peer_names(names)))
    states = {v.name: c.peer_names(v.states, c.PEER_STATE) for v in model.variables}
    net = c.peer_names([model.name or "model"])[0]
    cache: dict = {}
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           "<!-- written by iswhm: decimals for every reader; exact values, real names and metadata are "
           "iswhm_* properties -->",
           '<BIF VERSION="0.3">', "<NETWORK>", f"  <NAME>{net}</NAME>"]
    out += [f"  <PROPERTY>{key} = {escape(value)}</PROPERTY>" for key, value in _peer.network_meta(model, net)]
    tables = {}
    for var in model.variables:
        texts, exact = cells(var, c.rows_to_write(var), decimal_digits, cache)
        tables[var.name] = texts
        out += ['  <VARIABLE TYPE="nature">', f"    <NAME>{ids[var.name]}</NAME>"]
        out += [f"    <OUTCOME>{s}</OUTCOME>" for s in states[var.name]]
        pairs = _peer.peer_meta(var, states[var.name], ids[var.name])
        if exact:
            pairs.append(("iswhm_exact", exact))
        out += [f"    <PROPERTY>{key} = {escape(value)}</PROPERTY>" for key, value in pairs]
        out.append("  </VARIABLE>")
    for var in model.variables:
        out += ["  <DEFINITION>", f"    <FOR>{ids[var.name]}</FOR>"]
        out += [f"    <GIVEN>{ids[p]}</GIVEN>" for p in var.parents]
        out.append("    <TABLE>" + " ".join(x for row in tables[var.name] for x in row) + "</TABLE>")
        out.append("  </DEFINITION>")
    out += ["</NETWORK>", "</BIF>"]
    return "\n".join(out) + "\n"


def losses(model: Model) -> list:
    """The W332 warning ``iswhm convert`` prints when XMLBIF cannot hold part of ``model`` (empty when it holds all)."""
    return _peer.losses(model, "XMLBIF")
