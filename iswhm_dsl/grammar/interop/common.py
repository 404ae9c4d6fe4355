"""Helpers shared by the pgmpy and pyAgrum conversions: doubles to exact fractions, the attributes
those libraries have no field for, and the final Model checks."""
from __future__ import annotations

from fractions import Fraction

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.model import Kind, Model, Variable


def _fraction(x: float) -> Fraction:
    return Fraction(repr(float(x)))


def _kind(text) -> Kind | None:
    try:
        return Kind.parse(str(text)) if text else None
    except Exception:          # an unknown kind attribute from another tool: no kind
        return None


def meta_of(var: Variable) -> dict[str, str]:
    """What pgmpy and pyAgrum have no field for: kind, clamp, deterministic, module instance."""
    out = {}
    if var.kind is not None:
        out["kind"] = var.kind.name
    if var.clamp is not None:
        out["clamp"] = var.clamp
    if var.deterministic:
        out["deterministic"] = "true"
    if var.instance is not None:
        out["instance"] = var.instance
    return out


def fields_of(meta) -> dict:
    """The Variable keyword arguments for a :func:`meta_of` dictionary (unknown keys are ignored)."""
    return {"kind": _kind(meta.get("kind")), "clamp": meta.get("clamp") or None,
            "deterministic": str(meta.get("deterministic", "")).lower() == "true",
            "instance": meta.get("instance") or None}


def _finish(variables: list[Variable], name: str, source: str) -> Model:
    from iswhm_dsl.grammar.formats._peer import finish

    notes: list = []
    model = finish(variables, name, source, notes)
    problems = [d for d in model.problems() if d.severity == "error"]
    if problems:
        raise IswhmError(problems)
    return model


def _need(module: str, package: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise IswhmError.at("E010", f"{package} is not installed", hint=f"pip install {package}") from None
