"""Hostile costs files, scenarios and OIL files through the real CLI (a subprocess with a timeout and
an address-space limit): each gets a located ``error[CODE]`` and exit 2, never a traceback, a hang
or a memory blow-up. The cases and their expected codes are in ``hostile_cases.py``."""
from __future__ import annotations

import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from hostile_cases import CASES, SMALL_COSTS, SMALL_OIL

ROOT = Path(__file__).resolve().parents[2]
CODE_ROOT = os.environ.get("ISWHM_CODE_ROOT", str(ROOT))  # lets the cases be run against another tree
MEMORY_LIMIT = 1 << 30  # 1 GiB of address space: an alias bomb or a huge allocation dies here
TIMEOUT_S = 120


def _limit():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_cli(*argv: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=CODE_ROOT, MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "iswhm_dsl", *argv], capture_output=True, text=True,
                          timeout=TIMEOUT_S, env=env, preexec_fn=_limit, cwd=CODE_ROOT)


def _write(path: Path, data) -> Path:
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data)
    return path


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_input_is_a_located_error(case, tmp_path):
    name, kind, text, code, line = case
    if kind == "costs":
        oil = _write(tmp_path / "small.oil", SMALL_OIL)
        bad = _write(tmp_path / f"{name}.yaml", text)
        proc = run_cli("schedule", str(oil), "--costs", str(bad), "--duration", "100")
    elif kind == "oil":
        bad = _write(tmp_path / f"{name}.oil", text)
        costs = _write(tmp_path / "small_costs.yaml", SMALL_COSTS)
        proc = run_cli("schedule", str(bad), "--costs", str(costs), "--duration", "100")
    else:
        bad = _write(tmp_path / f"{name}.yaml", text)
        proc = run_cli("simulate", str(bad), "-o", str(tmp_path / "out"), "--target", "q31")
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert proc.returncode == 2, (proc.returncode, proc.stdout[-2000:], proc.stderr[-2000:])
    where = rf"{re.escape(str(bad))}:{line if line is not None else r'[0-9]+'}:[0-9]+"
    assert re.search(rf"^{where}: error\[{code}\]: ", proc.stderr, re.M), proc.stderr[-2000:]
    assert not (tmp_path / "out").exists()


def test_the_small_pair_itself_is_fine(tmp_path):
    """The cases are small edits of a pair that schedules cleanly: the edit is what fails."""
    oil = _write(tmp_path / "small.oil", SMALL_OIL)
    costs = _write(tmp_path / "small_costs.yaml", SMALL_COSTS)
    proc = run_cli("schedule", str(oil), "--costs", str(costs), "--duration", "100")
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"^Hi .* ok$", proc.stdout, re.M)
