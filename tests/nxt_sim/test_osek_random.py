"""The kernel against OSEK's rules on random task sets: a replay of each trace checks, instant by
instant, what the rules allow (independent of the kernel's data structures)."""
from __future__ import annotations

from iswhm_dsl.nxt_sim.osek.kernel_errors import StatusType
from iswhm_dsl.nxt_sim.osek.tasks import (
    ActivateTask,
    ChainTask,
    ClearEvent,
    Compute,
    GetResource,
    ReleaseResource,
    Schedule,
    SetEvent,
    WaitEvent,
)

from oracles.osek_systems import MS, kernel, oil


def check_trace(k, cfg, isr=0):
    """Replay the trace and check OSEK's rules at every instant (independent of the kernel's
    data structures): one job runs; a FULL job never runs while a ready job has a higher priority
    than its current (ceiling-raised) one; the CPU is never idle with a job ready; resources are
    held by one job at a time and released in LIFO order; jobs start in FIFO order per priority."""
    ceil = cfg.ceilings()
    prio = {n: t.priority for n, t in cfg.tasks.items()}
    full = {n: t.preemptive for n, t in cfg.tasks.items()}
    queued = {n: 0 for n in cfg.tasks}  # activated, not yet started
    preempted: dict[str, int] = {}  # task -> its current priority while preempted
    held: dict[str, list[str]] = {n: [] for n in cfg.tasks}
    holder: dict[str, str] = {}
    running = None
    order: list[tuple[int, str]] = []  # activation order of not-yet-started jobs: (prio, task)

    def cur(task):
        return max([prio[task]] + [ceil[r] for r in held[task]])

    def check(now, next_time):
        ready = [prio[t] for t, n in queued.items() if n and t != running] + \
            [p for t, p in preempted.items() if t != running]
        if running is None and ready:
            # only while the counter interrupt of this tick runs
            assert isr and now % MS == 0 and next_time == now + isr, ("idle with a ready job", now)
        elif running is not None and full[running]:
            assert all(p <= cur(running) for p in ready), (running, ready, now)

    events = k.trace
    for i, ev in enumerate(events):
        if ev.kind == "activate":
            queued[ev.task] += 1
            order.append((prio[ev.task], ev.task))
        elif ev.kind == "start":
            assert running is None
            # FIFO: no job of the same priority activated earlier is still waiting to start
            first = next(t for p, t in order if p == prio[ev.task])
            assert first == ev.task or queued[first] == 0 or first == ev.task
            order.remove((prio[ev.task], ev.task))
            queued[ev.task] -= 1
            running = ev.task
        elif ev.kind == "resume":
            assert running is None and ev.task in preempted
            del preempted[ev.task]
            running = ev.task
        elif ev.kind == "preempt":
            assert running == ev.task
            preempted[ev.task] = cur(ev.task)
            running = None
        elif ev.kind == "wait":
            assert running == ev.task and not held[ev.task]
            running = None
        elif ev.kind == "ready":  # released from waiting: ready again at its own priority
            assert ev.task not in preempted and running != ev.task
            preempted[ev.task] = prio[ev.task]
        elif ev.kind == "terminate":
            assert running == ev.task and not held[ev.task]
            running = None
        elif ev.kind == "get":
            assert running == ev.task and ev.detail not in holder
            holder[ev.detail] = ev.task
            held[ev.task].append(ev.detail)
        elif ev.kind == "release":
            assert running == ev.task and held[ev.task][-1] == ev.detail
            held[ev.task].pop()
            del holder[ev.detail]
        if i + 1 == len(events) or events[i + 1].time != ev.time:
            check(ev.time, events[i + 1].time if i + 1 < len(events) else None)


def random_system(rng):
    n = rng.randint(2, 5)
    res = ["R1", "R2"]
    tasks, alarms = [], []
    for i in range(n):
        uses = [r for r in res if rng.random() < 0.5]
        tasks.append((f"T{i}", rng.randint(1, 4), rng.choice(["FULL", "FULL", "NON"]),
                      rng.randint(1, 3), uses, rng.random() < 0.2))
        if rng.random() < 0.8:
            alarms.append((f"T{i}", rng.randint(1, 5), rng.choice([2, 3, 5, 7, 10])))
    extended = rng.random() < 0.5
    extra = []
    if extended:  # an endless extended task woken by SetEvent from the others and by an alarm
        tasks.append(("X", rng.randint(1, 4), rng.choice(["FULL", "NON"]), 1, [], True, ["EvX"]))
        extra.append("  EVENT EvX { MASK = AUTO; };")
        if rng.random() < 0.5:
            extra.append("  ALARM aX { COUNTER = SysTimerCnt; ACTION = SETEVENT { TASK = X; EVENT = "
                         f"EvX; }}; AUTOSTART = TRUE {{ ALARMTIME = 3; CYCLETIME = {rng.randint(2, 9)};"
                         " }; };")
    cfg = oil(tasks, alarms, resources=res, extra=extra)
    names = [t[0] for t in tasks if t[0] != "X"]
    plans = {}
    for name, _, _, _, uses, _, *_ in tasks:
        if name == "X":
            continue
        steps = []
        for _ in range(rng.randint(1, 4)):
            steps.append(("c", rng.randint(50, 900)))
            r = rng.random()
            if r < 0.3 and uses:
                got = rng.sample(uses, rng.randint(1, len(uses)))
                steps += [("g", x) for x in got]
                steps.append(("c", rng.randint(10, 400)))
                steps += [("r", x) for x in reversed(got)]
            elif r < 0.45:
                steps.append(("a", rng.choice(names)))
            elif r < 0.55:
                steps.append(("s", None))
            elif r < 0.7 and extended:
                steps.append(("e", None))
        if rng.random() < 0.15:
            steps.append(("chain", rng.choice(names)))
        plans[name] = steps

    def make(steps):
        def body(ctx):
            for kind, arg in steps:
                if kind == "c":
                    yield Compute(arg)
                elif kind == "g":
                    yield GetResource(arg)
                elif kind == "r":
                    yield ReleaseResource(arg)
                elif kind == "a":
                    yield ActivateTask(arg)
                elif kind == "s":
                    yield Schedule()
                elif kind == "e":
                    yield SetEvent("X", "EvX")
                else:
                    yield ChainTask(arg)
        return body
    bodies = {name: make(p) for name, p in plans.items()}
    if extended:
        cost = rng.randint(50, 700)

        def x(ctx):
            while True:
                yield WaitEvent("EvX")
                yield ClearEvent("EvX")
                yield Compute(cost)
        bodies["X"] = x
    return cfg, bodies


def test_random_systems_follow_the_osek_rules():
    import random

    rng = random.Random(2026)
    checked = woken = 0
    for _ in range(120):
        cfg, bodies = random_system(rng)
        isr = rng.choice([0, 0, 37])
        k = kernel(cfg, bodies, tick_isr_cycles=isr)
        k.run(60_000)
        check_trace(k, cfg, isr)
        assert all(e.code == StatusType.E_OS_LIMIT for e in k.errors)  # bodies are well formed
        for name in cfg.tasks:
            s = k.stats(name)
            assert s.completions <= s.activations and s.activations + s.overruns >= s.completions
        checked += len(k.trace)
        woken += sum(1 for e in k.trace if e.kind == "ready")
    assert checked > 10_000 and woken > 200
