"""The software load running on the simulated kernel and plant (nxt_sim.software, nxt_sim.world)."""
from __future__ import annotations

import statistics
from pathlib import Path

import pytest

from iswhm_dsl.nxt_sim.rover.faults import Fault, FaultSet
from iswhm_dsl.nxt_sim.osek.oil import load
from iswhm_dsl.nxt_sim.rover.plant import Rock
from iswhm_dsl.nxt_sim.rover.software import (
    FileStore,
    FixedCostReasoner,
    Message,
    MessageQueue,
    SoftwareConfig,
    software_signals,
)
from iswhm_dsl.nxt_sim.rover.world import RoverWorld

OIL = load(Path(__file__).resolve().parents[2] / "specs" / "rover" / "rover.oil")


def world(ms, **kw):
    w = RoverWorld.build(OIL, **kw)
    w.run(ms)
    return w


def speed_sd(w, t0=3000, t1=7000):
    return statistics.pstdev(s.motor_dps[1] for s in w.samples if t0 <= s.t_ms <= t1)


@pytest.fixture(scope="module")
def nominal():
    return world(10_000, seed=3, reasoner=FixedCostReasoner())


def test_nominal_mission(nominal):
    w = nominal
    st = w.software.state
    assert st.mode == "stop" and st.stop_reason == "obstacle"
    drive = [s for s in w.samples if s.mode == "drive"]
    assert drive[0].t_ms == pytest.approx(1000, abs=30)  # the command arrives at 1 s
    assert all(s.v == 0 for s in w.samples if s.t_ms < 1000)
    # stopped with the obstacle within the stop distance, but not touching it
    assert 0 < w.plant.distance() * 100 <= w.software.cfg.stop_cm + 2
    cruise = [s.motor_dps[1] for s in w.samples if 3000 <= s.t_ms <= 7000]
    assert statistics.mean(cruise) == pytest.approx(w.software.cfg.target_dps, rel=0.02)
    assert speed_sd(w) < 10 and st.toggles == 0
    assert not w.kernel.errors and w.software.resource_errors == 0
    sig = software_signals(w.kernel, w.software, 0)
    assert (sig["deadline_misses"], sig["overruns"], sig["resource_errors"], sig["stack_overflows"]) \
        == (0, 0, 0, 0)
    assert sig["fs_state"] == "ok" and sig["queue_drops"] == 0
    assert w.kernel.stats("TaskISWHM").activations == 20  # at 500, 1000, ..., 10000 ms
    assert st.iswhm_runs == 19 and st.health == {"Health_SW": 0.9}  # the last one is still running
    calls = w.software.reasoner.calls
    # Listing 1's 500 ms period; the run starts once the higher-priority tasks are done
    assert all(0 <= c[0] - 500 * (i + 1) < 5 for i, c in enumerate(calls))
    assert calls[0][1] == 50 and all(c[1] == 64 for c in calls[1:])  # readings 10..500 ms, then full
    assert all(c[2]["deadline_misses"] == 0 and c[2]["fs_state"] == "ok" for c in calls)


def test_reasoner_cost_sets_the_iswhm_response_time():
    w = world(2000, seed=3, reasoner=FixedCostReasoner(cost_us=40_000))
    s = w.kernel.stats("TaskISWHM")
    assert s.completions == 3 and s.resp_max >= w.software.cost.cycles(40_000)
    slow = world(2600, seed=3, reasoner=FixedCostReasoner(cost_us=700_000))
    sig = software_signals(slow.kernel, slow.software, 0)
    assert sig["deadline_misses"] >= 1 and sig["overruns"] >= 1  # SW_time evidence
    assert software_signals(slow.kernel, slow.software, slow.kernel.now)["overruns"] == 0


def test_spurious_touch_from_a_rock_stops_the_rover_far_from_the_obstacle():
    w = world(6000, seed=3, rocks=(Rock(0.6, "R"),))
    st = w.software.state
    assert st.mode == "stop" and st.stop_reason == "touch"
    assert w.plant.distance() > 1.0  # the obstacle is still far away
    assert st.raw.sonar_cm > 100


def test_overlapping_deadbands_make_the_controller_oscillate(nominal):
    w = world(8000, seed=3, faults=FaultSet([Fault("deadband_overlap", 0)]))
    duty = [s.duty[1] for s in w.samples if 3000 <= s.t_ms <= 7000]
    assert w.software.state.toggles > 100
    assert statistics.pstdev(duty) > 10
    assert speed_sd(w) > 3 * speed_sd(nominal)
    flag = world(8000, seed=3, software_config=SoftwareConfig(deadband_overlap=True))
    assert flag.samples == w.samples  # the configuration flag and the fault at 0 ms are the same


def test_file_store_fault_delays_signals_and_induces_oscillations(nominal):
    w = world(8000, seed=3, faults=FaultSet([Fault("fs_fault", 3000, severity=0.9)]))
    sig = software_signals(w.kernel, w.software, 0)
    assert sig["fs_failures"] > 100 and sig["queue_drops"] > 50
    assert w.software.state.input_age_ms > 100  # control acts on old data
    assert speed_sd(w, 4000, 8000) > 10 * speed_sd(nominal, 4000, 8000)


def test_file_store_fills_up():
    w = world(6000, seed=3, software_config=SoftwareConfig(fs_capacity=8000))
    assert w.software.fs.state() == "full" and w.software.fs.lost > 0
    fs = FileStore(100, 0.6, record=24)
    states = []
    for _ in range(4):
        assert fs.try_write(24, fail=False)
        states.append(fs.state())
    assert states == ["ok", "ok", "filling", "full"]  # 24, 48, 72 >= 60, 96 (4 bytes left)
    assert not fs.try_write(24, fail=False) and fs.failures == 1
    assert not fs.try_write(1, fail=True) and fs.failures == 2 and fs.used == 96


def test_message_queue_is_fixed_length():
    q = MessageQueue(2)
    assert q.push(Message(1, None)) and q.push(Message(2, None)) and not q.push(Message(3, None))
    assert q.drops == 1 and q.pop().t_ms == 1 and q.pop().t_ms == 2 and q.pop() is None


def test_world_is_deterministic():
    a = world(3000, seed=9, rocks=(Rock(0.2, "L"),))
    b = world(3000, seed=9, rocks=(Rock(0.2, "L"),))
    assert a.samples == b.samples and a.kernel.trace == b.kernel.trace
    c = world(3000, seed=10, rocks=(Rock(0.2, "L"),))
    assert a.samples != c.samples


def test_rta_of_the_costs_file_bounds_the_software_load(nominal):
    """specs/rover/rover_costs.yaml prices the software load's jobs; its RTA bound must hold for
    the load itself (and its mean CPU per job must not exceed the declared worst case)."""
    from iswhm_dsl.nxt_sim.osek.costs import load_costs
    from iswhm_dsl.nxt_sim.osek.rta import analyse

    root = Path(__file__).resolve().parents[2]
    costs = load_costs(root / "specs" / "rover" / "rover_costs.yaml", OIL)
    k = nominal.kernel
    bounds = analyse(costs.rta_tasks(OIL, k.tick_cycles), OIL.ceilings(),
                     (k.tick_cycles, costs.tick_isr_cycles))
    assert costs.tick_isr_cycles == k.tick_isr_cycles
    for name in OIL.tasks:
        s = k.stats(name)
        assert s.resp_max <= bounds[name].bound, name
        assert s.busy <= s.activations * costs.tasks[name].wcet, name
        assert s.stack_hwm <= OIL.tasks[name].stacksize


def test_world_parts():
    from iswhm_dsl.nxt_sim.rover.plant import RoverParams

    w = world(4000, seed=3, params=RoverParams(obstacle_x=0.8),
              software_config=SoftwareConfig(cmd_fwd_ms=500, stop_cm=30))
    assert w.software.state.stop_reason == "obstacle"
    assert [s.mode for s in w.samples if s.t_ms == 600] == ["drive"]
    assert 0 < w.plant.distance() <= 0.32
