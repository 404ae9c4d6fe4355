"""Load and save models in any supported format, chosen by file extension.

:data:`FORMATS` is the one table of formats. A spec format (YAML, .iswhm) exposes
``parse_doc(text, path) -> DMap``, whose document is elaborated here with :func:`read_doc` reading
the files it imports (relative to ``path``); a foreign format exposes ``parse(text, path) -> Model``.
A writable format also exposes ``write(model) -> str``. Files are read through
:func:`iswhm_dsl.io.read_text` (size limit, gzip, CRLF).
"""
from __future__ import annotations

import importlib
import os

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.grammar.document import DMap
from iswhm_dsl.grammar.elaborate.passes import elaborate
from iswhm_dsl.io import atomic_write, read_text
from iswhm_dsl.model import Model

# extension -> module implementing parse_doc (spec formats) or parse, and write when writable
FORMATS: dict[str, str] = {
    ".yaml": "iswhm_dsl.grammar.yaml_spec",
    ".yml": "iswhm_dsl.grammar.yaml_spec",
    ".iswhm": "iswhm_dsl.grammar.lark_spec",
    ".bif": "iswhm_dsl.grammar.formats.bif",
    ".net": "iswhm_dsl.grammar.formats.net",
    ".xmlbif": "iswhm_dsl.grammar.formats.xmlbif",
    ".xml": "iswhm_dsl.grammar.formats.xmlbif",
    ".bifxml": "iswhm_dsl.grammar.formats.xmlbif",  # pyAgrum's extension for XMLBIF
    ".uai": "iswhm_dsl.grammar.formats.uai",
}


def _extension(path: str | os.PathLike) -> str:
    """The lower-case extension of ``path``, looking through a trailing ``.gz``."""
    name = os.fspath(path).lower()
    if name.endswith(".gz"):
        name = name[:-3]
    return os.path.splitext(name)[1]


def format_of(path: str | os.PathLike) -> str:
    """The extension of ``path`` as a key of :data:`FORMATS`, or E003 naming the known ones."""
    ext = _extension(path)
    if ext not in FORMATS:
        raise SpecError.at("E003", f"unknown model format {ext or '(no extension)'!r}", Span(os.fspath(path)),
                           "use one of " + ", ".join(sorted(FORMATS)))
    return ext


def _module(ext: str):
    return importlib.import_module(FORMATS[ext])


def parse(text: str, path: str, fmt: str | None = None) -> Model:
    """Parse model text; ``fmt`` is an extension such as ``.bif`` (default: from ``path``)."""
    module = _module(fmt or format_of(path))
    if hasattr(module, "parse_doc"):
        return elaborate(module.parse_doc(text, path), path, read_doc)
    return module.parse(text, path)


def read_doc(path: str, span: Span | None) -> DMap:
    """The document of a spec file that another spec imports; ``span`` is where it is imported."""
    ext = _extension(path)
    if ext not in FORMATS or not hasattr(_module(ext), "parse_doc"):
        raise SpecError.at("E155", f"cannot import {os.path.basename(path)!r}: imports must be .yaml, .yml or "
                           ".iswhm files", span)
    return _module(ext).parse_doc(read_text(path), path)


def load(path: str | os.PathLike, check: bool = True) -> Model:
    """Read and validate a model file of any supported format."""
    p = os.fspath(path)
    ext = format_of(p)
    model = parse(read_text(p), p, ext)
    return model.check() if check else model


def writer(fmt: str, span: Span | None = None):
    """The ``write`` function of format ``fmt``, or E003 (at ``span``) naming the writable formats."""
    write = getattr(_module(fmt), "write", None)
    if write is None:
        raise SpecError.at("E003", f"format {fmt!r} can be read but not written", span,
                           "write .yaml, .iswhm, .bif or .net")
    return write


def dumps(model: Model, fmt: str) -> str:
    """The text of ``model`` in format ``fmt`` (an extension such as ``.yaml``)."""
    return writer(fmt)(model)


def save(model: Model, path: str | os.PathLike) -> None:
    """Write a model atomically in the format its extension names."""
    p = os.fspath(path)
    atomic_write(p, dumps(model, format_of(p)))
