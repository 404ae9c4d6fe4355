"""Which HEALTH node a fault should pull below 0.5: the ground truth a diagnosis is scored against.

The node of each kind is the :class:`~iswhm_dsl.nxt_sim.rover.fault_kinds.FaultKind` registry's
``health``, the same mapping the scenario specs state in their ``expect: culprit:``
(tests/nxt_sim/test_campaign.py checks every spec against it). Only the scorer reads it; the health
model never does.

>>> from iswhm_dsl.nxt_sim.rover.faults import Fault
>>> expected_health(Fault("motor_blocked", 6000.0, side="L"))
'L_motor.health'
"""
from __future__ import annotations

from iswhm_dsl.nxt_sim.rover.faults import Fault

NOMINAL = "none"  # the class of a run without a fault (and of a run with no alarm)


def expected_health(fault: Fault) -> str:
    """The HEALTH node ``fault`` should be diagnosed as."""
    return fault.kind.health_node(fault.side, fault.axis)


def expected_class(faults) -> str:
    """The true class of a run: ``none`` without faults, else the one node all its faults map to."""
    nodes = sorted({expected_health(f) for f in faults})
    if not nodes:
        return NOMINAL
    if len(nodes) > 1:
        raise ValueError(f"faults map to several health nodes: {', '.join(nodes)}")
    return nodes[0]
