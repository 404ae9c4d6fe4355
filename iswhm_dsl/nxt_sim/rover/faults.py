"""Fault injections: what goes wrong, when, for how long and how badly.

A :class:`Fault` is data; the plant (rover.py) and the software load (software.py) ask a
:class:`FaultSet` which faults of their kinds are active at a time and apply them. Plant kinds
change the physics or a sensor, software kinds change the software's behaviour.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from iswhm_dsl.errors import IswhmError, Span

PLANT_KINDS = {
    "motor_blocked": "the motor of `side` is braked by a torque of severity x 1 N m (>= 0.6 stalls it)",
    "tread_stuck": "the tread of `side` is stuck in sand: traction falls and sinkage resistance rises",
    "acc_stuck": "accelerometer `axis` holds the value it had at onset",
    "acc_noisy": "accelerometer `axis` gets 1 + 20 x severity times its noise",
    "touch_spurious": "the touch sensor reads pressed while active (a spurious pulse)",
    "ultrasonic_invalid": "each sonar sample is invalid (255) with probability severity",
    "battery_weak": "the battery's internal resistance grows by 1 + 4 x severity",
}
SOFTWARE_KINDS = {
    "fs_fault": "file-store writes fail and are retried (severity = share of failing writes)",
    "deadband_overlap": "the speed controller's push and coast dead-bands overlap (a design flaw)",
}
SIDES = ("L", "R")


@dataclass(frozen=True)
class Fault:
    kind: str
    onset_ms: float
    duration_ms: float | None = None  # None: lasts to the end of the run
    severity: float = 1.0  # in [0, 1]
    side: str = "R"  # motor and tread faults
    axis: int = 0  # accelerometer faults: 0 = x, 1 = y, 2 = z
    span: Span | None = None

    def __post_init__(self) -> None:
        where = self.span
        if self.kind not in PLANT_KINDS and self.kind not in SOFTWARE_KINDS:
            raise IswhmError.at("E621", f"unknown fault kind {self.kind!r}", where,
                                f"one of {', '.join(sorted(PLANT_KINDS | SOFTWARE_KINDS))}")
        if not self.onset_ms >= 0:
            raise IswhmError.at("E621", f"fault onset {self.onset_ms} ms must be >= 0", where)
        if self.duration_ms is not None and not self.duration_ms > 0:
            raise IswhmError.at("E621", f"fault duration {self.duration_ms} ms must be > 0", where)
        if not 0.0 <= self.severity <= 1.0:
            raise IswhmError.at("E621", f"fault severity {self.severity} must be within [0, 1]", where)
        if self.side not in SIDES:
            raise IswhmError.at("E621", f"fault side {self.side!r} must be L or R", where)
        if self.axis not in (0, 1, 2):
            raise IswhmError.at("E621", f"accelerometer axis {self.axis} must be 0, 1 or 2", where)

    def active(self, t_ms: float) -> bool:
        if t_ms < self.onset_ms:
            return False
        return self.duration_ms is None or t_ms < self.onset_ms + self.duration_ms

    @classmethod
    def from_mapping(cls, data: Mapping, span: Span | None = None) -> "Fault":
        allowed = {"kind", "onset_ms", "duration_ms", "severity", "side", "axis"}
        unknown = set(data) - allowed
        if unknown:
            raise IswhmError.at("E621", f"unknown fault field(s) {', '.join(sorted(unknown))}", span,
                                f"allowed: {', '.join(sorted(allowed))}")
        if "kind" not in data or "onset_ms" not in data:
            raise IswhmError.at("E621", "a fault needs kind and onset_ms", span)
        try:
            return cls(str(data["kind"]), float(data["onset_ms"]),
                       None if data.get("duration_ms") is None else float(data["duration_ms"]),
                       float(data.get("severity", 1.0)), str(data.get("side", "R")),
                       int(data.get("axis", 0)), span)
        except (TypeError, ValueError) as exc:
            raise IswhmError.at("E621", f"bad fault value: {exc}", span) from None


class FaultSet:
    """The faults of one run, queried by kind (and side/axis) at a time."""

    def __init__(self, faults: Iterable[Fault] = ()):
        self.faults = tuple(faults)

    def __bool__(self) -> bool:
        return bool(self.faults)

    def active(self, kind: str, t_ms: float, side: str | None = None,
               axis: int | None = None) -> Fault | None:
        """The most severe active fault of ``kind`` (ties: the first listed), or None."""
        best = None
        for f in self.faults:
            if f.kind != kind or not f.active(t_ms):
                continue
            if side is not None and f.side != side:
                continue
            if axis is not None and f.axis != axis:
                continue
            if best is None or f.severity > best.severity:
                best = f
        return best

    def severity(self, kind: str, t_ms: float, side: str | None = None,
                 axis: int | None = None) -> float:
        f = self.active(kind, t_ms, side, axis)
        return 0.0 if f is None else f.severity
