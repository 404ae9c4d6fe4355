"""The rover plant: two DC-motor treads, battery, terrain, and the NXT's sensors, at a 1 ms step.

Physics (docs/simulator.md gives the equations): each tread's motor is a DC motor with back-EMF
(current i = (d V_bat - k w) / R, torque k i) driving the tread against viscous and Coulomb
friction; the tread pushes the body through a smooth traction law F = mu N tanh(slip / v_slip), so
a tread that loses grip (sand) spins faster than the ground moves under it; the body moves by
differential-drive (skid-steer) kinematics. The battery has an open-circuit voltage falling with
charge, an internal resistance (the voltage drops under load) and a polarisation RC branch (it
recovers over ~0.5 s after a stop). Sensors: motor encoders and a second axle (ground) rotation
sensor per side, in whole degrees; an ultrasonic range (cm, 255 = invalid) sampled every 30 ms;
a touch bumper (pressed at contact, bounced by rocks when `touch_rock_sensitive`); a 3-axis
accelerometer (m/s^2); the battery voltage (mV). Noise comes from a seeded NumPy Generator, so a
seed gives the same run bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.rover.fault_kinds import FaultKind
from iswhm_dsl.nxt_sim.rover.faults import FaultSet

G = 9.81
DEG = 180.0 / math.pi
NOISE_BLOCK = 1024
# The kinds the plant applies, bound once: looking a member up on the Enum class costs about a
# microsecond, which the 1 ms step would pay several times over.
(MOTOR_BLOCKED, TREAD_STUCK, ACC_STUCK, ACC_NOISY, TOUCH_SPURIOUS, ULTRASONIC_INVALID,
 BATTERY_WEAK) = (FaultKind.MOTOR_BLOCKED, FaultKind.TREAD_STUCK, FaultKind.ACC_STUCK, FaultKind.ACC_NOISY,
                  FaultKind.TOUCH_SPURIOUS, FaultKind.ULTRASONIC_INVALID, FaultKind.BATTERY_WEAK)


@dataclass(frozen=True)
class Rock:
    x: float  # m, where the rock lies
    side: str = "R"
    height: float = 1.0  # relative size: scales the bump


@dataclass(frozen=True)
class SandPatch:
    x0: float
    x1: float
    side: str = "R"  # "L", "R" or "both"
    mu: float = 0.15  # soft sand: the tread loses most of its grip ...
    rolling: float = 0.6  # ... and sinks in


@dataclass(frozen=True)
class RoverParams:
    """Physical constants of the Lego NXT rover (SI units); defaults are documented estimates."""

    dt: float = 0.001
    mass: float = 0.9
    track: float = 0.12  # distance between the treads
    sprocket: float = 0.021  # tread drive radius
    axle_wheel: float = 0.021  # radius of the extra ground-contact rotation sensor wheel
    inertia_z: float = 0.004
    motor_r: float = 6.7  # ohm
    motor_k: float = 0.47  # V s / rad = N m / A at the output shaft
    motor_j: float = 2.0e-3  # kg m^2, rotor through the gear + sprocket + tread
    motor_visc: float = 1.0e-3
    motor_coulomb: float = 0.01
    mu: float = 0.9
    v_slip: float = 0.03
    rolling: float = 0.05
    yaw_coulomb: float = 0.2
    yaw_visc: float = 0.02
    v_full: float = 8.6  # open-circuit voltage, full
    v_empty: float = 6.6
    capacity_ah: float = 2.0
    batt_r: float = 0.6
    polar_r: float = 0.3
    polar_tau: float = 0.4
    idle_current: float = 0.06
    obstacle_x: float = 2.0  # the wall ahead
    front: float = 0.09  # bumper / sonar ahead of the body's reference point
    wall_k: float = 2000.0
    wall_c: float = 60.0
    sonar_period_ms: int = 30
    sonar_noise_cm: float = 0.8
    sonar_invalid_p: float = 0.003
    sonar_max_cm: float = 250.0
    acc_noise: float = 0.25  # m/s^2
    touch_rock_sensitive: bool = True  # the "poorly designed" bumper
    touch_pulse_ms: int = 40
    bump_ms: int = 30
    bump_acc: float = 6.0  # m/s^2 vertical for a rock of height 1
    battery_noise_mv: float = 15.0
    soc0: float = 0.9

    def check(self) -> None:
        for name in ("dt", "mass", "track", "sprocket", "axle_wheel", "inertia_z", "motor_r",
                     "motor_k", "motor_j", "v_slip", "capacity_ah", "polar_tau"):
            if not getattr(self, name) > 0:
                raise IswhmError.at("E620", f"rover parameter {name} = {getattr(self, name)} must be "
                                    "positive")
        if not 0 <= self.soc0 <= 1 or not self.v_empty < self.v_full:
            raise IswhmError.at("E620", "battery: need 0 <= soc0 <= 1 and v_empty < v_full")


@dataclass(frozen=True)
class Sensors:
    """One reading of every sensor, as the NXT drivers return them."""

    t_ms: int
    motor_deg: tuple[int, int]  # cumulative motor encoder counts (L, R)
    axle_deg: tuple[int, int]  # cumulative ground-wheel rotation counts (L, R)
    sonar_cm: int  # 0..255, 255 = no valid echo
    touch: bool
    acc: tuple[float, float, float]  # m/s^2, body frame (x forward, y left, z up)
    battery_mv: int


class Rover:
    """The plant. Call :meth:`set_duty` (percent, like nxt_motor_set_speed) and :meth:`step`."""

    def __init__(self, params: RoverParams | None = None, seed: int = 0, faults: FaultSet | None = None,
                 rocks: tuple[Rock, ...] = (), sand: tuple[SandPatch, ...] = ()):
        self.p = p = params or RoverParams()
        p.check()
        self.faults = faults or FaultSet()
        self.rocks = tuple(sorted(rocks, key=lambda r: r.x))
        self.sand = tuple(sand)
        self.rng = np.random.default_rng(seed)
        self._rows = self.rng.standard_normal((NOISE_BLOCK, 4)).tolist()
        self._ni = 0
        self._row = self._rows[0]
        self._faulty = bool(self.faults.faults)
        self._n_side = p.mass * G / 2
        self.t_ms = 0
        self.duty = [0.0, 0.0]
        # state
        self.x = self.y = self.psi = self.v = self.yaw_rate = 0.0
        self.omega = [0.0, 0.0]  # motor output shaft speed, rad/s
        self.theta = [0.0, 0.0]  # motor angle, rad
        self.axle = [0.0, 0.0]  # ground wheel angle, rad
        self.ground_speed = [0.0, 0.0]
        self.current = [0.0, 0.0]
        self.v_polar = 0.0
        self.soc = p.soc0
        self.v_batt = p.v_full * p.soc0 + p.v_empty * (1 - p.soc0)
        self.acc_true = [0.0, 0.0, G]
        self.acc_out = [0.0, 0.0, G]
        self.sonar = 255
        self.touch = False
        self._bump_until = -1
        self._touch_until = -1
        self._bump_size = 0.0
        self._next_rock = [0, 0]  # index of the next rock per side
        self._acc_stuck: list[float | None] = [None, None, None]
        self._sonar_sample()

    # ----- inputs -------------------------------------------------------------------------------

    def set_duty(self, left: float, right: float) -> None:
        """PWM duty in percent, -100..100 (brake mode when 0, as nxtOSEK's default)."""
        self.duty[0] = max(-100.0, min(100.0, float(left))) / 100.0
        self.duty[1] = max(-100.0, min(100.0, float(right))) / 100.0

    # ----- outputs ------------------------------------------------------------------------------

    def sensors(self) -> Sensors:
        return Sensors(
            self.t_ms, (math.floor(self.theta[0] * DEG), math.floor(self.theta[1] * DEG)),
            (math.floor(self.axle[0] * DEG), math.floor(self.axle[1] * DEG)), self.sonar, self.touch,
            (self.acc_out[0], self.acc_out[1], self.acc_out[2]),
            int(round(self.v_batt * 1000 + self._draw(3) * self.p.battery_noise_mv)))

    def distance(self) -> float:
        """True distance (m) from the bumper to the wall."""
        return self.p.obstacle_x - self.x - self.p.front

    # ----- dynamics -----------------------------------------------------------------------------

    def _draw(self, col: int) -> float:
        return self._row[col]

    def _advance_noise(self) -> None:
        self._ni += 1
        if self._ni == NOISE_BLOCK:
            self._rows = self.rng.standard_normal((NOISE_BLOCK, 4)).tolist()
            self._ni = 0
        self._row = self._rows[self._ni]

    def _terrain(self, side: int, x: float) -> tuple[float, float]:
        """(traction coefficient, rolling resistance coefficient) under one tread."""
        mu, rr = self.p.mu, self.p.rolling
        name = "LR"[side]
        for patch in self.sand:
            if patch.x0 <= x <= patch.x1 and patch.side in (name, "both"):
                mu, rr = min(mu, patch.mu), max(rr, patch.rolling)
        return mu, rr

    def _motor(self, s: int, w: float, torque: float, f: float, block: float) -> float:
        """New speed of motor ``s`` after one step (with an optional braking fault)."""
        p = self.p
        net = torque - p.motor_visc * w - p.motor_coulomb * math.tanh(w * 2.0) - p.sprocket * f
        if block:
            brake = block * 1.0
            if abs(w) < 0.05 and abs(net) <= brake:
                return 0.0
            net -= brake * (1.0 if (w if abs(w) >= 0.05 else net) > 0 else -1.0)
        return w + p.dt * net / p.motor_j

    def step(self) -> None:
        """Advance the plant by one time step (1 ms)."""
        p = self.p
        dt = p.dt
        t = self.t_ms
        faulty = self._faulty
        faults = self.faults
        n_side = self._n_side
        k, rm = p.motor_k, p.motor_r
        dl, dr = self.duty
        wl, wr = self.omega
        # battery terminal voltage, solved with the motor currents (linear in V)
        rb = p.batt_r
        if faulty:
            rb *= 1 + 4 * faults.severity(BATTERY_WEAK, t)
        v_oc = p.v_empty + (p.v_full - p.v_empty) * self.soc
        vt = ((v_oc - self.v_polar - rb * p.idle_current + rb * k * (dl * wl + dr * wr) / rm)
              / (1 + rb * (dl * dl + dr * dr) / rm))
        il = (dl * vt - k * wl) / rm
        ir = (dr * vt - k * wr) / rm
        i_batt = p.idle_current + dl * il + dr * ir
        self.v_polar += dt / p.polar_tau * (p.polar_r * i_batt - self.v_polar)
        self.soc = max(0.0, self.soc - i_batt * dt / (p.capacity_ah * 3600))
        self.v_batt = vt
        self.current[0], self.current[1] = il, ir
        # treads on the ground
        half = p.track / 2
        v, yaw = self.v, self.yaw_rate
        vsl, vsr = v - half * yaw, v + half * yaw
        if self.sand:
            mul, rrl = self._terrain(0, self.x)
            mur, rrr = self._terrain(1, self.x)
        else:
            mul = mur = p.mu
            rrl = rrr = p.rolling
        blockl = blockr = 0.0
        if faulty:
            stuck = faults.severity(TREAD_STUCK, t, "L")
            if stuck:
                mul, rrl = mul * (1 - 0.9 * stuck), rrl + 2.0 * stuck
            stuck = faults.severity(TREAD_STUCK, t, "R")
            if stuck:
                mur, rrr = mur * (1 - 0.9 * stuck), rrr + 2.0 * stuck
            blockl = faults.severity(MOTOR_BLOCKED, t, "L")
            blockr = faults.severity(MOTOR_BLOCKED, t, "R")
        r, inv_slip = p.sprocket, 1.0 / p.v_slip
        fl = mul * n_side * math.tanh((r * wl - vsl) * inv_slip)
        fr = mur * n_side * math.tanh((r * wr - vsr) * inv_slip)
        resl = rrl * n_side * math.tanh(vsl * 100.0)
        resr = rrr * n_side * math.tanh(vsr * 100.0)
        if blockl or blockr:
            wl = self._motor(0, wl, k * il, fl, blockl)
            wr = self._motor(1, wr, k * ir, fr, blockr)
        else:  # the common case, inlined for speed (same equation as _motor)
            visc, coul, jdt = p.motor_visc, p.motor_coulomb, dt / p.motor_j
            wl = wl + jdt * (k * il - visc * wl - coul * math.tanh(wl * 2.0) - r * fl)
            wr = wr + jdt * (k * ir - visc * wr - coul * math.tanh(wr * 2.0) - r * fr)
        # body
        gap = p.obstacle_x - self.x - p.front
        wall = 0.0
        if gap < 0:
            wall = -p.wall_k * gap + (p.wall_c * v if v > 0 else 0.0)
        accel = (fl + fr - resl - resr - wall) / p.mass
        yaw_torque = half * (fr - fl - resr + resl) - p.yaw_coulomb * math.tanh(yaw * 20.0) \
            - p.yaw_visc * yaw
        self.v = v = v + dt * accel
        self.yaw_rate = yaw = yaw + dt * yaw_torque / p.inertia_z
        self.psi = psi = self.psi + dt * yaw
        self.x += dt * v * math.cos(psi)
        self.y += dt * v * math.sin(psi)
        self.omega[0], self.omega[1] = wl, wr
        self.theta[0] += dt * wl
        self.theta[1] += dt * wr
        gl, gr = v - half * yaw, v + half * yaw
        self.ground_speed[0], self.ground_speed[1] = gl, gr
        self.axle[0] += dt * gl / p.axle_wheel
        self.axle[1] += dt * gr / p.axle_wheel
        self.t_ms = t = t + 1
        if self.rocks:
            self._rocks(t)
        # accelerometer
        bump = p.bump_acc * self._bump_size if t < self._bump_until else 0.0
        row = self._row
        sigma = p.acc_noise
        acc_true = self.acc_true
        acc_true[0], acc_true[1], acc_true[2] = accel, v * yaw, G + bump
        out = self.acc_out
        if not faulty:
            out[0] = accel + sigma * row[0]
            out[1] = v * yaw + sigma * row[1]
            out[2] = G + bump + sigma * row[2]
        else:
            for a in (0, 1, 2):
                noise = sigma * row[a]
                sev = faults.severity(ACC_NOISY, t, axis=a)
                if sev:
                    noise *= 1 + 20 * sev
                if faults.active(ACC_STUCK, t, axis=a) is not None:
                    if self._acc_stuck[a] is None:
                        self._acc_stuck[a] = out[a]
                    out[a] = self._acc_stuck[a]
                    continue
                self._acc_stuck[a] = None
                out[a] = acc_true[a] + noise
        # touch bumper
        touch = gap - dt * v <= 0 or t < self._touch_until
        if faulty and faults.active(TOUCH_SPURIOUS, t) is not None:
            touch = True
        self.touch = touch
        if t % p.sonar_period_ms == 0:
            self._sonar_sample()
        self._advance_noise()

    def _rocks(self, t: int) -> None:
        """A tread whose front passes a rock lifts the body: a vertical bump and a bumper bounce."""
        if not self.rocks:
            return
        front_x = self.x + self.p.front
        for s, name in ((0, "L"), (1, "R")):
            i = self._next_rock[s]
            while i < len(self.rocks) and (self.rocks[i].side != name or self.rocks[i].x <= front_x):
                rock = self.rocks[i]
                if rock.side == name and self.v > 0.01:
                    self._bump_until = t + self.p.bump_ms
                    self._bump_size = rock.height
                    if self.p.touch_rock_sensitive:
                        self._touch_until = t + self.p.touch_pulse_ms
                i += 1
            self._next_rock[s] = i

    def _sonar_sample(self) -> None:
        p = self.p
        cm = 100.0 * self.distance() / max(math.cos(self.psi), 0.2) + p.sonar_noise_cm * self._draw(3)
        u = self.rng.random()
        invalid = u < p.sonar_invalid_p
        if self.faults:
            sev = self.faults.severity(ULTRASONIC_INVALID, self.t_ms)
            if sev and u < max(sev, p.sonar_invalid_p):
                invalid = True
        if invalid or cm > p.sonar_max_cm:
            self.sonar = 255
        else:
            self.sonar = int(min(254, max(0, round(cm))))
