"""Physics sanity of the rover plant, each checked against a hand-derived expectation."""
from __future__ import annotations


import pytest

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.rover.faults import Fault, FaultSet
from iswhm_dsl.nxt_sim.rover.plant import G, Rock, Rover, RoverParams, SandPatch


def drive(rover, ms, duty=(75, 75)):
    rover.set_duty(*duty)
    for _ in range(ms):
        rover.step()


def test_constant_voltage_gives_the_steady_speed_of_the_torque_balance():
    r = Rover(seed=1)
    drive(r, 3000)
    w1 = r.omega[1]
    drive(r, 500)
    p = r.p
    assert abs(r.omega[1] - w1) < 0.01 * w1  # settled
    # Torque balance at steady state, no slip to first order (traction only carries rolling drag):
    # k (d V - k w) / R = b w + tau_c + r rr N  ->  w = (k d V / R - tau_c - r rr N) / (k^2 / R + b)
    n_side = p.mass * G / 2
    d, v = 0.75, r.v_batt
    w = (p.motor_k * d * v / p.motor_r - p.motor_coulomb - p.sprocket * p.rolling * n_side) / (
        p.motor_k ** 2 / p.motor_r + p.motor_visc)
    assert r.omega[1] == pytest.approx(w, rel=0.01)
    assert r.v == pytest.approx(p.sprocket * w, rel=0.03)
    assert abs(r.psi) < 1e-9  # symmetric drive goes straight


def test_battery_sags_under_load_and_recovers_at_stop():
    r = Rover(seed=2)
    for _ in range(200):
        r.step()
    rest = r.v_batt
    r.set_duty(75, 75)
    r.step()
    startup = r.v_batt
    drive(r, 2000)
    cruising = r.v_batt
    drive(r, 5, (0, 0))
    just_stopped = r.v_batt
    drive(r, 1500, (0, 0))
    recovered = r.v_batt
    p = r.p
    assert startup < rest - 0.5  # start-up current ~ d V / R per motor through R_int
    i0 = 2 * 0.75 * 0.75 * rest / p.motor_r  # battery current of two stalled motors at duty d
    assert rest - startup == pytest.approx(p.batt_r * i0, rel=0.25)
    assert startup < cruising < rest
    assert recovered > just_stopped + 0.02 and recovered > cruising
    assert abs(recovered - rest) < 0.05  # polarisation relaxes, little charge used


def test_blocked_motor_has_zero_speed_and_stall_current():
    free = Rover(seed=3)
    drive(free, 1500)
    blocked = Rover(seed=3, faults=FaultSet([Fault("motor_blocked", 0, severity=1.0, side="R")]))
    drive(blocked, 1500)
    assert blocked.omega[1] == 0.0 and blocked.sensors().motor_deg[1] == 0
    stall = 0.75 * blocked.v_batt / blocked.p.motor_r  # i = d V / R with no back-EMF
    assert blocked.current[1] == pytest.approx(stall, rel=1e-9)
    assert blocked.current[1] > 5 * free.current[1]
    assert blocked.v_batt < free.v_batt - 0.2
    assert abs(blocked.psi) > 0.5  # the left tread turns the rover about the blocked one


def test_sand_makes_the_tread_slip():
    r = Rover(seed=4, sand=(SandPatch(0.05, 10.0, "R"),))
    drive(r, 200)  # still on firm ground
    assert r.ground_speed[1] > 0.95 * r.omega[1] * r.p.sprocket
    before = r.sensors()
    drive(r, 600)  # now the right tread is in the sand
    after = r.sensors()
    assert r.ground_speed[1] < 0.5 * r.omega[1] * r.p.sprocket  # axle slower than the tread
    motor = [after.motor_deg[i] - before.motor_deg[i] for i in (0, 1)]
    axle = [after.axle_deg[i] - before.axle_deg[i] for i in (0, 1)]
    assert motor[1] > 1.5 * axle[1]
    assert motor[0] < 1.15 * axle[0]  # the left tread still grips
    assert r.psi < -0.2  # and the rover veers toward the sand side


def test_tread_stuck_fault():
    r = Rover(seed=5, faults=FaultSet([Fault("tread_stuck", 500, severity=1.0, side="R")]))
    drive(r, 500)
    before = r.sensors()
    drive(r, 1500)
    after = r.sensors()
    motor = after.motor_deg[1] - before.motor_deg[1]
    axle = after.axle_deg[1] - before.axle_deg[1]
    assert motor > 3 * max(axle, 1)


def test_ultrasonic_distance_decreases_toward_the_obstacle():
    r = Rover(seed=6, params=RoverParams(sonar_invalid_p=0.0))
    r.set_duty(75, 75)
    readings = []
    for ms in range(1, 5001):
        r.step()
        if ms % 30 == 0 and ms > 1000:
            readings.append((ms, r.sonar, r.distance()))
    # least-squares slope of the readings (cm/ms) against the true approach speed
    n = len(readings)
    mt = sum(t for t, _, _ in readings) / n
    mc = sum(c for _, c, _ in readings) / n
    slope = sum((t - mt) * (c - mc) for t, c, _ in readings) / sum((t - mt) ** 2 for t, _, _ in readings)
    assert slope == pytest.approx(-100 * r.v / 1000, rel=0.05)
    assert all(abs(c - 100 * d) <= 4 for _, c, d in readings)  # noise of 0.8 cm, rounding


def test_touch_at_contact_and_rock_bounce():
    r = Rover(seed=7, params=RoverParams(obstacle_x=0.5))
    r.set_duty(75, 75)
    first = None
    for ms in range(1, 4001):
        r.step()
        if r.touch and first is None:
            first = ms
            assert r.distance() <= 0.0005
    assert first is not None and r.touch and r.sensors().touch
    assert abs(r.v) < 0.01  # the wall stops it

    for sensitive, expected in ((True, 40), (False, 0)):
        r = Rover(seed=8, params=RoverParams(touch_rock_sensitive=sensitive),
                  rocks=(Rock(0.5, "R"),))
        r.set_duty(75, 75)
        pressed, bump = 0, 0.0
        for _ in range(4000):
            r.step()
            pressed += r.touch
            bump = max(bump, r.acc_true[2] - G)
        assert pressed == expected
        assert bump == pytest.approx(r.p.bump_acc)


def test_sensor_faults():
    faults = FaultSet([Fault("acc_stuck", 1000, 500, axis=2), Fault("ultrasonic_invalid", 2000, 300),
                       Fault("touch_spurious", 3000, 30)])
    r = Rover(seed=9, faults=faults)
    r.set_duty(60, 60)
    z_seen, sonar, touch = [], [], []
    for ms in range(1, 4001):
        r.step()
        if 1000 <= ms < 1500:
            z_seen.append(r.acc_out[2])
        if 2000 < ms < 2300 and ms % 30 == 0:
            sonar.append(r.sonar)
        touch.append(r.touch)
    assert len(set(z_seen)) == 1  # frozen
    assert r.acc_out[2] != z_seen[0]  # moving again after the fault
    assert sonar and set(sonar) == {255}
    assert sum(touch) == 30 and touch[2999] and not touch[3029]


def test_deterministic_for_a_seed():
    def run(seed):
        r = Rover(seed=seed, rocks=(Rock(0.3, "L"),), sand=(SandPatch(0.4, 0.6),))
        r.set_duty(70, 72)
        out = []
        for ms in range(3000):
            r.step()
            if ms % 10 == 0:
                out.append(r.sensors())
        return out
    assert run(11) == run(11)
    assert run(11) != run(12)


def test_bad_faults_and_params():
    for bad in (dict(kind="gremlin", onset_ms=0), dict(kind="motor_blocked", onset_ms=-1),
                dict(kind="motor_blocked", onset_ms=0, severity=2),
                dict(kind="motor_blocked", onset_ms=0, side="middle"),
                dict(kind="acc_stuck", onset_ms=0, axis=3),
                dict(kind="motor_blocked", onset_ms=0, colour="red"),
                dict(kind="motor_blocked", onset_ms="soon")):
        with pytest.raises(IswhmError) as info:
            Fault.from_mapping(bad)
        assert info.value.code == "E621"
    with pytest.raises(IswhmError) as info:
        Rover(params=RoverParams(mass=0))
    assert info.value.code == "E620"
    f = Fault.from_mapping({"kind": "touch_spurious", "onset_ms": 100, "duration_ms": 50})
    assert [f.active(t) for t in (99, 100, 149, 150)] == [False, True, True, False]
