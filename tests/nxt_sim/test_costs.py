"""The cost model and the costs file's flattening of nested critical sections."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from iswhm_dsl.errors import SpecError
from iswhm_dsl.nxt_sim.osek.costs import EDGE_CYCLES, OP_CYCLES, CostModel, parse_costs
from iswhm_dsl.nxt_sim.osek.oil import load

OIL = load(Path(__file__).resolve().parents[2] / "specs" / "rover" / "rover.oil")


def test_cycles_and_circuit_pass():
    m = CostModel()
    assert m.cycles(1000) == 48_000 and m.us(48) == 1.0
    c = OP_CYCLES["float32"]
    # 100 additions and 150 multiplications, evaluated and differentiated (2 passes), by hand
    per_add = c["add"] + 2 * c["load"] + c["overhead"]
    per_mul = c["mul"] + 2 * c["load"] + c["overhead"]
    assert m.circuit_pass(100, 150) == 2 * (100 * per_add + 150 * per_mul)
    assert m.circuit_pass(100, 150, "q15") < m.circuit_pass(100, 150, "q31") < m.circuit_pass(100, 150)
    with pytest.raises(SpecError) as info:
        m.circuit_pass(1, 1, "float64")
    assert info.value.code == "E613"


def test_reasoning_is_priced_per_edge_from_the_measured_table():
    m = CostModel()
    for target, per_edge in EDGE_CYCLES.items():
        assert m.reasoning(2262, target) == math.ceil(2262 * per_edge)
    assert m.reasoning(100, "q15") < m.reasoning(100, "q31") < m.reasoning(100, "bfp32") < m.reasoning(100, "float32")
    with pytest.raises(SpecError) as info:
        m.reasoning(1, "float64")
    assert info.value.code == "E613"


def test_nested_sections_are_flattened_in_order():
    doc = {"tasks": {name: {"wcet_us": 10} for name in OIL.tasks}}
    doc["tasks"]["TaskComm"] = {"stack": 100, "body": [
        {"compute_us": 1},
        {"resource": "ResMsgQueue", "body": [
            {"compute_us": 2},
            {"resource": "ResFileStore", "body": [{"compute_cycles": 96, "stack": 300}]},
            {"compute_us": 3}]},
        {"compute_us": 4}]}
    costs = parse_costs(json.dumps(doc), "c.json", OIL)
    comm = costs.tasks["TaskComm"]
    assert [(o.kind, o.resource or o.cycles) for o in comm.ops] == [
        ("compute", 48), ("get", "ResMsgQueue"), ("compute", 96), ("get", "ResFileStore"),
        ("compute", 96), ("release", "ResFileStore"), ("compute", 144), ("release", "ResMsgQueue"),
        ("compute", 192)]
    assert comm.wcet == 48 + 96 + 96 + 144 + 192
    assert sorted(comm.sections) == [("ResFileStore", 96), ("ResMsgQueue", 96 + 96 + 144)]
    assert comm.max_stack == 300 and comm.ops[0].stack == 100
    tasks = {t.name: t for t in costs.rta_tasks(OIL, 48_000)}
    assert tasks["TaskComm"].period == 10 * 48_000 and tasks["TaskISWHM"].deadline == 500 * 48_000


def test_nested_same_resource_is_refused():
    doc = {"tasks": {name: {"wcet_us": 10} for name in OIL.tasks}}
    doc["tasks"]["TaskComm"] = {"body": [{"resource": "ResMsgQueue", "body": [
        {"resource": "ResMsgQueue", "body": [{"compute_us": 1}]}]}]}
    with pytest.raises(SpecError) as info:
        parse_costs(json.dumps(doc, indent=1), "c.json", OIL)
    assert info.value.code == "E613" and info.value.span.line > 1


def test_mutated_costs_files_give_located_errors_not_tracebacks():
    import random

    text = (Path(__file__).resolve().parents[2] / "specs" / "rover" / "rover_costs.yaml").read_text()
    pieces = [":", "-", "[", "]", "{", "}", "\n  ", "  ", "*a", "&a", "!!python/object", "1e400",
              "-5", "nan", "resource: X", "body:", "null", '"', "\t"]
    rng = random.Random(2718)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(250):
        chars = list(text)
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(chars))
            if rng.random() < 0.5:
                del chars[i:i + rng.randint(1, 8)]
            else:
                chars.insert(i, rng.choice(pieces))
        try:
            parse_costs("".join(chars), "fuzz.yaml", OIL)
            outcomes["ok"] += 1
        except SpecError as exc:
            outcomes["error"] += 1
            assert exc.code.startswith("E61") and exc.span.path == "fuzz.yaml", exc.format()
    assert outcomes["ok"] > 10 and outcomes["error"] > 50


@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", "1e13", "true", "'10'"])
def test_non_finite_or_absurd_numbers_are_refused(value):
    doc = "tasks:\n" + "".join(f"  {n}: {{wcet_us: 10}}\n" for n in OIL.tasks if n != "TaskLog")
    doc += f"  TaskLog: {{wcet_us: {value}}}\n"
    with pytest.raises(SpecError) as info:
        parse_costs(doc, "c.yaml", OIL)
    assert info.value.code == "E613" and info.value.span.line == 6
