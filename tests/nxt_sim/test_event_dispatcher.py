"""Event-driven OSEK applications: extended tasks that loop in WaitEvent, woken by a SETEVENT alarm
or by another task, scheduled from a costs file's ``loop:`` and checked against the independent
response-time oracle (tests/oracles/rta_oracle.py walks the time axis)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.osek.costs import parse_costs
from iswhm_dsl.nxt_sim.osek.oil import load
from iswhm_dsl.nxt_sim.osek.schedule import simulate
from oracles.rta_oracle import all_worst_responses

ROOT = Path(__file__).resolve().parents[2]
OIL = ROOT / "tests" / "fixtures" / "oil" / "nxtosek_event_dispatcher.oil"
COSTS = ROOT / "tests" / "fixtures" / "oil" / "nxtosek_event_dispatcher_costs.yaml"
US = 48  # cycles per microsecond at 48 MHz

# The fixture's task set written out by hand from its OIL and costs text (not from the parser):
# C = one loop pass (TaskMain 300 + 40 + 200 us, TaskLog 150 + 60 us), T = the SETEVENT alarm's
# CYCLETIME (4 ticks) or period_ms, ResState used by all three.
ORACLE_TASKS = [
    {"name": "TaskMain", "prio": 3, "C": 540 * US, "T": 4000 * US, "D": 4000 * US, "non": False,
     "sections": [("ResState", 40 * US)], "uses": ["ResState"]},
    {"name": "TaskLog", "prio": 2, "C": 210 * US, "T": 4000 * US, "D": 4000 * US, "non": False,
     "sections": [("ResState", 60 * US)], "uses": ["ResState"]},
    {"name": "TaskBg", "prio": 1, "C": 980 * US, "T": 20000 * US, "D": 20000 * US, "non": False,
     "sections": [("ResState", 80 * US)], "uses": ["ResState"]},
]
ISR = (1000 * US, 6 * US)


def _run(duration_ms=2000.0, costs_text=None):
    config = load(str(OIL))
    costs = parse_costs(costs_text if costs_text is not None else COSTS.read_text(), str(COSTS), config)
    return simulate(config, costs, duration_ms)


def test_dispatcher_schedules_without_kernel_errors_and_within_the_oracle_bound():
    report, kernel = _run()
    assert report.kernel_errors == [] and not report.failed
    oracle = all_worst_responses(ORACLE_TASKS, ISR)
    rows = {r.task: r for r in report.tasks}
    for name, bound in oracle.items():
        r = rows[name]
        assert r.rta_us == pytest.approx(bound / US), name  # the analysis agrees with the oracle
        assert 0 < r.sim_max_us <= bound / US, name  # the simulation stays within it
    # 2000 ms, AlarmTick from tick 1 every 4 ticks: releases at 1, 5, ..., 1997 -> 500 event jobs
    assert rows["TaskMain"].completions == 500
    assert rows["TaskLog"].completions == 500
    assert rows["TaskBg"].completions == 100
    # TaskMain is the top priority: a pass is preempted only by the tick interrupt (6 us at most once)
    assert 540 <= rows["TaskMain"].sim_max_us <= 546


def test_event_job_response_is_measured_from_the_set_event():
    """TaskLog is woken by TaskMain's SetEvent 340 us into TaskMain's pass and runs after its last
    200 us: release at +340, finish at +340 + 200 + 210 (the tick interrupt may add 6 us)."""
    report, kernel = _run(200.0)
    row = next(r for r in report.tasks if r.task == "TaskLog")
    assert 410 <= row.sim_max_us <= 416


def test_a_missing_loop_is_the_old_failure():
    """Without 'loop' the dispatcher terminates after its body, so every SETEVENT hits a suspended
    task: the kernel reports E_OS_STATE (what the issue saw, 1 per alarm)."""
    text = COSTS.read_text().replace("    loop:\n      - wait_event: EvTick\n", "    period_ms: 4\n    body:\n", 1)
    report, _ = _run(100.0, text)
    assert report.failed
    assert sum("E_OS_STATE" in e for e in report.kernel_errors) == 25


@pytest.mark.parametrize("edit, code", [
    (("TaskBg:\n    body:", "TaskBg:\n    loop:"), "E613"),  # a basic task cannot loop in WaitEvent
    (("wait_event: EvTick", "wait_event: EvLog"), "E614"),  # not TaskMain's event
    (("wait_event: EvTick", "wait_event: EvNope"), "E614"),
    (("      - wait_event: EvTick\n", ""), "E612"),  # a loop that never waits
    (("{task: TaskLog, event: EvLog}", "{task: TaskBg, event: EvLog}"), "E614"),
    (("body: [{compute_us: 40}]", "body: [{wait_event: EvTick}]"), "E613"),  # WaitEvent in a section
])
def test_bad_event_segments(edit, code):
    text = COSTS.read_text()
    assert edit[0] in text
    with pytest.raises(IswhmError) as exc:
        _run(10.0, text.replace(edit[0], edit[1], 1))
    assert exc.value.diagnostics[0].code == code
    assert exc.value.diagnostics[0].span.line > 0


def test_through_the_cli_json(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "iswhm_dsl", "schedule", str(OIL), "--costs", str(COSTS),
                           "--duration", "500", "--json"], capture_output=True, text=True, timeout=120,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert proc.returncode == 0, proc.stderr
    rows = {r["task"]: r for r in json.loads(proc.stdout)["tasks"]}
    assert rows["TaskMain"]["completions"] == 125 and rows["TaskMain"]["deadline_misses"] == 0
