"""The task set an OIL file describes, as the simulator needs it: tasks, resources, counters, alarms,
events, and what follows from them (OSEK ceiling priorities, event masks, alarm periods)."""
from __future__ import annotations

from dataclasses import dataclass, field

from iswhm_dsl.errors import Diagnostic, Span

RES_SCHEDULER = "RES_SCHEDULER"


@dataclass(frozen=True)
class OilTask:
    name: str
    priority: int
    preemptive: bool  # SCHEDULE = FULL
    activation: int
    autostart: bool
    appmodes: tuple[str, ...]
    stacksize: int
    resources: tuple[str, ...]
    events: tuple[str, ...]
    span: Span


@dataclass(frozen=True)
class OilResource:
    name: str
    property: str  # STANDARD | LINKED | INTERNAL
    linked_to: str
    span: Span


@dataclass(frozen=True)
class OilCounter:
    name: str
    mincycle: int
    maxallowedvalue: int
    ticksperbase: int
    span: Span


@dataclass(frozen=True)
class OilAlarm:
    name: str
    counter: str
    action: str  # ACTIVATETASK | SETEVENT | ALARMCALLBACK
    task: str
    event: str
    autostart: bool
    alarmtime: int
    cycletime: int
    appmodes: tuple[str, ...]
    span: Span


@dataclass(frozen=True)
class OilEvent:
    name: str
    mask: str
    span: Span


@dataclass
class OilConfig:
    """A task set as the simulator needs it. Objects keep file order."""

    path: str
    cpu: str
    os_name: str
    os_attrs: dict[str, str]
    appmodes: tuple[str, ...]
    tasks: dict[str, OilTask]
    resources: dict[str, OilResource]
    counters: dict[str, OilCounter]
    alarms: dict[str, OilAlarm]
    events: dict[str, OilEvent]
    warnings: list[Diagnostic] = field(default_factory=list)

    def users(self, resource: str) -> tuple[str, ...]:
        return tuple(t.name for t in self.tasks.values() if resource in t.resources)

    @property
    def uses_res_scheduler(self) -> bool:
        return self.os_attrs.get("USERESSCHEDULER") == "TRUE"

    def ceiling(self, resource: str) -> int:
        """OSEK ceiling priority: the highest priority of the tasks that declare the resource
        (RES_SCHEDULER, when USERESSCHEDULER = TRUE, has the highest priority of all tasks)."""
        if resource == RES_SCHEDULER and self.uses_res_scheduler:
            return max(t.priority for t in self.tasks.values())
        prios = [self.tasks[t].priority for t in self.users(resource)]
        return max(prios) if prios else -1

    def ceilings(self) -> dict[str, int]:
        out = {r: self.ceiling(r) for r in self.resources}
        if self.uses_res_scheduler:
            out[RES_SCHEDULER] = self.ceiling(RES_SCHEDULER)
        return out

    def event_masks(self) -> dict[str, int]:
        """Bit mask of every EVENT: the given MASK, or (AUTO) the lowest bit no explicit mask uses."""
        taken = 0
        for e in self.events.values():
            if e.mask != "AUTO":
                taken |= int(e.mask)
        out, bit = {}, 1
        for e in self.events.values():
            if e.mask != "AUTO":
                out[e.name] = int(e.mask)
                continue
            while taken & bit:
                bit <<= 1
            out[e.name] = bit
            taken |= bit
        return out

    def event_period_ticks(self, task: str) -> int | None:
        """Cycle time (counter ticks) of the first cyclic autostart SETEVENT alarm aimed at ``task``."""
        for a in self.alarms.values():
            if a.action == "SETEVENT" and a.task == task and a.autostart and a.cycletime > 0:
                return a.cycletime
        return None

    def period_ticks(self, task: str) -> int | None:
        """Cycle time (counter ticks) of the first cyclic autostart alarm that activates ``task``."""
        for a in self.alarms.values():
            if a.action == "ACTIVATETASK" and a.task == task and a.autostart and a.cycletime > 0:
                return a.cycletime
        return None
