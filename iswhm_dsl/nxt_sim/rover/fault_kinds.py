"""Every fault kind the simulator can inject, in one registry.

The scenario loader accepts these kinds only (faults.py), the plant and the software load apply
them (plant.py, software.py), the scorer reads the HEALTH node each should pull below 0.5
(fault_classes.py) and the campaign draws them (campaign/draw.py). A member is its name as a
string, ``FaultKind.ACC_STUCK == "acc_stuck"``, so specs, mixes and JSON reports keep the plain
names; docs/scenarios.md lists every kind (the test suite checks it).

>>> FaultKind("motor_blocked").health_node(side="L", axis=0)
'L_motor.health'
"""
from __future__ import annotations

from enum import Enum


class FaultKind(str, Enum):
    """A fault kind with what it acts on (``domain``: plant or software), the part a fault picks
    (``per``: ``side`` L/R, ``axis`` 0/1/2, or None), the HEALTH node it should be diagnosed as
    (``health``, with ``{side}``/``{axis}`` filled in from the fault) and what it does."""

    def __new__(cls, name: str, domain: str, per: str | None, health: str, description: str):
        member = str.__new__(cls, name)
        member._value_ = name
        member.domain = domain
        member.per = per
        member.health = health
        member.description = description
        return member

    # a member prints, formats and hashes as its name (Python 3.10's Enum hashes the member name)
    __str__ = str.__str__
    __format__ = str.__format__
    __hash__ = str.__hash__

    MOTOR_BLOCKED = ("motor_blocked", "plant", "side", "{side}_motor.health",
                     "the motor of `side` is braked by a torque of severity x 1 N m (>= 0.6 stalls it)")
    TREAD_STUCK = ("tread_stuck", "plant", "side", "{side}_motor.tread_health",
                   "the tread of `side` is stuck in sand: traction falls and sinkage resistance rises")
    ACC_STUCK = ("acc_stuck", "plant", "axis", "acc[{axis}].health",
                 "accelerometer `axis` holds the value it had at onset")
    ACC_NOISY = ("acc_noisy", "plant", "axis", "acc[{axis}].health",
                 "accelerometer `axis` gets 1 + 20 x severity times its noise")
    # Health_SW: the control software stops on the raw touch pulse (Fig. 7)
    TOUCH_SPURIOUS = ("touch_spurious", "plant", None, "Health_SW",
                      "the touch sensor reads pressed while active (a spurious pulse)")
    ULTRASONIC_INVALID = ("ultrasonic_invalid", "plant", None, "Health_obstacle",
                          "each sonar sample is invalid (255) with probability severity")
    BATTERY_WEAK = ("battery_weak", "plant", None, "Health_batt",
                    "the battery's internal resistance grows by 1 + 4 x severity")
    FS_FAULT = ("fs_fault", "software", None, "Health_FS",
                "file-store writes fail and are retried (severity = share of failing writes)")
    DEADBAND_OVERLAP = ("deadband_overlap", "software", None, "Health_SW",
                        "the speed controller's push and coast dead-bands overlap (a design flaw)")

    def health_node(self, side: str, axis: int) -> str:
        """The HEALTH node a fault of this kind on ``side`` / ``axis`` should be diagnosed as."""
        return self.health.format(side=side, axis=axis)


# The kinds a bundled scenario spec covers, in the order of the campaign's default mix
# (``--mix scenarios``; the order fixes which kind a run's draw picks).
SCENARIO_KINDS = (FaultKind.MOTOR_BLOCKED, FaultKind.TREAD_STUCK, FaultKind.ACC_NOISY, FaultKind.TOUCH_SPURIOUS,
                  FaultKind.DEADBAND_OVERLAP, FaultKind.FS_FAULT)
