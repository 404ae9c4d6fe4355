"""Where the test data lives: the repository's root, its bundled specs, the test fixtures, and the
networks pgmpy ships (``pgmpy/utils/example_models/*.bif.gz``)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"
FIXTURES = ROOT / "tests" / "fixtures"


def pgmpy_models_dir() -> Path | None:
    try:
        import pgmpy
    except ImportError:
        return None
    path = Path(os.path.dirname(pgmpy.__file__)) / "utils" / "example_models"
    return path if path.is_dir() else None


def pgmpy_network(name: str) -> Path:
    """Path of ``<name>.bif.gz`` in pgmpy's example models (skips the test when pgmpy is absent)."""
    d = pgmpy_models_dir()
    if d is None:
        pytest.skip("pgmpy is not installed (pip install '.[test]')")
    path = d / f"{name}.bif.gz"
    if not path.exists():
        pytest.skip(f"pgmpy ships no {name}.bif.gz")
    return path


def pgmpy_bif_networks() -> list[str]:
    d = pgmpy_models_dir()
    if d is None:
        return []
    return sorted(p.name[: -len(".bif.gz")] for p in d.glob("*.bif.gz"))
