"""The .iswhm front-end: compact spec text -> the same document tree the YAML front-end builds.

The grammar lives in ``iswhm.lark`` (LALR(1), contextual lexer: :mod:`.iswhm_grammar`); the
transformer of :mod:`.iswhm_tree` builds the document nodes. Lark's exceptions become
:class:`SpecError` E110 at one boundary (:func:`parse_doc`, messages by :mod:`.iswhm_syntax_errors`);
errors raised inside the transformer are unwrapped from ``VisitError``.
Elaboration (modules, templates, rules, imports) is shared with YAML: the loader hands the tree
to :func:`iswhm_dsl.grammar.elaborate.passes.elaborate`.
"""
from __future__ import annotations

from lark.exceptions import UnexpectedInput, VisitError

from iswhm_dsl.errors import IswhmError, Span, SpecError
from iswhm_dsl.grammar import iswhm_writer
from iswhm_dsl.grammar.document import DMap, check_texts
from iswhm_dsl.grammar.iswhm_grammar import parser
from iswhm_dsl.grammar.iswhm_syntax_errors import syntax_error
from iswhm_dsl.grammar.iswhm_tree import ToDocument

MAX_CHARS = 64 * 1024 * 1024  # read_text already bounds files; this bounds direct calls


def parse_doc(text: str, path: str) -> DMap:
    """.iswhm text -> the document's top-level mapping (the same tree YAML gives)."""
    if len(text) > MAX_CHARS:
        raise SpecError.at("E114", f".iswhm document is {len(text)} characters, over the limit of "
                           f"{MAX_CHARS}", Span(path), "split it into files that import each other")
    try:
        tree = parser().parse(text)
        doc = ToDocument(path, text).transform(tree)
    except UnexpectedInput as exc:
        raise syntax_error(exc, text, path) from None
    except VisitError as exc:
        if isinstance(exc.orig_exc, IswhmError):
            raise exc.orig_exc from None
        raise
    check_texts(doc, "E111")
    return doc


def write(model) -> str:
    """Model -> .iswhm text that reads back as the same model."""
    return iswhm_writer.write(model)
