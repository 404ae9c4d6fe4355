"""A discrete-time OSEK OS 2.2 kernel (BCC1/BCC2/ECC1 tasks) driven by a 1 ms system counter.

Semantics (docs/simulator.md has the full list): fixed-priority scheduling, a larger PRIORITY is a
higher priority; FULL tasks are preempted as soon as a higher-priority job is ready, NON tasks only
give up the CPU at TerminateTask/ChainTask/Schedule; jobs of one priority run in activation order
(FIFO) and a preempted job goes back to the head of the queue of its current priority; a task
keeps up to ACTIVATION pending activations (E_OS_LIMIT beyond, counted as an overrun); resources
follow the OSEK priority ceiling protocol with ceilings computed from the OIL file; extended tasks
wait for events (a released task is the newest of its priority). Time is an
integer number of CPU cycles (48 MHz by default), so runs are exact and deterministic.

Everything a software sensor needs is observable: per-task statistics (:class:`TaskStats`), the
list of :class:`KernelError` (also passed to ``error_hook``) and an event trace for Gantt charts.
This module holds the kernel's state, dispatching and the counter interrupt; the service calls are
in :mod:`~iswhm_dsl.nxt_sim.osek.kernel_services`, the records in :mod:`~iswhm_dsl.nxt_sim.osek.kernel_records`.
"""
from __future__ import annotations

from collections import deque
from typing import Callable, Mapping

from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.nxt_sim.osek.kernel_errors import KernelError, StatusType
from iswhm_dsl.nxt_sim.osek.kernel_records import AlarmState, Job, TaskState, TaskStats, TraceEvent
from iswhm_dsl.nxt_sim.osek.kernel_services import KernelServices
from iswhm_dsl.nxt_sim.osek.oil_config import OilConfig
from iswhm_dsl.nxt_sim.osek.tasks import Body, TaskContext


class Kernel(KernelServices):
    """Simulates an OIL task set; ``bodies`` maps each TASK name to its generator function.

    ``tick_hook(kernel)`` runs inside the 1 ms counter interrupt (the place a plant model steps);
    ``error_hook(error)`` is OSEK's ErrorHook. ``tick_isr_cycles`` is the interrupt's own cost.
    """

    def __init__(self, config: OilConfig, bodies: Mapping[str, Body], *, clock_hz: int = 48_000_000,
                 tick_us: int = 1000, tick_isr_cycles: int = 0, appmode: str | None = None,
                 deadlines_us: Mapping[str, float] | None = None,
                 error_hook: Callable[[KernelError], None] | None = None,
                 tick_hook: Callable[["Kernel"], None] | None = None, trace: bool = True):
        span = Span(config.path)
        if clock_hz <= 0 or tick_us <= 0 or (clock_hz * tick_us) % 1_000_000:
            raise IswhmError.at("E615", f"a tick of {tick_us} us is not a whole number of cycles at "
                                f"{clock_hz} Hz", span)
        self.config = config
        self.clock_hz = clock_hz
        self.tick_cycles = clock_hz * tick_us // 1_000_000
        if not 0 <= tick_isr_cycles < self.tick_cycles:
            raise IswhmError.at("E615", f"the counter interrupt's cost ({tick_isr_cycles} cycles) must "
                                f"be below one tick ({self.tick_cycles} cycles)", span)
        self.tick_isr_cycles = tick_isr_cycles
        missing = [t for t in config.tasks if t not in bodies]
        if missing:
            raise IswhmError.at("E615", f"no body for task(s) {', '.join(missing)}", span)
        deadlines_us = dict(deadlines_us or {})
        self.tasks: dict[str, TaskState] = {}
        for t in config.tasks.values():
            if t.name in deadlines_us:
                deadline = round(deadlines_us[t.name] * clock_hz / 1_000_000)
            else:
                period = config.period_ticks(t.name)
                deadline = period * self.tick_cycles if period else None
            self.tasks[t.name] = TaskState(t.name, t.priority, t.preemptive, t.activation, t.stacksize,
                                       deadline, bodies[t.name])
        self.event_masks = config.event_masks()
        for t in config.tasks.values():
            for e in t.events:
                self.tasks[t.name].events |= self.event_masks[e]
        self.ceilings = config.ceilings()
        self.alarms = {a.name: AlarmState(a.name, a.task, self.event_masks[a.event] if a.event else 0)
                       for a in config.alarms.values() if a.action in ("ACTIVATETASK", "SETEVENT")}
        self.appmode = appmode if appmode is not None else (config.appmodes[0] if config.appmodes
                                                            else "OSDEFAULTAPPMODE")
        if config.appmodes and self.appmode not in config.appmodes:
            raise IswhmError.at("E615", f"APPMODE {self.appmode} is not declared in the OIL file", span)
        self.error_hook = error_hook
        self.tick_hook = tick_hook
        self.tracing = trace
        self.trace: list[TraceEvent] = []
        self.errors: list[KernelError] = []
        self.now = 0
        self.ticks = 0
        self.idle = 0
        self.isr_busy = 0
        self.running: Job | None = None
        self._ready: dict[int, deque[Job]] = {}
        self._nready = 0
        self._holder: dict[str, Job] = {}
        self._next_tick = self.tick_cycles
        self._next_alarm = 1 << 62
        self._started = False

    # ----- public API ---------------------------------------------------------------------------

    @property
    def now_us(self) -> float:
        return self.now * 1_000_000 / self.clock_hz

    def cycles(self, us: float) -> int:
        """CPU cycles in ``us`` microseconds."""
        return round(us * self.clock_hz / 1_000_000)

    def stats(self, task: str) -> TaskStats:
        return self.tasks[task].stats

    def cpu_utilisation(self) -> float:
        return 1.0 - self.idle / self.now if self.now else 0.0

    def start(self) -> None:
        """StartOS: activate AUTOSTART tasks and arm AUTOSTART alarms of the application mode."""
        if self._started:
            return
        self._started = True
        for t in self.config.tasks.values():
            if t.autostart and (not t.appmodes or self.appmode in t.appmodes):
                self._activate(t.name, 0, "")
        for a in self.config.alarms.values():
            if a.name in self.alarms and a.autostart and (not a.appmodes or self.appmode in a.appmodes):
                al = self.alarms[a.name]
                al.armed, al.expiry, al.cycle = True, a.alarmtime, a.cycletime
        self._arm_changed()

    def run(self, duration_us: float) -> None:
        """Advance the simulation by ``duration_us`` microseconds (calls :meth:`start` first)."""
        self.start()
        self.run_until(self.now + self.cycles(duration_us))

    def run_until(self, end: int) -> None:
        self.start()
        while self.now < end:
            job = self.running
            if job is None:
                self._dispatch()
                job = self.running
            if job is not None and job.remaining == 0:
                self._advance(job)
                continue
            stop = self._next_tick if self._next_tick < end else end
            if job is None:
                self.idle += stop - self.now
                self.now = stop
            else:
                step = job.remaining
                if self.now + step > stop:
                    step = stop - self.now
                self._account(job, step)
                self.now += step
                if job.remaining == 0:
                    self._advance(job)
            if self.now == self._next_tick:
                self._tick()

    def late_jobs(self) -> list[tuple[str, int]]:
        """Unfinished jobs already past their deadline, as (task, release cycle)."""
        out = []
        jobs = [self.running] if self.running is not None else []
        for q in self._ready.values():
            jobs.extend(q)
        jobs.extend(t.waiting for t in self.tasks.values() if t.waiting is not None)
        for job in jobs:
            d = job.task.deadline
            if d is not None and self.now - job.release > d:
                out.append((job.task.name, job.release))
        return sorted(out)

    def set_rel_alarm(self, alarm: str, increment: int, cycle: int = 0) -> StatusType:
        return self._set_rel_alarm(None, alarm, increment, cycle)

    def set_event(self, task: str, mask) -> StatusType:
        """SetEvent from outside any task (an interrupt model); ``mask`` as for the service."""
        bits = mask if isinstance(mask, int) else 0
        for name in ((mask,) if isinstance(mask, str) else () if isinstance(mask, int) else mask):
            if name not in self.event_masks:
                raise IswhmError.at("E617", f"EVENT {name!r} is not defined in the OIL file")
            bits |= self.event_masks[name]
        status = self._set_event(None, task, bits)
        self._reschedule()
        return status

    def activate(self, task: str) -> StatusType:
        """ActivateTask from outside any task (e.g. a test or an interrupt model)."""
        status = self._activate(task, self.now, "")
        self._reschedule()
        return status

    # ----- scheduling -----------------------------------------------------------------------------

    def _event(self, kind: str, task: str, detail: str = "") -> None:
        if self.tracing:
            self.trace.append(TraceEvent(self.now, kind, task, detail))

    def _error(self, job: Job | None, service: str, code: StatusType, detail: str) -> StatusType:
        err = KernelError(self.now, job.task.name if job else "", service, code, detail)
        self.errors.append(err)
        if job is not None:
            job.task.stats.errors += 1
        self._event("error", err.task, f"{service}:{code.name}:{detail}")
        if self.error_hook is not None:
            self.error_hook(err)
        return code

    def _top_prio(self) -> int:
        best = -1
        for p, q in self._ready.items():
            if q and p > best:
                best = p
        return best

    def _dispatch(self) -> None:
        if not self._nready:
            return
        q = self._ready[self._top_prio()]
        job = q.popleft()
        self._nready -= 1
        self.running = job
        if job.start < 0:
            job.start = self.now
            job.gen = job.task.body(TaskContext(self, job.task.name, job.number))
            if not hasattr(job.gen, "send"):
                raise IswhmError.at("E617", f"the body of task {job.task.name} is not a generator "
                                    "function (it must yield service calls)")
            self._event("start", job.task.name, str(job.number))
        else:
            self._event("resume", job.task.name, str(job.number))

    def _enqueue(self, job: Job, front: bool = False) -> None:
        q = self._ready.get(job.cur_prio)
        if q is None:
            q = self._ready[job.cur_prio] = deque()
        if front:
            q.appendleft(job)
        else:
            q.append(job)
        self._nready += 1

    def _preempt(self) -> None:
        job = self.running
        assert job is not None
        job.task.stats.preemptions += 1
        self._event("preempt", job.task.name, str(job.number))
        self.running = None
        self._enqueue(job, front=True)
        self._dispatch()

    def _reschedule(self) -> None:
        """Preemption check after an activation or a release (FULL tasks only)."""
        job = self.running
        if job is None:
            self._dispatch()
        elif job.task.preemptive and self._nready and self._top_prio() > job.cur_prio:
            self._preempt()

    def _account(self, job: Job, step: int) -> None:
        job.remaining -= step
        job.task.stats.busy += step
        if self._nready:
            base = job.task.prio
            for p, q in self._ready.items():
                if p > base:
                    for other in q:
                        if other.task.prio > base:
                            other.blocked += step

    def _tick(self) -> None:
        """The 1 ms system counter interrupt: counter, tick hook, alarms, then rescheduling."""
        tick_time = self.now
        self.ticks += 1
        self._next_tick += self.tick_cycles
        if self.tick_isr_cycles:
            self.now += self.tick_isr_cycles
            self.isr_busy += self.tick_isr_cycles
        if self.tick_hook is not None:
            self.tick_hook(self)
        if self.ticks >= self._next_alarm:
            for al in self.alarms.values():
                if al.armed and al.expiry == self.ticks:
                    self._event("alarm", al.task, al.name)
                    if al.event_mask:
                        self._set_event(None, al.task, al.event_mask, tick_time)
                    else:
                        self._activate(al.task, tick_time, "")
                    if al.cycle:
                        al.expiry += al.cycle
                    else:
                        al.armed = False
            self._arm_changed()
        if self._nready:  # nothing can change hands without a ready job
            self._reschedule()

    def _arm_changed(self) -> None:
        """Recompute the next tick at which any alarm expires."""
        self._next_alarm = min((al.expiry for al in self.alarms.values() if al.armed),
                               default=1 << 62)

