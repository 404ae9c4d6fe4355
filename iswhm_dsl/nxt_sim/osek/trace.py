"""Kernel traces turned into what plots need: execution intervals per task (a Gantt chart)."""
from __future__ import annotations

from typing import Iterable

from iswhm_dsl.nxt_sim.osek.kernel_records import TraceEvent


def execution_intervals(trace: Iterable[TraceEvent], end: int) -> list[tuple[str, int, int]]:
    """(task, start, stop) in cycles for every stretch a task held the CPU, in time order.

    A stretch opens at ``start``/``resume`` and closes at ``preempt``/``terminate``/``wait`` (or at ``end``
    for the job still running). The counter interrupt's own time is not cut out.
    """
    out: list[tuple[str, int, int]] = []
    running: tuple[str, int] | None = None
    for ev in trace:
        if ev.kind in ("start", "resume"):
            if running is not None and running[1] < ev.time:
                out.append((running[0], running[1], ev.time))
            running = (ev.task, ev.time)
        elif ev.kind in ("preempt", "terminate", "wait") and running is not None and \
                running[0] == ev.task:
            if running[1] < ev.time:
                out.append((ev.task, running[1], ev.time))
            running = None
    if running is not None and running[1] < end:
        out.append((running[0], running[1], end))
    return out
