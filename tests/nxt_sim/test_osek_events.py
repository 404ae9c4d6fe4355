"""Extended tasks: WaitEvent, SetEvent (from a task, an alarm and outside), ClearEvent, GetEvent and
their errors, on the kernel at 1 MHz."""
from __future__ import annotations

import pytest

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.osek.kernel_errors import StatusType
from iswhm_dsl.nxt_sim.osek.oil import parse
from iswhm_dsl.nxt_sim.osek.tasks import (
    ActivateTask,
    ClearEvent,
    Compute,
    GetEvent,
    GetResource,
    ReleaseResource,
    SetEvent,
    WaitEvent,
)

from oracles.osek_systems import compute, events, kernel


EXT_OIL = """CPU c {
  OS o { STATUS = EXTENDED; };
  RESOURCE R { RESOURCEPROPERTY = STANDARD; };
  EVENT EvGo { MASK = AUTO; };
  EVENT EvTick { MASK = AUTO; };
  TASK W { PRIORITY = 3; AUTOSTART = TRUE; EVENT = EvGo; EVENT = EvTick; RESOURCE = R; };
  TASK B { PRIORITY = 1; RESOURCE = R; };
  TASK P { PRIORITY = 3; };
  COUNTER SysTimerCnt { MINCYCLE = 1; MAXALLOWEDVALUE = 10000; TICKSPERBASE = 1; };
  ALARM aB { COUNTER = SysTimerCnt; ACTION = ACTIVATETASK { TASK = B; };
             AUTOSTART = TRUE { ALARMTIME = 1; CYCLETIME = 0; }; };
  ALARM aTick { COUNTER = SysTimerCnt; ACTION = SETEVENT { TASK = W; EVENT = EvTick; };
                AUTOSTART = TRUE { ALARMTIME = 10; CYCLETIME = 10; }; };
};"""


def test_extended_task_waits_and_is_released_by_set_event():
    log = []

    def w(ctx):  # the nxtOSEK pattern: an endless extended task driven by events
        yield Compute(100)
        st = yield WaitEvent("EvGo")
        log.append(("W woke", ctx.kernel.now, st))
        st, mask = yield GetEvent("W")
        log.append(("mask", mask))
        yield ClearEvent("EvGo")
        while True:
            yield WaitEvent("EvTick")
            log.append(("tick", ctx.kernel.now))
            yield ClearEvent("EvTick")
            yield Compute(50)

    def b(ctx):
        yield Compute(500)
        st = yield SetEvent("W", "EvGo")  # W (3) preempts B (1) at once
        log.append(("B set", ctx.kernel.now, st))
        yield Compute(500)

    cfg = parse(EXT_OIL, "ext.oil")
    assert cfg.event_masks() == {"EvGo": 1, "EvTick": 2}
    k = kernel(cfg, {"W": w, "B": b, "P": compute(10)})
    k.run(35_000)
    assert log[:3] == [("W woke", 1500, StatusType.E_OK), ("mask", 1), ("B set", 1500, StatusType.E_OK)]
    assert [e for e in log if e[0] == "tick"] == [("tick", 10_000), ("tick", 20_000), ("tick", 30_000)]
    assert events(k, ("start", "preempt", "resume", "terminate", "wait", "ready"))[:7] == [
        (0, "start", "W"), (100, "wait", "W"), (1000, "start", "B"), (1500, "ready", "W"),
        (1500, "preempt", "B"), (1500, "resume", "W"), (1500, "wait", "W")]
    assert k.stats("W").busy == 100 + 3 * 50 and not k.errors


def test_event_errors_and_immediate_return():
    got = []

    def w(ctx):
        yield GetResource("R")
        got.append((yield WaitEvent("EvGo")))  # E_OS_RESOURCE: may not wait holding R
        yield ReleaseResource("R")
        got.append((yield SetEvent("W", "EvGo")))  # set its own event...
        got.append((yield WaitEvent("EvGo")))  # ...so this returns at once
        yield Compute(10)

    def b(ctx):
        got.append((yield WaitEvent("EvGo")))  # a basic task cannot wait
        got.append((yield ClearEvent("EvGo")))
        got.append((yield SetEvent("P", "EvGo")))  # P is basic
        got.append((yield SetEvent("W", "EvGo")))  # W has terminated: suspended
        got.append((yield GetEvent("W"))[0])
        yield Compute(10)

    cfg = parse(EXT_OIL, "ext.oil")
    k = kernel(cfg, {"W": w, "B": b, "P": compute(10)})
    k.run(3000)
    assert got == [StatusType.E_OS_RESOURCE, StatusType.E_OK, StatusType.E_OK,
                   StatusType.E_OS_ACCESS, StatusType.E_OS_ACCESS, StatusType.E_OS_ACCESS,
                   StatusType.E_OS_STATE, StatusType.E_OS_STATE]
    # the SETEVENT alarm at 10 ms finds W suspended: an E_OS_STATE from the interrupt
    k.run(8000)
    assert (k.errors[-1].task, k.errors[-1].service, k.errors[-1].code) == (
        "", "SetEvent", StatusType.E_OS_STATE)


def test_released_task_is_the_newest_of_its_priority():
    def w(ctx):
        yield WaitEvent("EvGo")
        yield Compute(100)

    def b(ctx):
        yield Compute(100)
        yield ActivateTask("P")  # P (3) preempts B
        yield Compute(100)

    def p(ctx):
        yield SetEvent("W", "EvGo")  # W (3) becomes ready behind... nobody: P is running
        yield Compute(300)

    cfg = parse(EXT_OIL, "ext.oil")
    k = kernel(cfg, {"W": w, "B": b, "P": p})
    k.run(3000)
    # W released while P (same priority) runs: W waits for P to finish (no preemption by equals)
    assert events(k, ("start", "resume", "terminate", "ready"))[:6] == [
        (0, "start", "W"), (1000, "start", "B"), (1100, "start", "P"), (1100, "ready", "W"),
        (1400, "terminate", "P"), (1400, "resume", "W")]


def test_set_event_from_outside():
    def w(ctx):
        yield WaitEvent(("EvGo", "EvTick"))
        yield Compute(10)

    cfg = parse(EXT_OIL, "ext.oil")
    k = kernel(cfg, {"W": w, "B": compute(10), "P": compute(10)})
    k.run(500)
    assert k.set_event("W", "EvGo") == StatusType.E_OK
    k.run(500)
    assert k.stats("W").completions == 1
    with pytest.raises(IswhmError):
        k.set_event("W", "Nope")
