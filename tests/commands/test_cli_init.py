"""`iswhm init NAME` writes a starter project that passes check, verify and test as written, and
holds what the brief asks a starter to show. Oracles: the commands' own verdicts and the spec text."""
from __future__ import annotations

import pytest

from iswhm_dsl.cli import main
from iswhm_dsl.loader import load


def test_init_project_passes_check_verify_and_test(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "pumpbot"]) == 0
    spec = tmp_path / "pumpbot" / "pumpbot.yaml"
    case = tmp_path / "pumpbot" / "cases" / "right_wheel_stuck.yaml"
    assert main(["check", str(spec)]) == 0
    assert main(["verify", str(spec), "--strict"]) == 0
    assert main(["test", str(case)]) == 0
    out = capsys.readouterr().out
    assert "1/1 cases passed" in out
    model = load(spec)
    assert model.name == "pumpbot"
    instances = model.instances
    assert {"left", "right"} <= set(instances)                  # one module used twice
    text = spec.read_text()
    for feature in ("modules:", "sensor: {reads:", "rules:", "evidence:"):
        assert feature in text, feature


def test_init_refuses_an_existing_project_and_bad_names(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["init", "one"]) == 0
    before = (tmp_path / "one" / "one.yaml").read_text()
    assert main(["init", "one"]) == 2
    assert main(["init", "not a name"]) == 2
    err = capsys.readouterr().err
    assert err.count("error[E010]") == 2 and "Traceback" not in err
    assert (tmp_path / "one" / "one.yaml").read_text() == before
