"""iswhm: Bayesian software and sensor health management, from spec to certified runtime tables.

>>> import iswhm_dsl
>>> m = iswhm_dsl.load("specs/examples/filesystem.yaml")   # doctest: +SKIP
>>> c = iswhm_dsl.compile(m)                                # doctest: +SKIP
>>> c.query({"SE": "er"}).posteriors["FS"]                  # doctest: +SKIP
"""
from __future__ import annotations

__version__ = "0.1.0"

from iswhm_dsl.errors import Diagnostic, IswhmError, Span, SpecError  # noqa: E402
from iswhm_dsl.loader import load  # noqa: E402
from iswhm_dsl.model import Kind, Model, Variable  # noqa: E402


def compile(model, **options):  # noqa: A001 - the public name: iswhm_dsl.compile(model)
    """Compile a Model (or the path of a model file) to a CompiledModel (see :mod:`iswhm_dsl.infer.query`)."""
    from iswhm_dsl.infer.query import compile_model

    return compile_model(model if isinstance(model, Model) else load(model), **options)


__all__ = ["Diagnostic", "IswhmError", "Kind", "Model", "Span", "SpecError", "Variable", "compile", "load",
           "__version__"]
