"""iswhm simulate refuses a scenario whose spec observes signals the rover simulator does not
produce (issue 13: such a run passed without ever entering evidence)."""
from __future__ import annotations

from iswhm_dsl.cli import main

FOREIGN = """model: eps_like
variables:
  Health_batt: {kind: HEALTH, states: [ok, bad], prior: [0.99, 0.01]}
  Sensor_vbat:
    kind: SENSOR
    states: [low, ok]
    parents: [Health_batt]
    cpt: {ok: [0.05, 0.95], bad: [0.8, 0.2]}
    evidence: {signal: bus_mv, thresholds: [26000]}
"""
BARE = """model: bare
variables:
  Health_batt: {kind: HEALTH, states: [ok, bad], prior: [0.99, 0.01]}
"""
SCENARIO = """scenario: foreign
spec: {spec}
world: {{duration_ms: 1000}}
expect: {{culprit: none}}
"""


def _run(tmp_path, capsys, spec_text):
    (tmp_path / "m.yaml").write_text(spec_text)
    (tmp_path / "s.yaml").write_text(SCENARIO.format(spec="m.yaml"))
    rc = main(["simulate", str(tmp_path / "s.yaml"), "-o", str(tmp_path / "out")])
    return rc, capsys.readouterr()


def test_foreign_signals_refused(tmp_path, capsys):
    rc, out = _run(tmp_path, capsys, FOREIGN)
    assert rc == 2 and "PASS" not in out.out
    assert "s.yaml:2:1: error[E657]" in out.err and "bus_mv" in out.err
    assert not (tmp_path / "out").exists()


def test_spec_without_evidence_refused(tmp_path, capsys):
    rc, out = _run(tmp_path, capsys, BARE)
    assert rc == 2 and "error[E657]" in out.err and "no evidence mappings" in out.err
