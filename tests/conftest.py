"""Shared fixtures. Test helpers and oracles live in ``tests/oracles/`` (imported as ``oracles.*``:
pytest puts this directory on ``sys.path``); data files live in ``tests/fixtures/``."""
from __future__ import annotations

from pathlib import Path

import pytest

from oracles.networks import SPECS


@pytest.fixture
def specs_dir() -> Path:
    return SPECS
