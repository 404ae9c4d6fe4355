"""iswhm replay: a rover run's recorded signals replay to the simulator's posteriors bit for bit;
every malformed trace is a located error with exit 2."""
from __future__ import annotations

import json

import pytest

from iswhm_dsl.bundled import SCENARIOS
from iswhm_dsl.cli import main
from iswhm_dsl.diagnosis.replay import needed_signals, replay
from iswhm_dsl.diagnosis.rover_signals import RecordingTask, signals_csv
from iswhm_dsl.diagnosis.trace import parse_trace
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.rover.scenario import load_model, load_scenario, simulate


@pytest.fixture(scope="module", params=["bfp32", "q31"])
def rover_run(request):
    sc = load_scenario(SCENARIOS / "spurious_touch.yaml")
    return simulate(sc, target=request.param, trace=False, task_type=RecordingTask)


def test_replay_equals_simulator_cycle_by_cycle(rover_run):
    model = load_model(rover_run.scenario.spec)
    trace = parse_trace(signals_csv(rover_run.task), "signals.csv", needed_signals(model))
    rep = replay(model, trace, circuit=rover_run.task.circuit, target=rover_run.task.target)
    sim = rover_run.task.records
    assert len(rep.records) == len(sim) > 10
    for a, b in zip(sim, rep.records):
        assert b.t_ms == 500 * round(b.t_ms / 500) and abs(a.t_ms - b.t_ms) < 10
        assert (a.evidence, a.values, a.p_evidence, a.below_floor) == (b.evidence, b.values, b.p_evidence,
                                                                      b.below_floor)
        assert a.posteriors == b.posteriors  # float equality: the same raw words


def test_replay_command_writes_outputs(rover_run, tmp_path, capsys):
    if rover_run.task.target != "bfp32":
        pytest.skip("one target is enough for the command")
    trace = tmp_path / "signals.csv"
    trace.write_text(signals_csv(rover_run.task))
    spec = rover_run.scenario.spec
    assert main(["replay", spec, str(trace), "-o", str(tmp_path / "out")]) == 0
    assert "below 0.5: Health_SW" in capsys.readouterr().out
    rows = (tmp_path / "out" / "posteriors.csv").read_text().splitlines()
    head = rows[0].split(",")
    assert head[:2] == ["cycle", "t_ms"] and "p_e" in head and head[-1] == "most_likely_fault"
    assert len(rows) == 1 + len(rover_run.task.records)
    last = dict(zip(head, rows[-1].split(",")))
    assert last["most_likely_fault"] == "Health_SW"
    assert float(last["p:Health_SW"]) == rover_run.task.records[-1].posteriors["Health_SW"]
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["diagnosed"] == ["Health_SW"] and report["first_below_threshold_ms"]["Health_SW"] > 6000
    assert (tmp_path / "out" / "trace.png").read_bytes()[:4] == b"\x89PNG"
    first = (tmp_path / "out" / "posteriors.csv").read_bytes()
    assert main(["replay", spec, str(trace), "-o", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "posteriors.csv").read_bytes() == first
    assert (tmp_path / "again" / "trace.png").read_bytes() == (tmp_path / "out" / "trace.png").read_bytes()


SPEC = """model: tiny
variables:
  H: {kind: HEALTH, states: [ok, bad], prior: [0.9, 0.1]}
  S:
    kind: SENSOR
    states: [lo, hi]
    parents: [H]
    cpt: {ok: [0.9, 0.1], bad: [0.2, 0.8]}
    evidence: {signal: volts_mv, thresholds: [5000]}
  C:
    kind: SENSOR
    states: [lo, hi]
    parents: [H]
    cpt: {ok: [0.9, 0.1], bad: [0.2, 0.8]}
    evidence: {signal: temp_dc, window: {avg: 2}, thresholds: [400]}
"""


@pytest.mark.parametrize("body, code, where", [
    ("", "E700", None),
    ("time,volts_mv,temp_dc\n0,1,2\n", "E701", ":1:1"),
    ("t_ms,volts_mv,temp_dc,pressure\n0,1,2,3\n", "E702", ":1:23"),
    ("t_ms,volts_mv,volts_mv,temp_dc\n0,1,2,3\n", "E702", ":1:15"),
    ("t_ms,volts_mv\n0,1\n", "E703", ":1:1"),
    ("t_ms,volts_mv,temp_dc\n0,1,2\n500,1,2\n400,1,2\n", "E704", ":4:1"),
    ("t_ms,volts_mv,temp_dc\n0,1,nan\n", "E705", ":2:5"),
    ("t_ms,volts_mv,temp_dc\n0,abc,2\n", "E705", ":2:3"),
    ("t_ms,volts_mv,temp_dc\n0,4.5,2\n", "E706", ":2:3"),
    ("t_ms,volts_mv,temp_dc\n0,1,99999999999\n", "E706", ":2:5"),
    ("t_ms,volts_mv,temp_dc\n0,1,\n", "E707", ":1:1"),
    ("t_ms,volts_mv,temp_dc\n0,1\n", "E708", ":2:1"),
])
def test_bad_trace_is_located_error(tmp_path, capsys, body, code, where):
    (tmp_path / "tiny.yaml").write_text(SPEC)
    (tmp_path / "t.csv").write_text(body)
    assert main(["replay", str(tmp_path / "tiny.yaml"), str(tmp_path / "t.csv"), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"error[{code}]" in err and "Traceback" not in err
    if where:
        assert f"t.csv{where}: error[{code}]" in err
    assert not (tmp_path / "o").exists()


def test_spec_without_evidence_and_bad_period(tmp_path):
    from iswhm_dsl.loader import load

    (tmp_path / "tiny.yaml").write_text(SPEC)
    model = load(tmp_path / "tiny.yaml")
    trace = parse_trace("t_ms,volts_mv,temp_dc\n0,1,2\n", "t.csv", needed_signals(model))
    with pytest.raises(IswhmError) as exc:
        replay(model, trace, period_ms=0)
    assert exc.value.code == "E710"
    (tmp_path / "bare.yaml").write_text("model: bare\nvariables:\n  H: {kind: HEALTH, states: [ok, bad], "
                                        "prior: [0.9, 0.1]}\n")
    with pytest.raises(IswhmError) as exc:
        needed_signals(load(tmp_path / "bare.yaml"))
    assert exc.value.code == "E709"


def test_slow_signals_leave_cells_empty(tmp_path):
    """A signal sampled every other row: its empty cells push nothing (avg over its own samples)."""
    from iswhm_dsl.loader import load

    (tmp_path / "tiny.yaml").write_text(SPEC)
    model = load(tmp_path / "tiny.yaml")
    text = "# a comment\nt_ms,volts_mv,temp_dc\n250,6000,100\n500,6000,\n750,6000,900\n1000,4000,\n"
    rep = replay(model, parse_trace(text, "t.csv", needed_signals(model)), period_ms=500)
    assert [r.t_ms for r in rep.records] == [500, 1000]
    assert [r.values["C"] for r in rep.records] == [100, 500]  # avg of (100), then of (100, 900)
    assert [r.evidence for r in rep.records] == [{"S": "hi", "C": "lo"}, {"S": "lo", "C": "hi"}]


def test_rover_signals_module_writes_a_replayable_trace(tmp_path, capsys):
    from iswhm_dsl.diagnosis.rover_signals import main as record

    out = tmp_path / "signals.csv"
    assert record([str(SCENARIOS / "right_motor_blocked.yaml"), str(out)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["replay", str(load_scenario(SCENARIOS / "right_motor_blocked.yaml").spec), str(out), "-o",
                 str(tmp_path / "r")]) == 0
    assert "R_motor.health" in capsys.readouterr().out
    assert record([str(tmp_path / "missing.yaml"), str(out)]) == 2
    assert "error[E001]" in capsys.readouterr().err
