"""The YAML front-end: YAML text -> spec document tree (:mod:`iswhm_dsl.grammar.document`).

Only PyYAML's *compose* stage runs (a pure-Python ``SafeLoader`` subclass), so no Python object
is ever constructed from the input; every scalar keeps its text, whether it was quoted, and its
position. Resource limits guard against hostile input: document size, nesting depth, alias uses
and the number of nodes after alias expansion (the "billion laughs" bomb). Duplicate mapping keys
are an error. PyYAML's exceptions become :class:`SpecError` E100 at this one boundary.
"""
from __future__ import annotations

import yaml
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar.document import DMap, DNode, DScalar, DSeq, check_texts

MAX_BYTES = 8 * 1024 * 1024
MAX_DEPTH = 100
MAX_ALIASES = 10_000
MAX_NODES = 1_000_000

_STD_TAG = "tag:yaml.org,2002:"
_STR_TAG = _STD_TAG + "str"
_MERGE_TAG = _STD_TAG + "merge"
_ALLOWED_TAGS = frozenset(_STD_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map", "merge",
                                                 "timestamp"))


class _Limited(yaml.SafeLoader):
    """A composer that counts alias uses and bounds nesting while it builds the node graph."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._aliases = 0
        self._depth = 0

    def compose_node(self, parent, index):  # type: ignore[override]
        if self.check_event(AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                mark = self.peek_event().start_mark
                raise _LimitError(f"more than {MAX_ALIASES} alias uses", mark)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _LimitError(f"nesting deeper than {MAX_DEPTH} levels", self.peek_event().start_mark)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _LimitError(Exception):
    def __init__(self, message: str, mark) -> None:
        super().__init__(message)
        self.message, self.mark = message, mark


def _span(path: str, node: Node) -> Span:
    s, e = node.start_mark, node.end_mark
    if e is None:
        e = s
    return Span(path, s.line + 1, s.column + 1, e.line + 1, e.column + 1)


def _mark_span(path: str, mark) -> Span:
    if mark is None:
        return Span(path)
    return Span(path, mark.line + 1, mark.column + 1)


def _caret(text: str, line: int, col: int) -> str:
    """``    <source line>\\n    ^`` for line/col (1-based); empty when out of range."""
    lines = text.split("\n")
    if not 1 <= line <= len(lines):
        return ""
    if not text[sum(len(x) + 1 for x in lines[: line - 1]):].strip():
        return "\n    (at the end of the file)"
    src = lines[line - 1].replace("\t", " ")
    if len(src) > 120:
        start = max(0, col - 60)
        src, col = src[start:start + 120], col - start
    return f"\n    {src}\n    {' ' * max(col - 1, 0)}^"


def _syntax_error(exc: yaml.YAMLError, text: str, path: str) -> SpecError:
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        problem = exc.problem or exc.context or "syntax error"
        if exc.context and exc.problem:
            problem = f"{problem} ({exc.context}"
            if exc.context_mark is not None and exc.context_mark is not mark:
                problem += f" at line {exc.context_mark.line + 1}"
            problem += ")"
    elif isinstance(exc, yaml.reader.ReaderError):
        before = text[: exc.position]
        line = before.count("\n")
        col = exc.position - (before.rfind("\n") + 1)
        mark = yaml.Mark(path, exc.position, line, col, None, None)
        char = exc.character
        code = char if isinstance(char, int) else ord(char[:1] or "\0")
        problem = f"character U+{code:04X} is not allowed in YAML"
    else:
        mark, problem = None, str(exc) or "syntax error"
    span = _mark_span(path, mark)
    return SpecError.at("E100", f"YAML syntax error: {problem}" + _caret(text, span.line, span.col), span,
                        "check indentation, colons and quotes near this place")


def compose(text: str, path: str) -> Node | None:
    """PyYAML's node graph for one document, within the limits, or E100/E101."""
    if len(text) > MAX_BYTES:
        raise SpecError.at("E101", f"YAML document is {len(text)} characters, over the limit of {MAX_BYTES}",
                           Span(path))
    loader = None
    try:
        loader = _Limited(text)
        return loader.get_single_node()
    except _LimitError as exc:
        span = _mark_span(path, exc.mark)
        raise SpecError.at("E101", f"YAML limit exceeded: {exc.message}" + _caret(text, span.line, span.col),
                           span, "specs need neither deep nesting nor many aliases") from None
    except yaml.YAMLError as exc:
        raise _syntax_error(exc, text, path) from None
    except RecursionError:  # defensive: MAX_DEPTH keeps the composer far below the limit
        raise SpecError.at("E101", "YAML nesting too deep", Span(path)) from None
    finally:
        if loader is not None:
            loader.dispose()


def _check_tag(node: Node, path: str) -> None:
    tag = node.tag or ""
    if tag and tag not in _ALLOWED_TAGS:
        raise SpecError.at("E102", f"YAML tag {tag!r} is not supported", _span(path, node),
                           "remove the tag; specs hold plain scalars, lists and mappings")


_RESOLVER = yaml.resolver.Resolver()


def _scalar(node: ScalarNode, path: str) -> DScalar:
    """Quoted/block scalars, and plain ones with an explicit ``!!str`` tag, are strings, never numbers."""
    quoted = node.style in ("'", '"', "|", ">")
    if not quoted and node.tag == _STR_TAG:
        quoted = _RESOLVER.resolve(ScalarNode, node.value, (True, False)) != _STR_TAG
    return DScalar(node.value, _span(path, node), quoted)


def expanded_size(root: Node, path: str) -> int:
    """Node count after alias expansion, computed on the shared graph without expanding it.

    Refuses recursive aliases (an anchor used inside its own node). Explicit stack, memoised by
    node identity, so an alias bomb is measured in time linear in the text.
    """
    size: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            children = _children(node)
            size[key] = 1 + sum(size[id(c)] for c in children)
            if size[key] > MAX_NODES:  # the smallest node that is too big: where the bomb is
                raise SpecError.at("E101", f"YAML limit exceeded: more than {MAX_NODES} nodes after alias "
                                   "expansion (an alias bomb?)", _span(path, node),
                                   "specs need no nested aliases")
            continue
        if key in size:
            continue
        if key in active:
            raise SpecError.at("E101", "YAML limit exceeded: an alias is used inside the node it names "
                               "(recursive alias)", _span(path, node))
        active.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in active:
                raise SpecError.at("E101", "YAML limit exceeded: an alias is used inside the node it names "
                                   "(recursive alias)", _span(path, child))
            if id(child) not in size:
                stack.append((child, False))
    return size[id(root)]


def _children(node: Node) -> list[Node]:
    if isinstance(node, SequenceNode):
        return list(node.value)
    if isinstance(node, MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def to_document(root: Node, path: str) -> DNode:
    """Convert a composed node graph into the document tree (explicit stack; aliases expand)."""
    expanded_size(root, path)  # refuses alias bombs and recursive aliases before any copying
    budget = [MAX_NODES]

    def spend(node: Node) -> None:  # defensive second guard; expanded_size already bounds this
        budget[0] -= 1
        if budget[0] < 0:
            raise SpecError.at("E101", f"YAML limit exceeded: more than {MAX_NODES} nodes after alias "
                               "expansion", _span(path, node))

    def leaf_or_container(node: Node, depth: int) -> DNode:
        spend(node)
        _check_tag(node, path)
        if depth > MAX_DEPTH:
            raise SpecError.at("E101", f"YAML limit exceeded: nesting deeper than {MAX_DEPTH} levels "
                               "after alias expansion", _span(path, node))
        if isinstance(node, ScalarNode):
            return _scalar(node, path)
        if isinstance(node, SequenceNode):
            return DSeq([], _span(path, node))
        return DMap({}, _span(path, node), {})

    out = leaf_or_container(root, 0)
    stack: list[tuple[Node, DNode, int]] = [(root, out, 0)]
    while stack:
        node, target, depth = stack.pop()
        if isinstance(node, SequenceNode):
            assert isinstance(target, DSeq)
            for child in node.value:
                item = leaf_or_container(child, depth + 1)
                target.items.append(item)
                if not isinstance(child, ScalarNode):
                    stack.append((child, item, depth + 1))
        elif isinstance(node, MappingNode):
            assert isinstance(target, DMap)
            for key_node, value_node in _merged_pairs(node, path):
                key = _key_text(key_node, path)
                if key in target.items:
                    raise SpecError.at("E105", f"duplicate key {key!r} (first at line "
                                       f"{target.keys[key].line})", _span(path, key_node),
                                       "each key may appear once in a mapping")
                value = leaf_or_container(value_node, depth + 1)
                target.items[key] = value
                target.keys[key] = _span(path, key_node)
                if not isinstance(value_node, ScalarNode):
                    stack.append((value_node, value, depth + 1))
    return out


def _key_text(node: Node, path: str) -> str:
    if not isinstance(node, ScalarNode):
        raise SpecError.at("E102", "a mapping key must be a plain name, not a list or mapping",
                           _span(path, node))
    _check_tag(node, path)
    scalar = _scalar(node, path)
    if scalar.is_null:
        raise SpecError.at("E102", "a mapping key must not be empty or null", scalar.span)
    return scalar.text


def _merged_pairs(node: MappingNode, path: str) -> list[tuple[Node, Node]]:
    """Key/value pairs with YAML merge keys (``<<: *base``) applied; explicit keys win."""
    explicit = [(k, v) for k, v in node.value if k.tag != _MERGE_TAG]
    merges = [v for k, v in node.value if k.tag == _MERGE_TAG]
    if not merges:
        return explicit
    names = {k.value for k, _ in explicit if isinstance(k, ScalarNode)}
    extra: list[tuple[Node, Node]] = []
    sources: list[Node] = []
    for m in merges:
        sources.extend(m.value if isinstance(m, SequenceNode) else [m])
    for src in sources:
        if not isinstance(src, MappingNode):
            raise SpecError.at("E102", "a merge key (<<) needs a mapping or a list of mappings",
                               _span(path, src))
        for k, v in src.value:
            if k.tag == _MERGE_TAG:
                raise SpecError.at("E102", "nested merge keys are not supported", _span(path, k))
            if isinstance(k, ScalarNode) and k.value not in names:
                names.add(k.value)
                extra.append((k, v))
    return extra + explicit


def parse_doc(text: str, path: str) -> DMap:
    """YAML text -> the document's top-level mapping (an empty document is an empty mapping)."""
    root = compose(text, path)
    if root is None:
        return DMap({}, Span(path, 1, 1), {})
    doc = to_document(root, path)
    check_texts(doc)
    if not isinstance(doc, DMap):
        raise SpecError.at("E102", "a spec must be a mapping of keys such as 'model:' and 'variables:'",
                           doc.span)
    return doc


def write(model) -> str:
    """Model -> YAML text (delegates to :mod:`iswhm_dsl.grammar.yaml_writer`)."""
    from iswhm_dsl.grammar.yaml_writer import write as _write

    return _write(model)
