"""Kernel traces turned into what plots need: execution intervals per task, and per task the jobs,
releases, deadlines, preemptions and deadline misses of a window (the schedule Gantt chart)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from iswhm_dsl.nxt_sim.osek.kernel_records import TraceEvent


def execution_intervals(trace: Iterable[TraceEvent], end: int) -> list[tuple[str, int, int]]:
    """(task, start, stop) in cycles for every stretch a task held the CPU, in time order.

    A stretch opens at ``start``/``resume`` and closes at ``preempt``/``terminate``/``wait`` (or at ``end``
    for the job still running). The counter interrupt's own time is not cut out.
    """
    out: list[tuple[str, int, int]] = []
    running: tuple[str, int] | None = None
    for ev in trace:
        if ev.kind in ("start", "resume"):
            if running is not None and running[1] < ev.time:
                out.append((running[0], running[1], ev.time))
            running = (ev.task, ev.time)
        elif ev.kind in ("preempt", "terminate", "wait") and running is not None and \
                running[0] == ev.task:
            if running[1] < ev.time:
                out.append((ev.task, running[1], ev.time))
            running = None
    if running is not None and running[1] < end:
        out.append((running[0], running[1], end))
    return out


@dataclass(frozen=True)
class Job:
    """One job of a task as a Gantt chart shows it (cycles): its release, its absolute deadline
    (None: the task has none), when it finished (None: still unfinished at the end of the trace)."""

    release: int
    deadline: int | None
    finish: int | None
    missed: bool  # finished past its deadline, or unfinished and already past it


@dataclass(frozen=True)
class GanttRow:
    """What the schedule chart draws for one task over a window (all times in cycles)."""

    task: str
    priority: int
    period: int | None  # the cycle of the alarm that activates it (None: not periodic)
    relative_deadline: int | None
    runs: tuple[tuple[int, int], ...]  # stretches on the CPU, clipped to the window
    releases: tuple[int, ...]  # job releases inside the window (the alarm's nominal time)
    jobs: tuple[Job, ...]  # every job whose [release, deadline or finish] overlaps the window
    preemptions: tuple[tuple[int, int, str], ...]  # (preempted at, resumed at, by task) in the window

    @property
    def deadlines(self) -> tuple[int, ...]:
        return tuple(j.deadline for j in self.jobs if j.deadline is not None)

    @property
    def misses(self) -> tuple[Job, ...]:
        return tuple(j for j in self.jobs if j.missed)


@dataclass(frozen=True)
class Window:
    """A stretch of the schedule to plot (cycles) and why it was chosen (the chart's caption)."""

    lo: int
    hi: int
    reason: str


def task_jobs(kernel, task: str) -> list[Job]:
    """Every job of a basic task, finished (the kernel's job records) and unfinished, by release."""
    state = kernel.tasks[task]
    # an extended task's one activation never ends; its event jobs are not drawn, nor its deadline
    d = None if state.events else state.deadline
    jobs = [Job(rel, None if d is None else rel + d, fin, d is not None and fin - rel > d)
            for rel, _s, fin, _b in state.stats.jobs]
    jobs += [Job(job.release, None if d is None else job.release + d, None,
                 d is not None and kernel.now - job.release > d)
             for job in _unfinished(kernel) if job.task is state]
    return sorted(jobs, key=lambda j: (j.release, j.finish is None))


def _unfinished(kernel) -> list:
    """The kernel's jobs not yet terminated: running, ready (preempted or queued) or waiting."""
    jobs = [kernel.running] if kernel.running is not None else []
    for q in kernel._ready.values():
        jobs.extend(q)
    jobs.extend(t.waiting for t in kernel.tasks.values() if t.waiting is not None)
    return jobs


def gantt_rows(kernel, window: Window) -> list[GanttRow]:
    """One row per task of the kernel's OIL configuration, highest priority first (ties by name)."""
    lo, hi = window.lo, window.hi
    config = kernel.config
    names = sorted(kernel.tasks, key=lambda n: (-kernel.tasks[n].prio, n))
    runs: dict[str, list[tuple[int, int]]] = {n: [] for n in names}
    for task, a, b in execution_intervals(kernel.trace, kernel.now):
        if task in runs and b > lo and a < hi:
            runs[task].append((max(a, lo), min(b, hi)))
    preempted: dict[str, list[tuple[int, int, str]]] = {n: [] for n in names}
    open_at: dict[str, int] = {}
    by: dict[str, str] = {}
    last_preempted: str | None = None
    for ev in kernel.trace:
        if ev.task not in runs:
            continue
        if ev.kind == "preempt":
            open_at[ev.task] = ev.time
            last_preempted = ev.task
        elif ev.kind in ("start", "resume"):
            if last_preempted is not None and last_preempted != ev.task:
                by[last_preempted] = ev.task
            last_preempted = None
            if ev.kind == "resume" and ev.task in open_at:
                a = open_at.pop(ev.task)
                if ev.time > lo and a < hi:
                    preempted[ev.task].append((a, ev.time, by.pop(ev.task, "?")))
    for task, a in open_at.items():
        if a < hi:
            preempted[task].append((a, kernel.now, by.get(task, "?")))
    rows = []
    for n in names:
        state = kernel.tasks[n]
        ticks = config.period_ticks(n)
        every = task_jobs(kernel, n)
        jobs = tuple(j for j in every
                     if j.release <= hi and max(j.deadline or 0, kernel.now if j.finish is None else j.finish) >= lo)
        rows.append(GanttRow(n, state.prio, ticks * kernel.tick_cycles if ticks else None,
                             None if state.events else state.deadline,
                             tuple(runs[n]), tuple(j.release for j in every if lo <= j.release <= hi), jobs, tuple(preempted[n])))
    return rows


def job_window(kernel, job: Job, reason: str, min_cycles: int, margin: int) -> Window:
    """A window from ``margin`` before ``job``'s release to past its finish (or deadline), at least
    ``min_cycles`` wide, clipped to the simulated time."""
    end = job.finish if job.finish is not None else kernel.now
    lo = max(0, job.release - margin)
    hi = max(lo + min_cycles, end + margin)
    return Window(lo, min(hi, max(kernel.now, lo + 1)), reason)


def first_miss(kernel) -> tuple[str, Job] | None:
    """The task and job of the earliest deadline miss (by deadline), if any."""
    best = None
    for n in sorted(kernel.tasks):
        for j in task_jobs(kernel, n):
            if j.missed and (best is None or (j.deadline, n) < (best[1].deadline, best[0])):
                best = (n, j)
    return best


def schedule_window(kernel, min_ms: float = 25.0, margin_ms: float = 2.0) -> Window:
    """The window ``iswhm schedule --plot`` draws: the first deadline miss if there is one, else the
    longest response of the lowest-priority task (the job most other tasks preempt)."""
    per_ms = kernel.clock_hz // 1000
    width, margin = round(min_ms * per_ms), round(margin_ms * per_ms)
    miss = first_miss(kernel)
    if miss is not None:
        n, j = miss
        return job_window(kernel, j, f"the first deadline miss: {n}, released {j.release / per_ms:g} ms, "
                          f"deadline {j.deadline / per_ms:g} ms", width, margin)
    low = sorted(kernel.tasks, key=lambda n: (kernel.tasks[n].prio, n))
    for n in low:
        done = [j for j in task_jobs(kernel, n) if j.finish is not None]
        if done:
            j = max(done, key=lambda j: (j.finish - j.release, -j.release))
            return job_window(kernel, j, f"the longest response of {n} (lowest priority): "
                              f"{(j.finish - j.release) / per_ms:.3f} ms, released {j.release / per_ms:g} ms",
                              width, margin)
    return Window(0, max(1, min(width, kernel.now)), "the start of the run (no job finished)")
