"""The rover's software load as OSEK task bodies (a first version; see docs/simulator.md).

TaskSensor (10 ms) reads the plant's sensors into the shared rover state and posts them to a
fixed-length message queue; TaskComm (10 ms), the queue handler, delivers each message to the
control input and, when ``log_each_message`` is set, logs it to the on-board file store first;
TaskControl (20 ms) runs idle -> drive forward on command -> stop on touch or near obstacle with
a dead-band speed controller; TaskLog (200 ms) writes a status record to the file store; TaskISWHM
(500 ms) runs a :class:`Reasoner` supplied by the integration. Every access to shared data is
inside GetResource/ReleaseResource, and every piece of work is priced by :class:`SoftwareCosts`.
Two configurable flaws drive scenarios: overlapping dead-bands (the controller toggles between
push and coast) and a failing/full file store (writes are retried, the queue backs up, control
sees delayed data and oscillates).
"""
from __future__ import annotations

import bisect
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from iswhm_dsl.errors import IswhmError
from iswhm_dsl.nxt_sim.osek.costs import CostModel
from iswhm_dsl.nxt_sim.rover.fault_kinds import FaultKind
from iswhm_dsl.nxt_sim.rover.faults import FaultSet
from iswhm_dsl.nxt_sim.osek.kernel_errors import StatusType
from iswhm_dsl.nxt_sim.rover.plant import Rover, Sensors
from iswhm_dsl.nxt_sim.osek.tasks import Compute, GetResource, ReleaseResource, TaskContext

RES_STATE, RES_QUEUE, RES_FS = "ResRoverState", "ResMsgQueue", "ResFileStore"
HISTORY_LEN = 64  # raw readings kept for the ISWHM preprocessing windows (640 ms at 10 ms)
SPEED_WINDOW_MS = 40  # encoder counts are whole degrees: differentiate over >= 40 ms
TASKS = ("TaskSensor", "TaskComm", "TaskControl", "TaskLog", "TaskISWHM")


@dataclass(frozen=True)
class SoftwareCosts:
    """Execution costs in microseconds on the 48 MHz ARM7 (estimates, docs/simulator.md)."""

    sensor_read: float = 60.0  # encoders, touch, battery ADC, cached I2C values
    state_copy: float = 20.0  # copy a sensor record into/out of the shared state
    queue_op: float = 15.0
    comm_overhead: float = 30.0
    fs_write: float = 250.0  # one record to flash (or a failed attempt)
    control_law: float = 120.0
    log_format: float = 200.0
    log_write: float = 1500.0
    iswhm_copy: float = 40.0
    iswhm_preprocess: float = 400.0  # discretise, moving averages, min/max, durations


@dataclass(frozen=True)
class SoftwareConfig:
    cmd_fwd_ms: float = 1000.0  # the drive-forward command arrives
    cmd_stop_ms: float | None = None  # mission end (None: drive until touch/obstacle)
    target_dps: float = 600.0  # motor speed set-point, degrees per second
    stop_cm: int = 25  # stop when the obstacle is nearer
    deadband_dps: float = 40.0  # half-width of the hold band
    push_duty: float = 15.0  # duty added (push) or removed (coast) outside the band
    trim0: float = 55.0  # initial feed-forward duty
    ki: float = 0.02  # trim change per deg/s of error per control period
    queue_len: int = 16
    log_each_message: bool = True
    fs_capacity: int = 64 * 1024  # bytes
    fs_filling: float = 0.75  # share of capacity at which SW_FS reads "filling"
    message_bytes: int = 24
    log_bytes: int = 96
    deadband_overlap: bool = False  # the design flaw, from the start (or as a timed fault)
    fs_retries: int = 4  # activations a message may wait for its log write before going unlogged
    seed: int = 0

    def check(self) -> None:
        if self.queue_len < 1 or self.fs_capacity < 1 or not 0 < self.fs_filling <= 1:
            raise IswhmError.at("E622", "software: queue_len and fs_capacity must be >= 1 and "
                                "fs_filling within (0, 1]")
        if self.deadband_dps < 0 or self.fs_retries < 0:
            raise IswhmError.at("E622", "software: deadband_dps and fs_retries must be >= 0")


@dataclass(frozen=True)
class Message:
    t_ms: int
    sensors: Sensors


class MessageQueue:
    """Fixed-length FIFO; a push to a full queue is refused and counted."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.items: deque[Message] = deque()
        self.drops = 0
        self.max_fill = 0

    def push(self, msg: Message) -> bool:
        if len(self.items) >= self.capacity:
            self.drops += 1
            return False
        self.items.append(msg)
        self.max_fill = max(self.max_fill, len(self.items))
        return True

    def pop(self) -> Message | None:
        return self.items.popleft() if self.items else None


class FileStore:
    """On-board flash log of fixed capacity; SW_FS reads ok / filling / full."""

    def __init__(self, capacity: int, filling: float, record: int = 1):
        self.capacity, self.filling, self.record = capacity, filling, record
        self.used = 0
        self.writes = self.failures = self.lost = 0

    def state(self) -> str:
        if self.capacity - self.used < self.record:  # no room for the smallest record
            return "full"
        return "filling" if self.used >= self.filling * self.capacity else "ok"

    def try_write(self, nbytes: int, fail: bool) -> bool:
        if fail or self.used + nbytes > self.capacity:
            self.failures += 1
            return False
        self.used += nbytes
        self.writes += 1
        return True


@dataclass
class RoverState:
    """The global rover status variables (guarded by ResRoverState)."""

    raw: Sensors | None = None  # latest acquisition
    ctrl_input: Message | None = None  # latest message delivered by the queue handler
    mode: str = "idle"  # idle | drive | stop
    stop_reason: str = ""
    cmd_fwd: bool = False
    duty: tuple[float, float] = (0.0, 0.0)
    speed_dps: tuple[float, float] = (0.0, 0.0)  # control's estimate
    ctrl_modes: tuple[str, str] = ("hold", "hold")
    toggles: int = 0  # push<->coast switches (a flawed controller toggles every period)
    input_age_ms: float = 0.0  # how old the control input was when used
    health: dict = field(default_factory=dict)  # posteriors published by the ISWHM task
    iswhm_runs: int = 0
    history: deque = field(default_factory=lambda: deque(maxlen=HISTORY_LEN))  # recent raw readings


class Reasoner(Protocol):
    """What the ISWHM task runs; the integration supplies one that evaluates the tables."""

    def cycles(self, cost: CostModel) -> int: ...

    def reason(self, snapshot: RoverState, t_ms: float, signals: dict) -> dict:
        """Posteriors from the rover state (``snapshot.history`` holds the recent raw readings)
        and the software signals since the previous run (see :func:`software_signals`)."""
        ...


@dataclass
class FixedCostReasoner:
    """A stand-in reasoner: fixed cost, fixed posteriors (for tests of the task set)."""

    cost_us: float = 15000.0
    posteriors: dict = field(default_factory=lambda: {"Health_SW": 0.9})
    calls: list = field(default_factory=list)  # (t_ms, readings seen, signals) of every run

    def cycles(self, cost: CostModel) -> int:
        return cost.cycles(self.cost_us)

    def reason(self, snapshot: RoverState, t_ms: float, signals: dict) -> dict:
        self.calls.append((t_ms, len(snapshot.history), dict(signals)))
        return dict(self.posteriors)


class Software:
    """The software load bound to a plant; :meth:`bodies` gives the task bodies for the kernel."""

    def __init__(self, plant: Rover, config: SoftwareConfig | None = None,
                 faults: FaultSet | None = None, reasoner: Reasoner | None = None,
                 costs: SoftwareCosts | None = None, cost_model: CostModel | None = None):
        self.cfg = cfg = config or SoftwareConfig()
        cfg.check()
        self.plant = plant
        self.faults = faults or FaultSet()
        self.reasoner = reasoner or FixedCostReasoner()
        self.c = costs or SoftwareCosts()
        self.cost = cost_model or CostModel()
        self.state = RoverState()
        self.queue = MessageQueue(cfg.queue_len)
        self.fs = FileStore(cfg.fs_capacity, cfg.fs_filling, min(cfg.message_bytes, cfg.log_bytes))
        self.rng = np.random.default_rng(cfg.seed)
        self.trim = [cfg.trim0, cfg.trim0]
        self._history: deque[Message] = deque()  # control inputs of the last SPEED_WINDOW_MS
        self.resource_errors = 0
        self._segments: dict[tuple[float, int], Compute] = {}
        self._head_attempts = 0
        self._last_iswhm = 0  # kernel time of the previous ISWHM run

    def bodies(self) -> dict:
        return {"TaskSensor": self.task_sensor, "TaskComm": self.task_comm,
                "TaskControl": self.task_control, "TaskLog": self.task_log,
                "TaskISWHM": self.task_iswhm}

    def _us(self, us: float, stack: int = 0) -> Compute:
        key = (us, stack)
        seg = self._segments.get(key)
        if seg is None:
            seg = self._segments[key] = Compute(self.cost.cycles(us), stack)
        return seg

    def _get(self, status) -> None:
        if status is not None and status != StatusType.E_OK:
            self.resource_errors += 1

    # ----- tasks ----------------------------------------------------------------------------------

    def task_sensor(self, ctx: TaskContext):
        yield self._us(self.c.sensor_read, 160)
        reading = self.plant.sensors()
        self._get((yield GetResource(RES_STATE)))
        self.state.raw = reading
        self.state.history.append(reading)
        yield self._us(self.c.state_copy, 192)
        yield ReleaseResource(RES_STATE)
        self._get((yield GetResource(RES_QUEUE)))
        self.queue.push(Message(reading.t_ms, reading))
        yield self._us(self.c.queue_op, 192)
        yield ReleaseResource(RES_QUEUE)

    def _fs_attempt(self, nbytes: int, cost_us: float):
        """One write to the file store (a failing store refuses a share ``severity`` of writes)."""
        sev = self.faults.severity(FaultKind.FS_FAULT, self.plant.t_ms)
        fail = bool(sev) and self.rng.random() < sev
        self._get((yield GetResource(RES_FS)))
        ok = self.fs.try_write(nbytes, fail)
        yield self._us(cost_us, 320)
        yield ReleaseResource(RES_FS)
        return ok

    def task_comm(self, ctx: TaskContext):
        """Deliver queued messages in order; a message whose log write fails stays at the head
        of the queue and is retried at the next activation (up to ``fs_retries`` times, then it is
        delivered unlogged) -- so a failing or full file store delays the control input."""
        while True:
            self._get((yield GetResource(RES_QUEUE)))
            msg = self.queue.items[0] if self.queue.items else None
            yield self._us(self.c.queue_op, 200)
            yield ReleaseResource(RES_QUEUE)
            if msg is None:
                break
            yield self._us(self.c.comm_overhead, 224)
            if self.cfg.log_each_message:
                ok = yield from self._fs_attempt(self.cfg.message_bytes, self.c.fs_write)
                if not ok:
                    self._head_attempts += 1
                    if self._head_attempts <= self.cfg.fs_retries:
                        break  # retry this message next time
                    self.fs.lost += 1
            self._get((yield GetResource(RES_QUEUE)))
            self.queue.pop()
            yield self._us(self.c.queue_op, 200)
            yield ReleaseResource(RES_QUEUE)
            self._head_attempts = 0
            self._get((yield GetResource(RES_STATE)))
            self.state.ctrl_input = msg
            yield self._us(self.c.state_copy, 224)
            yield ReleaseResource(RES_STATE)

    def task_control(self, ctx: TaskContext):
        cfg, st = self.cfg, self.state
        self._get((yield GetResource(RES_STATE)))
        msg = st.ctrl_input
        yield self._us(self.c.state_copy, 200)
        yield ReleaseResource(RES_STATE)
        yield self._us(self.c.control_law, 224)
        t = self.plant.t_ms
        duty, speeds, modes = (0.0, 0.0), st.speed_dps, st.ctrl_modes
        mode, reason, toggles = st.mode, st.stop_reason, 0
        age = 0.0
        if msg is not None:
            age = t - msg.t_ms
            s = msg.sensors
            hist = self._history
            if not hist or msg.t_ms > hist[-1].t_ms:
                hist.append(msg)
            while len(hist) > 2 and msg.t_ms - hist[1].t_ms >= SPEED_WINDOW_MS:
                hist.popleft()
            prev = hist[0]
            if msg.t_ms > prev.t_ms:
                dt = (msg.t_ms - prev.t_ms) / 1000.0
                speeds = tuple((s.motor_deg[i] - prev.sensors.motor_deg[i]) / dt for i in (0, 1))
            if mode == "idle" and t >= cfg.cmd_fwd_ms:
                mode = "drive"
            if mode == "drive":
                if s.touch:
                    mode, reason = "stop", "touch"
                elif s.sonar_cm != 255 and s.sonar_cm < cfg.stop_cm:
                    mode, reason = "stop", "obstacle"
                elif cfg.cmd_stop_ms is not None and t >= cfg.cmd_stop_ms:
                    mode, reason = "stop", "mission"
            if mode == "drive":
                flawed = cfg.deadband_overlap or self.faults.active(FaultKind.DEADBAND_OVERLAP, t) is not None
                new_modes, d = [], []
                for i in (0, 1):
                    m, duty_i, toggled = self._speed_law(i, speeds[i], modes[i], flawed)
                    new_modes.append(m)
                    d.append(duty_i)
                    toggles += toggled
                duty, modes = (d[0], d[1]), (new_modes[0], new_modes[1])
        self.plant.set_duty(*duty)
        self._get((yield GetResource(RES_STATE)))
        st.mode, st.stop_reason, st.cmd_fwd = mode, reason, mode == "drive"
        st.duty, st.speed_dps, st.ctrl_modes = duty, speeds, modes
        st.toggles += toggles
        st.input_age_ms = age
        yield self._us(self.c.state_copy, 200)
        yield ReleaseResource(RES_STATE)

    def _speed_law(self, side: int, speed: float, mode: str, flawed: bool) -> tuple[str, float, int]:
        """Dead-band speed control: push below the band, coast above it, hold (and trim) inside.

        With ``flawed`` the push band reaches up to +deadband and the coast band down to
        -deadband, so they overlap; inside the overlap the code alternates push and coast.
        """
        cfg = self.cfg
        err = cfg.target_dps - speed
        db = cfg.deadband_dps
        in_push = err > (-db if flawed else db)
        in_coast = err < (db if flawed else -db)
        old = mode
        if in_push and in_coast:
            mode = "coast" if mode == "push" else "push"
        elif in_push:
            mode = "push"
        elif in_coast:
            mode = "coast"
        else:
            mode = "hold"
        self.trim[side] = min(100.0, max(0.0, self.trim[side] + cfg.ki * err))
        offset = cfg.push_duty if mode == "push" else -cfg.push_duty if mode == "coast" else 0.0
        duty = min(100.0, max(0.0, self.trim[side] + offset))
        toggled = int({old, mode} == {"push", "coast"})
        return mode, duty, toggled

    def task_log(self, ctx: TaskContext):
        self._get((yield GetResource(RES_STATE)))
        record = (self.state.mode, self.state.duty, dict(self.state.health))
        yield self._us(self.c.iswhm_copy, 300)
        yield ReleaseResource(RES_STATE)
        yield self._us(self.c.log_format, 384)
        del record  # formatted into the log line (its content does not matter to the simulation)
        ok = yield from self._fs_attempt(self.cfg.log_bytes, self.c.log_write)
        if not ok:
            self.fs.lost += 1

    def task_iswhm(self, ctx: TaskContext):
        """Listing 1: read sensors, reason (cost from the reasoner), publish the posteriors."""
        self._get((yield GetResource(RES_STATE)))
        snapshot = replace(self.state, health=dict(self.state.health),
                           history=deque(self.state.history, maxlen=HISTORY_LEN))
        yield self._us(self.c.iswhm_copy, 400)
        yield ReleaseResource(RES_STATE)
        signals = software_signals(ctx.kernel, self, self._last_iswhm)
        self._last_iswhm = ctx.now
        yield self._us(self.c.iswhm_preprocess, 480)
        posteriors = self.reasoner.reason(snapshot, self.plant.t_ms, signals)
        yield Compute(self.reasoner.cycles(self.cost), 640)
        self._get((yield GetResource(RES_STATE)))
        self.state.health = posteriors
        self.state.iswhm_runs += 1
        yield self._us(self.c.state_copy, 400)
        yield ReleaseResource(RES_STATE)


def software_signals(kernel, sw: Software, since: int) -> dict:
    """Raw software-sensor signals over kernel time [since, now]: the inputs of SW_time, SW_res,
    SW_stack and SW_FS (their discretisation belongs to the health model's evidence mapping)."""
    misses = overruns = overflows = 0
    blocking = 0
    for name in kernel.tasks:
        jobs = kernel.stats(name).jobs  # in finishing order
        first = bisect.bisect_left(jobs, since, key=lambda j: j[2])
        deadline = kernel.tasks[name].deadline
        for release, start, finish, blocked in jobs[first:]:
            if deadline is not None and finish - release > deadline:
                misses += 1
            blocking = max(blocking, blocked)
    for e in kernel.errors:
        if e.time >= since:
            if e.code == StatusType.E_OS_LIMIT:
                overruns += 1
            elif e.code == StatusType.E_OS_STACKFAULT:
                overflows += 1
    res_errors = sum(1 for e in kernel.errors if e.time >= since and e.code in (
        StatusType.E_OS_ACCESS, StatusType.E_OS_NOFUNC, StatusType.E_OS_RESOURCE,
        StatusType.E_OS_MISSINGEND))
    late = len(kernel.late_jobs())
    return {"deadline_misses": misses + late, "overruns": overruns, "resource_errors": res_errors,
            "max_blocking_us": blocking * 1e6 / kernel.clock_hz, "stack_overflows": overflows,
            "fs_state": sw.fs.state(), "fs_used": sw.fs.used, "fs_failures": sw.fs.failures,
            "queue_fill": len(sw.queue.items), "queue_drops": sw.queue.drops}
