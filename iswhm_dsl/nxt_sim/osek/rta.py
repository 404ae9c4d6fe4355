"""Classic response-time analysis for an OSEK task set (Joseph & Pandya, Audsley et al.).

    R_i = C_i + B_i + sum_{j in hep(i)} ceil(R_i / T_j) C_j  (+ ceil(R_i / T_isr) C_isr)

solved by fixed-point iteration from R_i = C_i + B_i. ``hep(i)`` are the other tasks of priority
>= prio_i (equal priorities are counted as interference: FIFO order makes that an over-estimate,
never an under-estimate). The blocking ``B_i`` is the OSEK priority ceiling protocol's: the longest
critical section of a lower-priority task on a resource whose ceiling is >= prio_i, or the whole
execution time of a lower-priority non-preemptive (SCHEDULE = NON) task, whichever is larger. The
bound holds while R_i <= T_i; a longer busy period is reported as "no bound" (unschedulable).
All times are integers (CPU cycles).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping


@dataclass(frozen=True)
class RtaTask:
    name: str
    priority: int
    wcet: int
    period: int
    deadline: int
    preemptive: bool = True
    sections: tuple[tuple[str, int], ...] = ()  # every critical section: (resource, length)


@dataclass(frozen=True)
class RtaResult:
    name: str
    bound: int | None  # worst-case response time, None if the busy period exceeds the period
    blocking: int
    schedulable: bool


def ceilings_from_sections(tasks: Iterable[RtaTask]) -> dict[str, int]:
    out: dict[str, int] = {}
    for t in tasks:
        for res, _ in t.sections:
            out[res] = max(out.get(res, t.priority), t.priority)
    return out


def blocking(task: RtaTask, tasks: Iterable[RtaTask], ceilings: Mapping[str, int]) -> int:
    """Longest time ``task`` can wait for one lower-priority task (ceiling protocol, NON tasks)."""
    worst = 0
    for low in tasks:
        if low.priority >= task.priority:
            continue
        if not low.preemptive:
            worst = max(worst, low.wcet)
        for res, length in low.sections:
            if ceilings.get(res, low.priority) >= task.priority:
                worst = max(worst, length)
    return worst


def response_time(task: RtaTask, tasks: list[RtaTask], ceilings: Mapping[str, int],
                  isr: tuple[int, int] | None = None) -> RtaResult:
    b = blocking(task, tasks, ceilings)
    interferers = [t for t in tasks if t is not task and t.priority >= task.priority]
    isr_period, isr_cost = isr if isr and isr[1] > 0 else (1, 0)
    r = task.wcet + b
    while True:
        demand = task.wcet + b + sum(-(-r // j.period) * j.wcet for j in interferers)
        demand += -(-r // isr_period) * isr_cost
        if demand > task.period:
            return RtaResult(task.name, None, b, False)
        if demand == r:
            return RtaResult(task.name, r, b, r <= task.deadline)
        r = demand


def analyse(tasks: list[RtaTask], ceilings: Mapping[str, int] | None = None,
            isr: tuple[int, int] | None = None) -> dict[str, RtaResult]:
    """Response-time bounds of every task; ``isr`` = (period, cost) of the counter interrupt."""
    ceil = dict(ceilings) if ceilings is not None else ceilings_from_sections(tasks)
    return {t.name: response_time(t, tasks, ceil, isr) for t in tasks}
