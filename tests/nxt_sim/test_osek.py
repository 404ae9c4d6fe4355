"""OSEK OS 2.2 semantics of the kernel simulator, case by case.

The clock runs at 1 MHz here so one cycle is one microsecond and a tick is 1000 cycles; expected
times are worked out by hand from the OSEK rules in each test's comment.
"""
from __future__ import annotations

import pytest

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.osek.kernel_errors import StatusType
from iswhm_dsl.nxt_sim.osek.oil import parse
from iswhm_dsl.nxt_sim.osek.tasks import (
    ActivateTask,
    CancelAlarm,
    ChainTask,
    Compute,
    GetResource,
    ReleaseResource,
    Schedule,
    SetRelAlarm,
    TerminateTask,
)

from oracles.osek_systems import MS, compute, events, kernel, oil


def test_full_task_is_preempted_by_higher_priority_activation():
    # Lo released at 1 ms needs 3 ms; Hi released at 2 ms needs 1 ms: Hi preempts at 2 ms, Lo
    # resumes at 3 ms and finishes at 5 ms.
    cfg = oil([("Lo", 1, "FULL", 1, [], False), ("Hi", 2, "FULL", 1, [], False)],
              [("Lo", 1, 0), ("Hi", 2, 0)])
    k = kernel(cfg, {"Lo": compute(3 * MS), "Hi": compute(MS)})
    k.run(10_000)
    assert events(k) == [(1000, "start", "Lo"), (2000, "preempt", "Lo"), (2000, "start", "Hi"),
                         (3000, "terminate", "Hi"), (3000, "resume", "Lo"), (5000, "terminate", "Lo")]
    assert k.stats("Lo").preemptions == 1 and k.stats("Lo").resp_max == 4 * MS
    assert k.stats("Hi").resp_max == MS


def test_non_task_is_not_preempted():
    cfg = oil([("Lo", 1, "NON", 1, [], False), ("Hi", 2, "FULL", 1, [], False)],
              [("Lo", 1, 0), ("Hi", 2, 0)])
    k = kernel(cfg, {"Lo": compute(3 * MS), "Hi": compute(MS)})
    k.run(10_000)
    assert events(k) == [(1000, "start", "Lo"), (4000, "terminate", "Lo"), (4000, "start", "Hi"),
                         (5000, "terminate", "Hi")]
    assert k.stats("Lo").preemptions == 0
    assert k.stats("Hi").resp_max == 3 * MS and k.stats("Hi").blocking_max == 2 * MS


def test_schedule_lets_a_non_task_yield():
    def lo(ctx):
        yield Compute(2 * MS)
        st = yield Schedule()
        assert st == StatusType.E_OK
        yield Compute(MS)
    cfg = oil([("Lo", 1, "NON", 1, [], False), ("Hi", 2, "FULL", 1, [], False)],
              [("Lo", 1, 0), ("Hi", 2, 0)])
    k = kernel(cfg, {"Lo": lo, "Hi": compute(MS)})
    k.run(10_000)
    assert events(k) == [(1000, "start", "Lo"), (3000, "preempt", "Lo"), (3000, "start", "Hi"),
                         (4000, "terminate", "Hi"), (4000, "resume", "Lo"), (5000, "terminate", "Lo")]


def test_fifo_within_a_priority_and_preempted_job_goes_first():
    # A, B, C share priority 1; alarms fire at 1 ms in file order C, A, B -> they run C, A, B.
    cfg = oil([("A", 1, "FULL", 1, [], False), ("B", 1, "FULL", 1, [], False),
               ("C", 1, "FULL", 1, [], False), ("H", 5, "FULL", 1, [], False)],
              [("C", 1, 0), ("A", 1, 0), ("B", 1, 0), ("H", 2, 0)])
    k = kernel(cfg, {"A": compute(MS), "B": compute(MS), "C": compute(1500), "H": compute(100)})
    k.run(10_000)
    # C runs 1.0-2.0, H preempts at 2.0 for 0.1 ms, C (preempted) resumes before A and B.
    assert events(k) == [
        (1000, "start", "C"), (2000, "preempt", "C"), (2000, "start", "H"), (2100, "terminate", "H"),
        (2100, "resume", "C"), (2600, "terminate", "C"), (2600, "start", "A"), (3600, "terminate", "A"),
        (3600, "start", "B"), (4600, "terminate", "B")]


def test_multiple_activation_limit():
    # ACTIVATION = 2: activations at 1, 2, 3 ms while the first job (5 ms) runs -> the third is
    # refused with E_OS_LIMIT; the two accepted jobs run back to back, in order.
    seen = []
    cfg = oil([("T", 1, "FULL", 2, [], False)], [("T", 1, 1)])
    k = kernel(cfg, {"T": compute(5 * MS)}, error_hook=seen.append)
    k.run(3500)
    s = k.stats("T")
    assert (s.activations, s.overruns) == (2, 1)
    assert [e.code for e in seen] == [StatusType.E_OS_LIMIT] and seen[0].task == ""
    k.run(10_000 - 3500)
    # jobs released at 1 ms and 2 ms finish at 6 and 11 -> only the first by 10 ms
    assert s.jobs[0] == (1000, 1000, 6000, 0)
    assert [(e.time, e.kind) for e in k.trace if e.kind == "start"][:2] == [(1000, "start"),
                                                                           (6000, "start")]


def test_ceiling_blocks_medium_task_while_low_holds_resource():
    # L (1) takes R at 1 ms for 3 ms; R's ceiling is 3 (H uses it). M (2) released at 2 ms must
    # wait until L releases at 4 ms although it does not use R; H (3) released at 2 ms waits too.
    def low(ctx):
        yield GetResource("R")
        yield Compute(3 * MS)
        yield ReleaseResource("R")
        yield Compute(MS)

    def high(ctx):
        yield GetResource("R")
        yield Compute(500)
        yield ReleaseResource("R")

    cfg = oil([("L", 1, "FULL", 1, ["R"], False), ("M", 2, "FULL", 1, [], False),
               ("H", 3, "FULL", 1, ["R"], False)],
              [("L", 1, 0), ("M", 2, 0), ("H", 2, 0)], resources=["R"])
    assert cfg.ceiling("R") == 3
    k = kernel(cfg, {"L": low, "M": compute(MS), "H": high})
    k.run(10_000)
    assert events(k) == [(1000, "start", "L"), (4000, "preempt", "L"), (4000, "start", "H"),
                         (4500, "terminate", "H"), (4500, "start", "M"), (5500, "terminate", "M"),
                         (5500, "resume", "L"), (6500, "terminate", "L")]
    assert k.stats("M").blocking_max == 2 * MS and k.stats("H").blocking_max == 2 * MS
    assert not k.errors


def _run_one(body, tasks=None, resources=("R", "S"), **kw):
    tasks = tasks or [("T", 1, "FULL", 1, list(resources), False)]
    cfg = oil(tasks, [(tasks[0][0], 1, 0)], resources=list(resources))
    seen = []
    bodies = {t[0]: body if t[0] == tasks[0][0] else compute(10) for t in tasks}
    k = kernel(cfg, bodies, error_hook=seen.append, **kw)
    k.run(20_000)
    return k, seen


def test_terminate_while_holding_a_resource_is_refused():
    got = []

    def body(ctx):
        yield GetResource("R")
        got.append((yield TerminateTask()))  # refused: the task goes on
        yield Compute(10)
        yield ReleaseResource("R")
        yield TerminateTask()
        got.append("not reached")

    k, seen = _run_one(body)
    assert got == [StatusType.E_OS_RESOURCE]
    assert [(e.service, e.code) for e in seen] == [("TerminateTask", StatusType.E_OS_RESOURCE)]
    assert k.stats("T").completions == 1


@pytest.mark.parametrize("calls, service, code", [
    ([ReleaseResource("R")], "ReleaseResource", StatusType.E_OS_NOFUNC),          # not held
    ([GetResource("R"), GetResource("S"), ReleaseResource("R")],                   # not LIFO
     "ReleaseResource", StatusType.E_OS_NOFUNC),
    ([GetResource("R"), GetResource("R")], "GetResource", StatusType.E_OS_ACCESS),  # held already
    ([GetResource("Nope")], "GetResource", StatusType.E_OS_ID),
    ([ActivateTask("Nope")], "ActivateTask", StatusType.E_OS_ID),
    ([ChainTask("Nope")], "ChainTask", StatusType.E_OS_ID),
    ([GetResource("R"), ChainTask("T")], "ChainTask", StatusType.E_OS_RESOURCE),
    ([GetResource("R"), Schedule()], "Schedule", StatusType.E_OS_RESOURCE),
    ([CancelAlarm("al0_T")], "CancelAlarm", StatusType.E_OS_NOFUNC),
    ([SetRelAlarm("al0_T", 0)], "SetRelAlarm", StatusType.E_OS_VALUE),
])
def test_forbidden_calls(calls, service, code):
    got = []

    def body(ctx):
        for c in calls:
            got.append((yield c))
        yield Compute(10)
        for r in ("S", "R"):
            if ctx.kernel._holder.get(r) is not None:
                yield ReleaseResource(r)

    k, seen = _run_one(body)
    assert (seen[0].service, seen[0].code) == (service, code)
    assert got[-1] == code and len(seen) == 1


def test_get_resource_above_ceiling_is_access_error():
    # H (prio 5) does not declare R, whose ceiling is L's priority 1.
    def high(ctx):
        st = yield GetResource("R")
        assert st == StatusType.E_OS_ACCESS
        yield Compute(10)

    cfg = oil([("H", 5, "FULL", 1, [], False), ("L", 1, "FULL", 1, ["R"], False)], [("H", 1, 0)],
              resources=["R"])
    seen = []
    k = kernel(cfg, {"H": high, "L": compute(10)}, error_hook=seen.append)
    k.run(5000)
    assert [(e.task, e.code) for e in seen] == [("H", StatusType.E_OS_ACCESS)]
    assert "above the ceiling" in seen[0].detail


def test_body_ending_with_a_resource_is_reported_and_cleaned_up():
    def body(ctx):
        yield GetResource("R")
        yield Compute(10)

    k, seen = _run_one(body)
    assert [e.code for e in seen] == [StatusType.E_OS_MISSINGEND]
    assert not k._holder and k.stats("T").completions == 1


def test_chain_task():
    order = []

    def a(ctx):
        order.append(("A", ctx.job))
        yield Compute(MS)
        yield ChainTask("B")
        order.append("not reached")

    def b(ctx):
        order.append(("B", ctx.job))
        yield Compute(MS)
        if ctx.job == 0:
            yield ChainTask("B")  # chaining itself is one new activation, not an E_OS_LIMIT

    cfg = oil([("A", 2, "FULL", 1, [], False), ("B", 1, "FULL", 1, [], False)], [("A", 1, 0)])
    k = kernel(cfg, {"A": a, "B": b})
    k.run(10_000)
    assert order == [("A", 0), ("B", 0), ("B", 1)]
    assert events(k) == [(1000, "start", "A"), (2000, "terminate", "A"), (2000, "start", "B"),
                         (3000, "terminate", "B"), (3000, "start", "B"), (4000, "terminate", "B")]
    assert not k.errors


def test_chain_task_to_a_task_at_its_limit_keeps_the_caller_running():
    got = []

    def a(ctx):
        yield ActivateTask("B")
        got.append((yield ChainTask("B")))
        yield Compute(MS)

    cfg = oil([("A", 2, "FULL", 1, [], False), ("B", 1, "FULL", 1, [], False)], [("A", 1, 0)])
    k = kernel(cfg, {"A": a, "B": compute(MS)})
    k.run(10_000)
    assert got == [StatusType.E_OS_LIMIT]
    assert k.stats("A").completions == 1 and k.stats("B").completions == 1


def test_activate_task_from_a_task_preempts_immediately():
    def lo(ctx):
        yield Compute(MS)
        yield ActivateTask("Hi")
        yield Compute(MS)

    cfg = oil([("Lo", 1, "FULL", 1, [], False), ("Hi", 2, "FULL", 1, [], False)], [("Lo", 1, 0)])
    k = kernel(cfg, {"Lo": lo, "Hi": compute(500)})
    k.run(10_000)
    assert events(k) == [(1000, "start", "Lo"), (2000, "preempt", "Lo"), (2000, "start", "Hi"),
                         (2500, "terminate", "Hi"), (2500, "resume", "Lo"), (3500, "terminate", "Lo")]


def test_autostart_and_appmode():
    cfg = oil([("A", 1, "FULL", 1, [], True), ("B", 2, "FULL", 1, [], False)], [("B", 3, 0)],
              appmodes=("appmode1", "appmode2"))
    k = kernel(cfg, {"A": compute(MS), "B": compute(MS)})
    k.run(5000)
    assert events(k)[:2] == [(0, "start", "A"), (1000, "terminate", "A")]
    with pytest.raises(IswhmError) as info:
        kernel(cfg, {"A": compute(1), "B": compute(1)}, appmode="nope")
    assert info.value.code == "E615"


def test_one_shot_and_relative_alarms():
    def a(ctx):
        if ctx.job == 0:
            st = yield SetRelAlarm("al1_B", 5, 10)  # B at +5 ms, then every 10 ms
            assert st == StatusType.E_OK
            st = yield SetRelAlarm("al1_B", 5, 10)
            assert st == StatusType.E_OS_STATE
        yield Compute(10)

    cfg = oil([("A", 2, "FULL", 1, [], False), ("B", 1, "FULL", 1, [], False)],
              [("A", 2, 0), ("B", 0, 0)])
    k = kernel(cfg, {"A": a, "B": compute(10)})
    k.run(30_000)
    assert k.stats("A").activations == 1  # CYCLETIME = 0: once
    assert [e.time for e in k.trace if e.kind == "start" and e.task == "B"] == [7000, 17000, 27000]


def test_stack_overflow_is_reported():
    def body(ctx):
        yield Compute(10, stack=200)
        yield Compute(10, stack=300)  # STACKSIZE is 256 in these tests

    k, seen = _run_one(body)
    assert k.stats("T").stack_hwm == 300 and k.stats("T").stack_overflows == 1
    assert [e.code for e in seen] == [StatusType.E_OS_STACKFAULT]


def test_deadline_miss_and_late_jobs():
    cfg = oil([("T", 1, "FULL", 1, [], False)], [("T", 1, 2)])
    k = kernel(cfg, {"T": compute(3 * MS)})  # period 2 ms, 3 ms of work
    k.run(6500)
    s = k.stats("T")
    assert s.deadline_misses == 1 and s.overruns >= 1  # job 0 ends at 4 ms: 3 ms > 2 ms
    assert k.late_jobs() == []  # job released at 5 ms is not late yet at 6.5 ms
    k.run(1000)
    assert k.late_jobs() == [("T", 5000)]


def test_interrupt_cost_delays_tasks():
    cfg = oil([("T", 1, "FULL", 1, [], False)], [("T", 1, 0)])
    k = kernel(cfg, {"T": compute(2500)}, tick_isr_cycles=100)
    k.run(10_000)
    # released at 1 ms, ISR 100 us at 1, 2 and 3 ms -> ends at 1000 + 2500 + 300
    assert k.stats("T").jobs == [(1000, 1100, 3800, 0)]
    assert k.isr_busy == 10 * 100
    assert k.now == 10_100  # the interrupt of the tick at 10 ms runs to its end
    assert abs(k.cpu_utilisation() - (2500 + 1000) / 10_100) < 1e-12


def test_bad_bodies_and_config():
    cfg = oil([("T", 1, "FULL", 1, [], False)], [("T", 1, 0)])
    with pytest.raises(IswhmError) as info:
        kernel(cfg, {})
    assert info.value.code == "E615"
    with pytest.raises(IswhmError) as info:
        kernel(cfg, {"T": compute(1)}, tick_isr_cycles=1000)
    assert info.value.code == "E615"

    def bad(ctx):
        yield "compute please"
    k = kernel(cfg, {"T": bad})
    with pytest.raises(IswhmError) as info:
        k.run(2000)
    assert info.value.code == "E617"


def test_deterministic():
    cfg = oil([("A", 1, "FULL", 2, ["R"], False), ("B", 2, "NON", 1, ["R"], False),
               ("C", 3, "FULL", 1, [], False)],
              [("A", 1, 3), ("B", 2, 7), ("C", 1, 5)], resources=["R"])

    def a(ctx):
        yield Compute(700 + 13 * (ctx.job % 7))
        yield GetResource("R")
        yield Compute(400)
        yield ReleaseResource("R")

    runs = []
    for _ in range(2):
        k = kernel(cfg, {"A": a, "B": compute(1200), "C": compute(300)})
        k.run(200_000)
        runs.append((k.trace, [k.stats(t) for t in "ABC"]))
    assert runs[0] == runs[1] and len(runs[0][0]) > 100


def test_execution_intervals_for_gantt():
    from iswhm_dsl.nxt_sim.osek.trace import execution_intervals

    cfg = oil([("Lo", 1, "FULL", 1, [], False), ("Hi", 2, "FULL", 1, [], False)],
              [("Lo", 1, 0), ("Hi", 2, 0)])
    k = kernel(cfg, {"Lo": compute(3 * MS), "Hi": compute(MS)})
    k.run(4500)
    assert execution_intervals(k.trace, k.now) == [("Lo", 1000, 2000), ("Hi", 2000, 3000),
                                                   ("Lo", 3000, 4500)]
    busy = sum(b - a for _, a, b in execution_intervals(k.trace, k.now))
    assert busy == k.now - k.idle


def test_res_scheduler():
    text = """CPU c { OS o { USERESSCHEDULER = TRUE; };
      TASK L { PRIORITY = 1; }; TASK H { PRIORITY = 4; };
      COUNTER SysTimerCnt { MAXALLOWEDVALUE = 100; };
      ALARM a { COUNTER = SysTimerCnt; ACTION = ACTIVATETASK { TASK = L; };
                AUTOSTART = TRUE { ALARMTIME = 1; CYCLETIME = 0; }; };
      ALARM b { COUNTER = SysTimerCnt; ACTION = ACTIVATETASK { TASK = H; };
                AUTOSTART = TRUE { ALARMTIME = 2; CYCLETIME = 0; }; }; };"""
    cfg = parse(text, "s.oil")
    assert cfg.ceilings() == {"RES_SCHEDULER": 4}

    def low(ctx):
        yield GetResource("RES_SCHEDULER")  # locks out every task: H waits
        yield Compute(2 * MS)
        yield ReleaseResource("RES_SCHEDULER")
        yield Compute(MS)

    k = kernel(cfg, {"L": low, "H": compute(100)})
    k.run(5000)
    assert k.stats("H").jobs[0][1] == 3000 and not k.errors
