"""iswhm: Bayesian software and sensor health management, from spec to certified runtime tables.

The public API (docs/api.md, whose examples the test suite runs): :func:`load`, :func:`check`,
:func:`compile` (then ``CompiledModel.query`` / ``query_batch``), :func:`verify_model`,
:func:`build_release` (the release build, in memory) and :func:`replay` (a logged signal trace
through a spec) - not ``verify``/``tables``, which are sub-packages of the same names - plus
:func:`to_pgmpy` / :func:`from_pgmpy` and :func:`to_pyagrum` / :func:`from_pyagrum` when those
packages are installed. Heavy dependencies are imported inside the functions.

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


def _model(model_or_path) -> Model:
    return model_or_path if isinstance(model_or_path, Model) else load(model_or_path)


def check(path) -> list[Diagnostic]:
    """Load ``path`` and return its warnings and invariant problems (``[]``: a valid model); a file that
    cannot be read or parsed raises :class:`IswhmError`, like ``iswhm check`` exiting 2."""
    try:
        model = load(path, check=False)
    except SpecError as exc:
        if exc.diagnostics and all(d.code.startswith("E2") for d in exc.diagnostics):
            return list(exc.diagnostics)
        raise
    return list(model.warnings) + list(model.problems())


def verify_model(model_or_path, *, strict: bool = False, spec_path: str | None = None, **options):
    """Run the verifier's pipeline (``iswhm verify`` without ``--tables``) and return its ``Report``
    (``report.passed``, ``report.exit_status``, ``report.findings``). ``options``: the fields of
    :class:`iswhm_dsl.verify.context.VerifyOptions` (``max_joint``, ``trials``, ``seed``, ...)."""
    from iswhm_dsl.verify.context import VerifyOptions
    from iswhm_dsl.verify.pipeline import verify as run_pipeline

    path = spec_path or (None if isinstance(model_or_path, Model) else str(model_or_path))
    return run_pipeline(_model(model_or_path), VerifyOptions(strict=strict, **options), path)


def build_release(model_or_path, target: str = "bfp32", *, spec_path: str | None = None, **options):
    """The release build in memory (``iswhm tables`` without writing): compile, bound, verify, build the
    runtime tables and render the C, telemetry and certificate. Returns ``release.build.Artifacts``
    (``files`` by name, ``passed``, ``tables``, ``bounds``, ``report``); write ``files`` with
    :func:`iswhm_dsl.io.atomic_write_dir`. A q target without its bits (``"q31"``) gets the widest safe
    fractional-bit count, as on the command line."""
    from iswhm_dsl.release.build import build_artifacts, resolve_target

    model = _model(model_or_path)
    path = spec_path or (model.source or model.name if isinstance(model_or_path, Model) else str(model_or_path))
    options.setdefault("widest_safe", True)
    return build_artifacts(model, path, resolve_target(target, None), **options)


def replay(model_or_path, trace_path, target: str = "bfp32", period_ms: float = 500.0):
    """Run a logged signal trace (CSV: ``t_ms`` and one column per evidence signal) through the spec's
    evidence mappings and model in the target's bit-exact emulation (``iswhm replay``)."""
    from iswhm_dsl.diagnosis.replay import needed_signals, replay as run_replay
    from iswhm_dsl.diagnosis.trace import load_trace

    model = _model(model_or_path)
    return run_replay(model, load_trace(str(trace_path), needed_signals(model)), target=target, period_ms=period_ms)


__all__ = ["Diagnostic", "IswhmError", "Kind", "Model", "Span", "SpecError", "Variable", "build_release", "check",
           "compile", "load", "replay", "verify_model", "__version__"]
