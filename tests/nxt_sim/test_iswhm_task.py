"""The ISWHM task (nxt_sim/rover/iswhm_task.py) inside the simulated rover: its cycle cost, its evidence
(against the preprocessing oracle over every pushed sample), its posteriors (against exact
variable elimination) and the certified-floor flag."""
from __future__ import annotations

from pathlib import Path

import pytest

from iswhm_dsl.model import Kind
from iswhm_dsl.nxt_sim.osek.costs import CostModel
from iswhm_dsl.nxt_sim.rover.iswhm_task import Commands, IswhmTask, certified_floor_raw
from iswhm_dsl.nxt_sim.rover.scenario import DEFAULT_OIL, _compiled, _load_model

from codegen.test_preprocess import oracle_run  # the preprocessing oracle (tests/codegen)
from oracles.rover_oracle import ve_marginal

SPEC = str(Path(__file__).resolve().parents[2] / "specs" / "rover" / "rover.yaml")


@pytest.fixture(scope="module")
def rover():
    import os

    mtime = os.path.getmtime(SPEC)
    return _load_model(SPEC, mtime), _compiled(SPEC, mtime)


class LoggingTask(IswhmTask):
    """Records every (signal index, value) the task pushes, and where each evidence request fell."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.stream = []

    def _push(self, name, value):
        if name in self._sig:
            self.stream.append(("p", self._sig[name], value))
        super()._push(name, value)

    def reason(self, snapshot, t_ms, signals):
        out = super().reason(snapshot, t_ms, signals)
        self.stream.append(("e",))
        return out


def run_world(task, ms=3000, faults=()):
    from iswhm_dsl.nxt_sim.osek import oil
    from iswhm_dsl.nxt_sim.rover.faults import FaultSet
    from iswhm_dsl.nxt_sim.rover.plant import RoverParams
    from iswhm_dsl.nxt_sim.rover.software import SoftwareConfig
    from iswhm_dsl.nxt_sim.rover.world import RoverWorld

    world = RoverWorld.build(oil.load(DEFAULT_OIL), seed=4, faults=FaultSet(faults),
                             params=RoverParams(obstacle_x=2.5),
                             software_config=SoftwareConfig(cmd_fwd_ms=task.commands.fwd_ms, seed=4),
                             reasoner=task)
    world.run(ms)
    return world


@pytest.mark.parametrize("target, built", [("bfp32", "bfp32"), ("q31", "q31@30")])
def test_cycle_cost_is_the_generated_cs_measured_worst_case(rover, target, built):
    """The task is charged what the certified C costs on the ARM7: one reasoning cycle with no evidence,
    traced under qemu-arm (the oracle), within 1 % (EDGE_CYCLES must be re-measured when the C changes)."""
    from iswhm_dsl.codegen import arm_report, tables_c
    from iswhm_dsl.tables.emulate import clamps_of
    from iswhm_dsl.tables.layout import build_tables
    from iswhm_dsl.targets.registry import get_target

    missing = arm_report.missing_tools()
    if missing:
        pytest.skip(f"needs {', '.join(missing)} (Debian: gcc-arm-none-eabi qemu-user)")
    model, circuit = rover
    task = IswhmTask(model, circuit, target=target, floor_raw=0)
    assert task.eval.t.name == built
    t = build_tables(circuit, get_target(built), "rover", clamps_of(model), model.health_outputs())
    files = tables_c.render_all(t, {"model": "rover", "target": built})
    rep = arm_report.report(files, "rover", t.n_vars, {"none": [-1] * t.n_vars}, modes=("arm",))
    measured = rep["modes"]["arm"]["cycles"]["none"]["cycles"]
    assert task.cycles(CostModel()) == pytest.approx(measured, rel=0.01)


def test_evidence_and_posteriors_inside_the_running_world(rover):
    model, circuit = rover
    task = LoggingTask(model, circuit, target="bfp32", commands=Commands(fwd_ms=1200))
    world = run_world(task, 3100)  # the job released at 3000 ms finishes within 100 ms
    k = world.kernel
    assert len(task.records) == k.stats("TaskISWHM").completions == 6
    assert world.software.state.health == task.records[-1].posteriors  # published under ResRoverState
    assert k.stats("TaskISWHM").busy >= 6 * task.cycles(world.software.cost)
    # evidence: the oracle over exactly the samples pushed (full history, exact rationals)
    expected = oracle_run(model, task.stream)
    for rec, states in zip(task.records, expected):
        shown = {v.name: v.states[s] for v, s in ((model[pv.name], st) for pv, st in zip(task.plan.vars, states))
                 if s >= 0}
        assert rec.evidence == shown
    assert task.records[0].evidence["Cmd_fwd"] == "idle" and task.records[-1].evidence["Cmd_fwd"] == "on"
    assert task.records[-1].evidence["L_motor.motorspd"] == "positive"
    # posteriors: bfp32 emulation vs exact variable elimination in float64
    for rec in (task.records[0], task.records[-1]):
        for h in model.of_kind(Kind.HEALTH):
            exact = ve_marginal(model, rec.evidence, h.name)[h.states[0]]
            assert rec.posteriors[h.name] == pytest.approx(exact, abs=1e-6)


def test_q31_flags_evidence_below_the_certified_floor(rover):
    from iswhm_dsl.targets.registry import get_target
    from iswhm_dsl.verify.analysis.bounds import analyse, fixed_ranges

    model, circuit = rover
    health = [model.index(v.name) for v in model.of_kind(Kind.HEALTH)]
    floor = certified_floor_raw(model, circuit, "q31")
    # a bare q31 is what `iswhm tables --target q31` builds: Q1.31 overflows the rover, Q2.30 does not
    assert fixed_ranges(circuit, get_target("q31")).overflows and not fixed_ranges(circuit, get_target("q31@30")).overflows
    assert floor == analyse(circuit, get_target("q31@30"), health).floor_raw > 0
    assert certified_floor_raw(model, circuit, "bfp32") == 0
    normal = IswhmTask(model, circuit, target="q31", commands=Commands(fwd_ms=1200), floor_raw=floor)
    assert normal.eval.t.name == "q31@30"
    run_world(normal, 1500)
    assert not any(r.below_floor for r in normal.records)
    for rec in normal.records:  # q31 within the certificate's 1 % above the floor
        exact = ve_marginal(model, rec.evidence, "Health_SW")["ok"]
        assert rec.posteriors["Health_SW"] == pytest.approx(exact, abs=0.01)
    strict = IswhmTask(model, circuit, target="q31", commands=Commands(fwd_ms=1200), floor_raw=(1 << 31) - 1)
    run_world(strict, 1500)
    assert all(r.below_floor for r in strict.records)
