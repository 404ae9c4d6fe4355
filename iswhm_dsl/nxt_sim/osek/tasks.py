"""The service calls a task body yields to the kernel, and the context the body receives.

A task body is a generator function ``body(ctx)``; each ``yield`` hands the kernel one service call
and receives its :class:`StatusType` back, e.g. ``st = yield GetResource("ResRoverState")``.
``Compute(cycles, stack)`` is the only call that takes CPU time; the others are instantaneous.
Returning from the body is the same as ``yield TerminateTask()``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Generator, Protocol, Union


class KernelView(Protocol):
    """What a task body may read of the kernel (the kernel module is above this one, so no import)."""

    now: int

    @property
    def now_us(self) -> float: ...


@dataclass(frozen=True, slots=True)
class Compute:
    """Run for ``cycles`` CPU cycles with ``stack`` bytes of the task's stack in use."""

    cycles: int
    stack: int = 0


@dataclass(frozen=True, slots=True)
class GetResource:
    resource: str


@dataclass(frozen=True, slots=True)
class ReleaseResource:
    resource: str


@dataclass(frozen=True, slots=True)
class ActivateTask:
    task: str


@dataclass(frozen=True, slots=True)
class TerminateTask:
    pass


@dataclass(frozen=True, slots=True)
class ChainTask:
    task: str


@dataclass(frozen=True, slots=True)
class Schedule:
    """Explicit rescheduling point (lets a NON task give the CPU to a higher-priority ready task)."""


@dataclass(frozen=True, slots=True)
class SetRelAlarm:
    alarm: str
    increment: int  # counter ticks
    cycle: int = 0


@dataclass(frozen=True, slots=True)
class CancelAlarm:
    alarm: str


@dataclass(frozen=True, slots=True)
class WaitEvent:
    """Extended tasks: wait until one of the events in ``mask`` (names or a bit mask) is set."""

    mask: object  # str | tuple[str, ...] | int


@dataclass(frozen=True, slots=True)
class SetEvent:
    task: str
    mask: object


@dataclass(frozen=True, slots=True)
class ClearEvent:
    mask: object


@dataclass(frozen=True, slots=True)
class GetEvent:
    """Returns ``(status, mask)`` of the task's set events."""

    task: str


Service = Union[Compute, GetResource, ReleaseResource, ActivateTask, TerminateTask, ChainTask,
                Schedule, SetRelAlarm, CancelAlarm, WaitEvent, SetEvent, ClearEvent, GetEvent]


@dataclass(frozen=True, slots=True)
class TaskContext:
    """What a running job may look at: the kernel (time, statistics), its task name and job number."""

    kernel: KernelView
    task: str
    job: int  # 0-based activation number of this task

    @property
    def now(self) -> int:
        """Current time in CPU cycles."""
        return self.kernel.now

    @property
    def now_us(self) -> float:
        return self.kernel.now_us


Body = Callable[[TaskContext], Generator[Service, object, None]]
