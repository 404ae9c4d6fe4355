"""Fault injections: what goes wrong, when, for how long and how badly.

A :class:`Fault` is data; the plant (plant.py) and the software load (software.py) ask a
:class:`FaultSet` which faults of their kinds are active at a time and apply them. The kinds, and
what each does, are the :class:`~iswhm_dsl.nxt_sim.rover.fault_kinds.FaultKind` registry.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.nxt_sim.rover.fault_kinds import FaultKind

SIDES = ("L", "R")


@dataclass(frozen=True)
class Fault:
    kind: FaultKind  # given as a FaultKind or its name
    onset_ms: float
    duration_ms: float | None = None  # None: lasts to the end of the run
    severity: float = 1.0  # in [0, 1]
    side: str = "R"  # motor and tread faults
    axis: int = 0  # accelerometer faults: 0 = x, 1 = y, 2 = z
    span: Span | None = None

    def __post_init__(self) -> None:
        where = self.span
        try:
            object.__setattr__(self, "kind", FaultKind(self.kind))
        except ValueError:
            raise IswhmError.at("E621", f"unknown fault kind {self.kind!r}", where,
                                f"one of {', '.join(sorted(FaultKind))}") from None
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

    def active(self, kind: FaultKind, t_ms: float, side: str | None = None,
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

    def severity(self, kind: FaultKind, t_ms: float, side: str | None = None,
                 axis: int | None = None) -> float:
        f = self.active(kind, t_ms, side, axis)
        return 0.0 if f is None else f.severity
