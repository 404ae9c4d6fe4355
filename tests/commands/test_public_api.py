"""The documented Python API: load, compile, query, stats — and an import with no side effects."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FILESYSTEM = ROOT / "specs" / "examples" / "filesystem.yaml"


def test_compile_is_callable_even_after_its_submodules_are_imported():
    import iswhm_dsl
    import iswhm_dsl.ac.compiler  # noqa: F401 - a submodule of the compiler package must not shadow compile()
    import iswhm_dsl.infer.query  # noqa: F401

    compiled = iswhm_dsl.compile(iswhm_dsl.load(FILESYSTEM))
    from_path = iswhm_dsl.compile(str(FILESYSTEM))
    r = compiled.query({"SE": "er"})
    # Oracle: Bayes' rule by hand on Figure 1's numbers (prior 0.90/0.07/0.03, P(er|FS) 0.02/0.30/0.90).
    joint = {"ok": 0.90 * 0.02, "full": 0.07 * 0.30, "error": 0.03 * 0.90}
    pe = sum(joint.values())
    assert abs(r.evidence_probability - pe) < 1e-12
    for state, p in joint.items():
        assert abs(r.posteriors["FS"][state] - p / pe) < 1e-12
    assert from_path.stats() == compiled.stats()
    assert set(compiled.stats()) == {"nodes", "edges", "ops", "arith_ops", "depth", "width"}


def test_import_configures_nothing_and_loads_no_heavy_optional_dependency():
    code = ("import logging, sys; import iswhm_dsl; "
            "heavy = [m for m in ('z3', 'sympy', 'matplotlib', 'pgmpy', 'lark', 'dask') if m in sys.modules]; "
            "print(heavy, logging.getLogger().handlers)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[] []"
