"""``iswhm query SPEC --circuit FILE``: answers from a precompiled circuit, after checking it against the spec."""
import json
from pathlib import Path

import pytest

from iswhm_dsl.cli import main

DEFECTS = Path(__file__).resolve().parents[1] / "fixtures" / "defects"
BASE = DEFECTS / "base.yaml"


def _query(capsys, *argv):
    status = main(["query", *argv, "--json"])
    out = capsys.readouterr()
    return status, out.out, out.err


@pytest.mark.parametrize("spec, evidence", [
    ("specs/rover/rover.yaml", ["-e", "Sensor_touch=active", "-e", "Cmd_fwd=on"]),
    (str(BASE), []),
])
def test_a_precompiled_circuit_answers_like_a_fresh_compile(tmp_path, capsys, spec, evidence):
    ac = tmp_path / "model.ac.json"
    assert main(["compile", spec, "-o", str(ac)]) == 0
    capsys.readouterr()
    fresh = _query(capsys, spec, *evidence)
    stored = _query(capsys, spec, *evidence, "--circuit", str(ac))
    assert fresh[0] == stored[0] == 0
    assert json.loads(stored[1]) == json.loads(fresh[1])


@pytest.mark.parametrize("defect, code", [
    ("c01_param_changed.json", "ISW407"),        # a parameter edited
    ("c02_swap_across_mul_add.json", "ISW501"),  # the polynomial changed, the parameters did not
    ("c07_other_spec.json", "ISW403"),           # compiled from another spec
])
def test_a_circuit_that_is_not_this_specs_is_refused(capsys, defect, code):
    status, out, err = _query(capsys, str(BASE), "--circuit", str(DEFECTS / defect))
    assert status == 1 and out == ""
    assert code in err and "does not compute the joint distribution" in err


def test_unreadable_circuit_is_a_usage_error(tmp_path, capsys):
    status, out, err = _query(capsys, str(BASE), "--circuit", str(tmp_path / "missing.ac.json"))
    assert status == 2 and out == "" and "E001" in err and "Traceback" not in err
