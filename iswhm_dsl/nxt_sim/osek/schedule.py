"""Simulate a task set on its own from a costs file and set the result beside the RTA bounds."""
from __future__ import annotations

from dataclasses import asdict, dataclass

from iswhm_dsl.nxt_sim.osek.costs import CostFile
from iswhm_dsl.nxt_sim.osek.oil_config import OilConfig
from iswhm_dsl.nxt_sim.osek.kernel import Kernel
from iswhm_dsl.nxt_sim.osek.rta import analyse

TICK_US = 1000


@dataclass(frozen=True)
class TaskRow:
    """One task's line of the schedule report; times in microseconds."""

    task: str
    priority: int
    schedule: str
    period_us: float
    deadline_us: float
    wcet_us: float
    rta_us: float | None  # None: no bound (busy period longer than the period)
    blocking_us: float
    sim_max_us: float
    sim_mean_us: float
    activations: int
    completions: int
    deadline_misses: int
    overruns: int
    preemptions: int
    cpu: float  # share of the CPU
    stack_hwm: int
    stacksize: int
    exceeds_bound: bool  # the simulator beat the analysis: a bug in one of them


@dataclass(frozen=True)
class ScheduleReport:
    oil: str
    costs: str
    duration_ms: float
    clock_hz: int
    tick_isr_us: float
    simulated_us: float  # where the clock stopped (the last tick's interrupt may end past duration)
    cpu: float
    kernel_errors: list[str]
    tasks: list[TaskRow]
    warnings: list[str]  # OIL warnings (features parsed but not simulated, ...)

    @property
    def failed(self) -> bool:
        return bool(self.kernel_errors) or any(
            r.exceeds_bound or r.deadline_misses or r.overruns or r.rta_us is None
            or r.rta_us > r.deadline_us for r in self.tasks)

    def as_dict(self) -> dict:
        return asdict(self)


def simulate(config: OilConfig, costs: CostFile, duration_ms: float) -> tuple[ScheduleReport, Kernel]:
    """Run the task set for ``duration_ms`` with every job taking its worst-case time."""
    hz = costs.clock_hz
    us = 1_000_000 / hz
    tick_cycles = hz * TICK_US // 1_000_000
    rta_tasks = costs.rta_tasks(config, tick_cycles)
    bounds = analyse(rta_tasks, config.ceilings(), (tick_cycles, costs.tick_isr_cycles))
    deadlines = {t.name: t.deadline * us for t in rta_tasks}
    kernel = Kernel(config, {n: c.body() for n, c in costs.tasks.items()}, clock_hz=hz,
                    tick_us=TICK_US, tick_isr_cycles=costs.tick_isr_cycles, deadlines_us=deadlines)
    kernel.run(duration_ms * 1000)
    late = kernel.late_jobs()
    rows = []
    for t in rta_tasks:
        s = kernel.stats(t.name)
        b = bounds[t.name]
        if costs.tasks[t.name].loop is not None:
            # an extended task's jobs are its event jobs: from the SetEvent that wakes it to its next
            # WaitEvent; its one activation never ends, so it is no late job
            state = kernel.tasks[t.name]
            late_now = state.event_release >= 0 and kernel.now - state.event_release > t.deadline
            resp_max, jobs = s.event_resp_max, s.event_jobs
            resp_mean = s.event_resp_sum / jobs if jobs else 0.0
            releases, misses = jobs + (state.event_release >= 0), s.event_misses + late_now
        else:
            resp_max, resp_mean, releases, jobs = s.resp_max, s.resp_mean, s.activations, s.completions
            misses = s.deadline_misses + sum(1 for name, _ in late if name == t.name)
        rows.append(TaskRow(
            t.name, t.priority, "FULL" if t.preemptive else "NON", t.period * us, t.deadline * us,
            t.wcet * us, None if b.bound is None else b.bound * us, b.blocking * us, resp_max * us,
            resp_mean * us, releases, jobs, misses, s.overruns, s.preemptions,
            s.busy / kernel.now if kernel.now else 0.0, s.stack_hwm, config.tasks[t.name].stacksize,
            b.bound is not None and resp_max > b.bound))
    errors = [e.format(hz) for e in kernel.errors]
    report = ScheduleReport(config.path, costs.path, duration_ms, hz, costs.tick_isr_cycles * us,
                            kernel.now * us, kernel.cpu_utilisation(), errors, rows,
                            [w.format() for w in config.warnings])
    return report, kernel


def format_table(report: ScheduleReport) -> str:
    """The human-readable report: one line per task, times in ms."""
    head = (f"{'task':<14}{'prio':>5} {'sched':<5}{'period':>9}{'deadline':>10}{'wcet':>9}"
            f"{'R_rta':>9}{'R_max':>9}{'R_mean':>9}{'miss':>6}{'lost':>6}{'preempt':>8}"
            f"{'cpu%':>7}{'stack':>11}  check")
    lines = [f"schedule of {report.oil} with {report.costs}: {report.duration_ms:g} ms simulated at "
             f"{report.clock_hz / 1e6:g} MHz, counter interrupt {report.tick_isr_us:g} us", head]
    for r in report.tasks:
        rta = "none" if r.rta_us is None else f"{r.rta_us / 1000:.3f}"
        if r.exceeds_bound:
            check = "BUG: simulated response exceeds the RTA bound"
        elif r.rta_us is None or r.rta_us > r.deadline_us:
            check = "unschedulable by RTA"
        elif r.deadline_misses or r.overruns:
            check = "deadline missed"
        else:
            check = "ok"
        lines.append(
            f"{r.task:<14}{r.priority:>5} {r.schedule:<5}{r.period_us / 1000:>9.3f}"
            f"{r.deadline_us / 1000:>10.3f}{r.wcet_us / 1000:>9.3f}{rta:>9}{r.sim_max_us / 1000:>9.3f}"
            f"{r.sim_mean_us / 1000:>9.3f}{r.deadline_misses:>6}{r.overruns:>6}{r.preemptions:>8}"
            f"{100 * r.cpu:>7.2f}{f'{r.stack_hwm}/{r.stacksize}':>11}  {check}")
    lines.append(f"CPU utilisation {100 * report.cpu:.2f}% (interrupt included); "
                 f"{len(report.kernel_errors)} kernel error(s)")
    lines.extend(f"  {e}" for e in report.kernel_errors[:20])
    return "\n".join(lines)
