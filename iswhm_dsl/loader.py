"""Load and save models in any supported format, chosen by file extension.

Each format module exposes ``parse(text, path) -> Model`` and, when writable,
``write(model) -> str``. The YAML and .iswhm front-ends also resolve ``import:`` relative to
``path``. Files are read through :func:`iswhm_dsl.io.read_text` (size limit, gzip, CRLF).
"""
from __future__ import annotations

import importlib
import os

from iswhm_dsl.errors import Span, SpecError
from iswhm_dsl.io import atomic_write, read_text
from iswhm_dsl.model import Model

# extension -> module implementing parse/write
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


def format_of(path: str | os.PathLike) -> str:
    name = os.fspath(path).lower()
    if name.endswith(".gz"):
        name = name[:-3]
    ext = os.path.splitext(name)[1]
    if ext not in FORMATS:
        raise SpecError.at("E003", f"unknown model format {ext or '(no extension)'!r}", Span(os.fspath(path)),
                           "use one of " + ", ".join(sorted(FORMATS)))
    return ext


def _module(ext: str):
    return importlib.import_module(FORMATS[ext])


def parse(text: str, path: str, fmt: str | None = None) -> Model:
    """Parse model text; ``fmt`` is an extension such as ``.bif`` (default: from ``path``)."""
    ext = fmt or format_of(path)
    return _module(ext).parse(text, path)


def load(path: str | os.PathLike, check: bool = True) -> Model:
    """Read and validate a model file of any supported format."""
    p = os.fspath(path)
    ext = format_of(p)
    model = _module(ext).parse(read_text(p), p)
    return model.check() if check else model


def dumps(model: Model, fmt: str) -> str:
    mod = _module(fmt)
    if not hasattr(mod, "write"):
        raise SpecError.at("E003", f"format {fmt!r} can be read but not written",
                           hint="write .yaml, .iswhm, .bif or .net")
    return mod.write(model)


def save(model: Model, path: str | os.PathLike) -> None:
    """Write a model atomically in the format its extension names."""
    p = os.fspath(path)
    atomic_write(p, dumps(model, format_of(p)))
