"""Fixtures of the release tests: one generated release of the pump spec per module, copied per test."""
from __future__ import annotations

import shutil

import pytest

from iswhm_dsl.cli import main
from release_helpers import BASE, GEN, with_preprocessing


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    root = tmp_path_factory.mktemp("gen")
    spec = root / "pump.yaml"
    spec.write_text(with_preprocessing(BASE.read_text()))
    out = root / "tables"
    assert main(["tables", str(spec), *GEN, "-o", str(out)]) == 0
    assert (out / "pump_preprocess.c").is_file()
    return spec, out


@pytest.fixture
def copy(generated, tmp_path):
    spec, out = generated
    s2 = tmp_path / "pump.yaml"
    shutil.copy(spec, s2)
    d2 = tmp_path / "tables"
    shutil.copytree(out, d2)
    return s2, d2
