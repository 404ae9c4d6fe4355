"""OSEK StatusType codes and the kernel error events the simulator reports (ErrorHook-like).

Codes 0-8 are OSEK OS 2.2's; E_OS_MISSINGEND and E_OS_STACKFAULT are AUTOSAR OS additions the
simulator needs (a task body that ends while holding a resource, a stack above STACKSIZE).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass


class StatusType(enum.IntEnum):
    E_OK = 0
    E_OS_ACCESS = 1
    E_OS_CALLEVEL = 2
    E_OS_ID = 3
    E_OS_LIMIT = 4
    E_OS_NOFUNC = 5
    E_OS_RESOURCE = 6
    E_OS_STATE = 7
    E_OS_VALUE = 8
    E_OS_MISSINGEND = 11
    E_OS_STACKFAULT = 13


@dataclass(frozen=True)
class KernelError:
    """A service call OSEK refuses (or a fault the kernel detects), as passed to the error hook."""

    time: int  # CPU cycles since StartOS
    task: str  # the calling task, or "" for the alarm/counter interrupt
    service: str  # e.g. "GetResource", "ActivateTask", "TerminateTask", "Stack"
    code: StatusType
    detail: str

    def format(self, clock_hz: int) -> str:
        who = self.task or "ISR(SysTimerCnt)"
        return (f"t={self.time * 1_000_000 / clock_hz:.1f}us {who}: {self.service} -> "
                f"{self.code.name}: {self.detail}")
