"""Compilation of a Model to an arithmetic circuit.

The package is itself callable, so ``iswhm_dsl.compile(model)`` is the public compile function
even after a submodule such as ``iswhm_dsl.infer.query`` has been imported (which makes the
attribute ``iswhm_dsl.compile`` this package rather than a function).
"""
from __future__ import annotations

import sys
import types


class _CallablePackage(types.ModuleType):
    def __call__(self, model, **options):
        """Compile a Model (or the path of a model file) to a CompiledModel; see compile.api."""
        from iswhm_dsl.infer.query import compile_model
        from iswhm_dsl.loader import load
        from iswhm_dsl.model import Model

        return compile_model(model if isinstance(model, Model) else load(model), **options)


sys.modules[__name__].__class__ = _CallablePackage
