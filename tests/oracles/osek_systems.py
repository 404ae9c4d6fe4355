"""OSEK test systems for the kernel tests: OIL text from a task list, compute-only bodies, a kernel
at 1 MHz (one cycle is one microsecond, a tick 1000 cycles) and the trace events of interest."""
from __future__ import annotations

from iswhm_dsl.nxt_sim.osek.kernel import Kernel
from iswhm_dsl.nxt_sim.osek.oil import parse
from iswhm_dsl.nxt_sim.osek.tasks import Compute

MS = 1000  # cycles per millisecond at 1 MHz


def oil(tasks, alarms=(), resources=(), appmodes=("appmode1",), extra=()):
    """OIL text: tasks = [(name, prio, "FULL"/"NON", activation, [resources], autostart)], a
    seventh element lists the task's events; ``extra`` lines go into the CPU block as they are."""
    out = ["CPU test {", "  OS LEJOS_OSEK { STATUS = EXTENDED; };"]
    out += [f"  APPMODE {m} {{}};" for m in appmodes]
    out += [f"  RESOURCE {r} {{ RESOURCEPROPERTY = STANDARD; }};" for r in resources]
    out += list(extra)
    for name, prio, sched, act, res, auto, *evs in tasks:
        lines = "".join(f" RESOURCE = {r};" for r in res)
        lines += "".join(f" EVENT = {e};" for e in (evs[0] if evs else ()))
        out.append(f"  TASK {name} {{ PRIORITY = {prio}; SCHEDULE = {sched}; ACTIVATION = {act}; "
                   f"AUTOSTART = {'TRUE' if auto else 'FALSE'}; STACKSIZE = 256;{lines} }};")
    out.append("  COUNTER SysTimerCnt { MINCYCLE = 1; MAXALLOWEDVALUE = 10000; TICKSPERBASE = 1; };")
    for i, (task, first, cycle) in enumerate(alarms):
        auto = (f"AUTOSTART = TRUE {{ ALARMTIME = {first}; CYCLETIME = {cycle}; }};" if first
                else "AUTOSTART = FALSE;")
        out.append(f"  ALARM al{i}_{task} {{ COUNTER = SysTimerCnt; ACTION = ACTIVATETASK "
                   f"{{ TASK = {task}; }}; {auto} }};")
    out.append("};")
    return parse("\n".join(out), "test.oil")


def compute(*cycles):
    def body(ctx):
        for c in cycles:
            yield Compute(c)
    return body


def kernel(cfg, bodies, **kw):
    return Kernel(cfg, bodies, clock_hz=1_000_000, **kw)


def events(k, kinds=("start", "preempt", "resume", "terminate")):
    return [(e.time, e.kind, e.task) for e in k.trace if e.kind in kinds]
