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
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Mapping, NamedTuple

from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.nxt_sim.osek.kernel_errors import KernelError, StatusType
from iswhm_dsl.nxt_sim.osek.oil_config import OilConfig
from iswhm_dsl.nxt_sim.osek.tasks import (
    ActivateTask,
    Body,
    CancelAlarm,
    ChainTask,
    ClearEvent,
    Compute,
    GetEvent,
    GetResource,
    ReleaseResource,
    Schedule,
    SetEvent,
    SetRelAlarm,
    TaskContext,
    TerminateTask,
    WaitEvent,
)

E_OK = StatusType.E_OK
MAX_ZERO_TIME_CALLS = 100_000


class TraceEvent(NamedTuple):
    time: int  # cycles
    kind: str  # activate start preempt resume terminate get release alarm limit deadline error
    #            wait ready (extended tasks)
    task: str
    detail: str = ""


@dataclass
class TaskStats:
    """Cumulative observations of one task since StartOS (cycles)."""

    activations: int = 0
    completions: int = 0
    overruns: int = 0  # activations refused with E_OS_LIMIT
    deadline_misses: int = 0
    preemptions: int = 0
    busy: int = 0  # cycles of CPU used
    resp_max: int = 0
    resp_sum: int = 0
    blocking_max: int = 0  # longest time a job waited while a lower-priority task ran
    stack_hwm: int = 0
    stack_overflows: int = 0
    errors: int = 0
    jobs: list[tuple[int, int, int, int]] = field(default_factory=list)  # release start finish blocked

    @property
    def resp_mean(self) -> float:
        return self.resp_sum / self.completions if self.completions else 0.0


@dataclass
class _Task:
    name: str
    prio: int
    preemptive: bool
    limit: int
    stacksize: int
    deadline: int | None  # cycles
    body: Body
    events: int = 0  # bit mask of the events it may wait for (0: a basic task)
    pending: int = 0  # activations not yet finished (queued, running, preempted or waiting)
    set_events: int = 0
    wait_mask: int = 0
    waiting: "_Job | None" = None
    njobs: int = 0
    stats: TaskStats = field(default_factory=TaskStats)


@dataclass
class _Job:
    task: _Task
    release: int
    number: int
    cur_prio: int
    start: int = -1
    gen: object = None
    remaining: int = 0
    resume_value: object = None
    resources: list[str] = field(default_factory=list)
    blocked: int = 0
    stack_fault: bool = False


@dataclass
class _Alarm:
    name: str
    task: str
    event_mask: int = 0  # SETEVENT alarms; 0 for ACTIVATETASK
    armed: bool = False
    expiry: int = 0  # absolute system tick
    cycle: int = 0


class Kernel:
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
        self.tasks: dict[str, _Task] = {}
        for t in config.tasks.values():
            if t.name in deadlines_us:
                deadline = round(deadlines_us[t.name] * clock_hz / 1_000_000)
            else:
                period = config.period_ticks(t.name)
                deadline = period * self.tick_cycles if period else None
            self.tasks[t.name] = _Task(t.name, t.priority, t.preemptive, t.activation, t.stacksize,
                                       deadline, bodies[t.name])
        self.event_masks = config.event_masks()
        for t in config.tasks.values():
            for e in t.events:
                self.tasks[t.name].events |= self.event_masks[e]
        self.ceilings = config.ceilings()
        self.alarms = {a.name: _Alarm(a.name, a.task, self.event_masks[a.event] if a.event else 0)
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
        self.running: _Job | None = None
        self._ready: dict[int, deque[_Job]] = {}
        self._nready = 0
        self._holder: dict[str, _Job] = {}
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

    def _error(self, job: _Job | None, service: str, code: StatusType, detail: str) -> StatusType:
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

    def _enqueue(self, job: _Job, front: bool = False) -> None:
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

    def _account(self, job: _Job, step: int) -> None:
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
                        self._set_event(None, al.task, al.event_mask)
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

    # ----- services -------------------------------------------------------------------------------

    def _activate(self, name: str, release: int, caller: str, job: _Job | None = None) -> StatusType:
        task = self.tasks.get(name)
        if task is None:
            return self._error(job, "ActivateTask", StatusType.E_OS_ID, f"no task {name}")
        if task.pending >= task.limit:
            task.stats.overruns += 1
            self._event("limit", name, caller)
            return self._error(job, "ActivateTask", StatusType.E_OS_LIMIT,
                               f"{name} already has {task.pending} of ACTIVATION = {task.limit} "
                               "activations pending; this activation is lost")
        if task.pending == 0:
            task.set_events = 0  # events are cleared when a task leaves the suspended state
        task.pending += 1
        new = _Job(task, release, task.njobs, task.prio)
        task.njobs += 1
        task.stats.activations += 1
        self._enqueue(new)
        self._event("activate", name, caller)
        return E_OK

    def _advance(self, job: _Job) -> None:
        """Run the body's zero-time service calls until it computes, terminates or is preempted."""
        calls = 0
        while self.running is job and job.remaining == 0:
            calls += 1
            if calls > MAX_ZERO_TIME_CALLS:
                raise IswhmError.at("E617", f"task {job.task.name} made {calls - 1} service calls "
                                    "without computing; a body must yield Compute(cycles > 0)")
            try:
                call = job.gen.send(job.resume_value)
            except StopIteration:
                self._terminate(job, implicit=True)
                return
            job.resume_value = None
            kind = type(call)
            if kind is Compute:
                if not isinstance(call.cycles, int) or call.cycles < 0:
                    raise IswhmError.at("E617", f"task {job.task.name} asked to compute "
                                        f"{call.cycles!r} cycles (a non-negative int is needed)")
                job.remaining = call.cycles
                self._stack(job, call.stack)
            elif kind is GetResource:
                job.resume_value = self._get(job, call.resource)
            elif kind is ReleaseResource:
                job.resume_value = self._release(job, call.resource)
            elif kind is ActivateTask:
                job.resume_value = self._activate(call.task, self.now, job.task.name, job)
                self._reschedule()
            elif kind is TerminateTask:
                if job.resources:
                    job.resume_value = self._error(job, "TerminateTask", StatusType.E_OS_RESOURCE,
                                                   f"still holding {', '.join(job.resources)}")
                else:
                    self._terminate(job)
                    return
            elif kind is ChainTask:
                job.resume_value = self._chain(job, call.task)
            elif kind is Schedule:
                if job.resources:
                    job.resume_value = self._error(job, "Schedule", StatusType.E_OS_RESOURCE,
                                                   f"still holding {', '.join(job.resources)}")
                elif self._nready and self._top_prio() > job.task.prio:
                    job.resume_value = E_OK
                    self._preempt()
                else:
                    job.resume_value = E_OK
            elif kind is SetRelAlarm:
                job.resume_value = self._set_rel_alarm(job, call.alarm, call.increment, call.cycle)
            elif kind is WaitEvent:
                job.resume_value = self._wait(job, self._mask(job, call.mask))
            elif kind is SetEvent:
                job.resume_value = self._set_event(job, call.task, self._mask(job, call.mask))
            elif kind is ClearEvent:
                if not job.task.events:
                    job.resume_value = self._error(job, "ClearEvent", StatusType.E_OS_ACCESS,
                                                   f"{job.task.name} is a basic task (no EVENT)")
                else:
                    job.task.set_events &= ~self._mask(job, call.mask)
                    job.resume_value = E_OK
            elif kind is GetEvent:
                job.resume_value = self._get_event(job, call.task)
            elif kind is CancelAlarm:
                al = self.alarms.get(call.alarm)
                if al is None:
                    job.resume_value = self._error(job, "CancelAlarm", StatusType.E_OS_ID,
                                                   f"no alarm {call.alarm}")
                elif not al.armed:
                    job.resume_value = self._error(job, "CancelAlarm", StatusType.E_OS_NOFUNC,
                                                   f"alarm {call.alarm} is not in use")
                else:
                    al.armed = False
                    self._arm_changed()
                    job.resume_value = E_OK
            else:
                raise IswhmError.at("E617", f"task {job.task.name} yielded {call!r}, which is not a "
                                    "service call (Compute, GetResource, ReleaseResource, "
                                    "ActivateTask, TerminateTask, ChainTask, Schedule, ...)")

    # ----- events (extended tasks) -----------------------------------------------------------------

    def _mask(self, job: _Job, mask) -> int:
        if isinstance(mask, int) and not isinstance(mask, bool):
            return mask
        names = (mask,) if isinstance(mask, str) else tuple(mask)
        out = 0
        for name in names:
            if name not in self.event_masks:
                raise IswhmError.at("E617", f"task {job.task.name} names EVENT {name!r}, which the "
                                    "OIL file does not define")
            out |= self.event_masks[name]
        return out

    def _wait(self, job: _Job, mask: int) -> StatusType:
        task = job.task
        if not task.events:
            return self._error(job, "WaitEvent", StatusType.E_OS_ACCESS,
                               f"{task.name} is a basic task (no EVENT)")
        if job.resources:
            return self._error(job, "WaitEvent", StatusType.E_OS_RESOURCE,
                               f"still holding {', '.join(job.resources)}")
        if task.set_events & mask:
            return E_OK
        task.wait_mask = mask
        task.waiting = job
        self._event("wait", task.name, str(mask))
        self.running = None
        return E_OK

    def _set_event(self, job: _Job | None, name: str, mask: int) -> StatusType:
        target = self.tasks.get(name)
        if target is None:
            return self._error(job, "SetEvent", StatusType.E_OS_ID, f"no task {name}")
        if not target.events:
            return self._error(job, "SetEvent", StatusType.E_OS_ACCESS,
                               f"{name} is a basic task (no EVENT)")
        if target.pending == 0:
            return self._error(job, "SetEvent", StatusType.E_OS_STATE, f"{name} is suspended")
        target.set_events |= mask
        waiter = target.waiting
        if waiter is not None and target.set_events & target.wait_mask:
            target.waiting = None
            self._event("ready", name, str(mask))
            self._enqueue(waiter)  # a task released from waiting is the newest of its priority
            if job is not None:
                self._reschedule()
        return E_OK

    def _get_event(self, job: _Job, name: str):
        target = self.tasks.get(name)
        if target is None:
            return self._error(job, "GetEvent", StatusType.E_OS_ID, f"no task {name}"), 0
        if not target.events:
            return self._error(job, "GetEvent", StatusType.E_OS_ACCESS,
                               f"{name} is a basic task (no EVENT)"), 0
        if target.pending == 0:
            return self._error(job, "GetEvent", StatusType.E_OS_STATE, f"{name} is suspended"), 0
        return E_OK, target.set_events

    def _stack(self, job: _Job, used: int) -> None:
        stats = job.task.stats
        if used > stats.stack_hwm:
            stats.stack_hwm = used
        if used > job.task.stacksize and not job.stack_fault:
            job.stack_fault = True
            stats.stack_overflows += 1
            self._error(job, "Stack", StatusType.E_OS_STACKFAULT,
                        f"{used} bytes in use, STACKSIZE = {job.task.stacksize}")

    def _get(self, job: _Job, name: str) -> StatusType:
        ceiling = self.ceilings.get(name)
        if ceiling is None:
            return self._error(job, "GetResource", StatusType.E_OS_ID, f"no resource {name}")
        holder = self._holder.get(name)
        if holder is not None:
            return self._error(job, "GetResource", StatusType.E_OS_ACCESS,
                               f"{name} is already occupied by {holder.task.name}")
        if job.task.prio > ceiling:
            return self._error(job, "GetResource", StatusType.E_OS_ACCESS,
                               f"priority {job.task.prio} is above the ceiling {ceiling} of {name} "
                               f"(declare 'RESOURCE = {name};' in TASK {job.task.name})")
        self._holder[name] = job
        job.resources.append(name)
        if ceiling > job.cur_prio:
            job.cur_prio = ceiling
        self._event("get", job.task.name, name)
        return E_OK

    def _release(self, job: _Job, name: str) -> StatusType:
        ceiling = self.ceilings.get(name)
        if ceiling is None:
            return self._error(job, "ReleaseResource", StatusType.E_OS_ID, f"no resource {name}")
        if job.task.prio > ceiling:
            return self._error(job, "ReleaseResource", StatusType.E_OS_ACCESS,
                               f"priority {job.task.prio} is above the ceiling {ceiling} of {name}")
        if name not in job.resources:
            return self._error(job, "ReleaseResource", StatusType.E_OS_NOFUNC,
                               f"{name} is not held by {job.task.name}")
        if job.resources[-1] != name:
            return self._error(job, "ReleaseResource", StatusType.E_OS_NOFUNC,
                               f"{job.resources[-1]} was got after {name} and must be released first")
        self._drop(job, name)
        self._event("release", job.task.name, name)
        if job.task.preemptive:
            self._reschedule()
        return E_OK

    def _drop(self, job: _Job, name: str) -> None:
        job.resources.remove(name)
        del self._holder[name]
        prio = job.task.prio
        for r in job.resources:
            if self.ceilings[r] > prio:
                prio = self.ceilings[r]
        job.cur_prio = prio

    def _chain(self, job: _Job, name: str) -> StatusType:
        if job.resources:
            return self._error(job, "ChainTask", StatusType.E_OS_RESOURCE,
                               f"still holding {', '.join(job.resources)}")
        target = self.tasks.get(name)
        if target is None:
            return self._error(job, "ChainTask", StatusType.E_OS_ID, f"no task {name}")
        if target is not job.task and target.pending >= target.limit:
            target.stats.overruns += 1
            self._event("limit", name, job.task.name)
            return self._error(job, "ChainTask", StatusType.E_OS_LIMIT,
                               f"{name} already has {target.pending} of ACTIVATION = {target.limit} "
                               "activations pending")
        self._terminate(job)
        self._activate(name, self.now, job.task.name)
        return E_OK

    def _terminate(self, job: _Job, implicit: bool = False) -> None:
        if implicit and job.resources:
            held = ", ".join(job.resources)
            self._error(job, "TerminateTask", StatusType.E_OS_MISSINGEND,
                        f"body ended holding {held}; the kernel released them")
            for r in list(reversed(job.resources)):
                self._drop(job, r)
        task = job.task
        stats = task.stats
        resp = self.now - job.release
        stats.completions += 1
        stats.resp_sum += resp
        if resp > stats.resp_max:
            stats.resp_max = resp
        if job.blocked > stats.blocking_max:
            stats.blocking_max = job.blocked
        stats.jobs.append((job.release, job.start, self.now, job.blocked))
        self._event("terminate", task.name, str(job.number))
        if task.deadline is not None and resp > task.deadline:
            stats.deadline_misses += 1
            self._event("deadline", task.name, f"{resp - task.deadline}")
        task.pending -= 1
        self.running = None

    def _set_rel_alarm(self, job: _Job | None, alarm: str, increment: int, cycle: int) -> StatusType:
        al = self.alarms.get(alarm)
        if al is None:
            return self._error(job, "SetRelAlarm", StatusType.E_OS_ID, f"no alarm {alarm}")
        if al.armed:
            return self._error(job, "SetRelAlarm", StatusType.E_OS_STATE, f"alarm {alarm} is in use")
        counter = self.config.counters[self.config.alarms[alarm].counter]
        if not 0 < increment <= counter.maxallowedvalue or (
                cycle and not counter.mincycle <= cycle <= counter.maxallowedvalue):
            return self._error(job, "SetRelAlarm", StatusType.E_OS_VALUE,
                               f"increment {increment} / cycle {cycle} outside the counter's limits")
        al.armed, al.expiry, al.cycle = True, self.ticks + increment, cycle
        self._arm_changed()
        return E_OK
