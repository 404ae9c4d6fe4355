"""The FaultKind registry: every kind documented, every kind's node a HEALTH node of the rover."""
from __future__ import annotations

import doctest
import re
from pathlib import Path

import pytest

from iswhm_dsl.bundled import SCENARIOS
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.rover import fault_kinds
from iswhm_dsl.nxt_sim.rover.fault_kinds import SCENARIO_KINDS, FaultKind
from iswhm_dsl.nxt_sim.rover.faults import Fault
from iswhm_dsl.nxt_sim.rover.scenario import load_model, load_scenario

DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_docs_scenarios_table_lists_every_kind_as_the_registry_states_it():
    text = (DOCS / "scenarios.md").read_text()
    text = text[text.index("### Fault kinds"):text.index("## The seven scenarios")]
    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| `([a-z_]+)` \|.*$", text, re.M)}
    for kind in FaultKind:
        assert kind.value in rows, f"docs/scenarios.md has no row for {kind.value}"
        cells = [c.strip() for c in rows[kind.value].strip("|").split("|")]
        assert cells[1:5] == [kind.domain, kind.per or "–", f"`{kind.health}`",
                              "yes" if kind in SCENARIO_KINDS else "no"], kind.value


def test_every_kind_names_health_nodes_of_the_rover():
    sc = load_scenario(SCENARIOS / "nominal.yaml")
    health = {v.name for v in load_model(sc.spec).variables if v.kind is not None and v.kind.value == "HEALTH"}
    for kind in FaultKind:
        assert kind.domain in ("plant", "software") and kind.per in ("side", "axis", None)
        assert ("{side}" in kind.health) == (kind.per == "side") and ("{axis}" in kind.health) == (kind.per == "axis")
        for side in "LR":
            for axis in range(3):
                assert kind.health_node(side, axis) in health


def test_a_kind_is_its_name():
    assert FaultKind.ACC_STUCK == "acc_stuck" and f"{FaultKind.ACC_STUCK}" == "acc_stuck"
    assert {"acc_stuck": 1}[FaultKind.ACC_STUCK] == 1 and {FaultKind.ACC_STUCK: 1}["acc_stuck"] == 1
    assert Fault("acc_stuck", 0.0).kind is FaultKind.ACC_STUCK
    with pytest.raises(IswhmError, match="unknown fault kind 'acc_stock'"):
        Fault("acc_stock", 0.0)


def test_fault_kinds_doctest():
    assert doctest.testmod(fault_kinds).failed == 0
