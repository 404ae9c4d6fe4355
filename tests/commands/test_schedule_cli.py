"""``iswhm schedule``: the rover task set, JSON output, failures and bad input."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pytest

from iswhm_dsl.commands import schedule
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.osek.rta import RtaResult

ROOT = Path(__file__).resolve().parents[2]
OIL = str(ROOT / "specs" / "rover" / "rover.oil")
COSTS = str(ROOT / "specs" / "rover" / "rover_costs.yaml")


def main(argv):
    """The schedule command behind the same error boundary as iswhm_dsl.cli.main (built alone so
    these tests do not depend on the other sub-commands importing cleanly)."""
    parser = argparse.ArgumentParser(prog="iswhm")
    schedule.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except IswhmError as exc:
        print(exc.format(), file=sys.stderr)
        return 2


def test_through_the_real_cli(capsys):
    from iswhm_dsl.cli import main as real_main

    assert real_main(["schedule", OIL, "--costs", COSTS, "--duration", "1000"]) == 0
    assert "TaskISWHM" in capsys.readouterr().out


def test_rover_task_set_table(capsys):
    assert main(["schedule", OIL, "--costs", COSTS, "--duration", "2000"]) == 0
    out = capsys.readouterr().out
    for task in ("TaskSensor", "TaskComm", "TaskControl", "TaskLog", "TaskISWHM"):
        line = next(l for l in out.splitlines() if l.startswith(task))
        assert line.endswith("ok")
    assert "CPU utilisation" in out


def test_rover_json_is_deterministic_and_within_bounds(capsys):
    runs = []
    for _ in range(2):
        assert main(["schedule", OIL, "--costs", COSTS, "--duration", "3000", "--json"]) == 0
        runs.append(capsys.readouterr().out)
    assert runs[0] == runs[1]
    report = json.loads(runs[0])
    rows = {r["task"]: r for r in report["tasks"]}
    assert rows["TaskSensor"]["activations"] == 300 and rows["TaskISWHM"]["activations"] == 6
    for r in rows.values():
        assert r["sim_max_us"] <= r["rta_us"] <= r["deadline_us"]
        assert r["deadline_misses"] == 0 and not r["exceeds_bound"]
    # the ISWHM task is released together with every other task at 500 ms: it meets its bound
    assert rows["TaskISWHM"]["sim_max_us"] == rows["TaskISWHM"]["rta_us"]
    # utilisation against the jobs run: finished jobs <= busy time <= every activated job
    assert report["simulated_us"] == 3000e3 + 8
    busy = report["cpu"] * report["simulated_us"] - 8 * 3000
    done = sum(r["completions"] * r["wcet_us"] for r in rows.values())
    started = sum(r["activations"] * r["wcet_us"] for r in rows.values())
    assert done - 1e-6 <= busy <= started + 1e-6 and started > done


def test_overload_fails_with_status_1(tmp_path, capsys):
    costs = tmp_path / "heavy.yaml"
    text = Path(COSTS).read_text().replace("compute_us: 15000", "compute_us: 495000")
    costs.write_text(text)
    assert main(["schedule", OIL, "--costs", str(costs), "--duration", "2000"]) == 1
    out = capsys.readouterr().out
    line = next(l for l in out.splitlines() if l.startswith("TaskISWHM"))
    assert "unschedulable by RTA" in line or "deadline missed" in line


def test_a_simulation_beyond_the_bound_is_flagged(monkeypatch, capsys):
    import iswhm_dsl.nxt_sim.osek.schedule as sched

    real = sched.analyse

    def too_small(*args, **kw):
        return {n: RtaResult(n, r.bound // 2, r.blocking, True) for n, r in real(*args, **kw).items()}

    monkeypatch.setattr(sched, "analyse", too_small)
    assert main(["schedule", OIL, "--costs", COSTS, "--duration", "1000"]) == 1
    assert "BUG: simulated response exceeds the RTA bound" in capsys.readouterr().out


@pytest.mark.parametrize("text, code, where", [
    ("tasks: [1, 2", "E610", ":1:"),
    ("tasks:\n  TaskNope: {wcet_us: 10}\n", "E614", ":2:3:"),
    ("tasks:\n  TaskSensor: {wcet_us: -1}\n", "E613", ":2:"),
    ("tasks:\n  TaskSensor: {wcet_us: 10, colour: red}\n", "E611", ":2:"),
    ("tasks:\n  TaskSensor:\n    body:\n      - resource: ResFileStore\n        body: [{compute_us: 1}]\n",
     "E614", ":4:19:"),
    ("clock_hz: 48000000\n", "E612", ":1:1:"),
    ("tasks:\n  TaskSensor: {wcet_us: 10}\n", "E612", ":2:"),  # the other tasks have no costs
])
def test_bad_costs_files(tmp_path, capsys, text, code, where):
    costs = tmp_path / "c.yaml"
    costs.write_text(text)
    assert main(["schedule", OIL, "--costs", str(costs)]) == 2
    err = capsys.readouterr().err
    assert f"error[{code}]" in err and where in err, err
    assert "Traceback" not in err


def test_bad_oil_and_duration(tmp_path, capsys):
    bad = tmp_path / "x.oil"
    bad.write_text("CPU c { TASK T { PRIORITY = 1 }; };")
    assert main(["schedule", str(bad), "--costs", COSTS]) == 2
    assert "x.oil:1:31: error[E600]" in capsys.readouterr().err
    assert main(["schedule", OIL, "--costs", COSTS, "--duration", "0"]) == 2
    assert main(["schedule", str(tmp_path / "missing.oil"), "--costs", COSTS]) == 2
    assert "error[E001]" in capsys.readouterr().err
