"""Response-time analysis: the CLI's rta.py against an independent oracle, and the simulator
against both on random task sets (seeded, bounded)."""
from __future__ import annotations

import json
import math
import random


from iswhm_dsl.nxt_sim.osek.costs import parse_costs
from iswhm_dsl.nxt_sim.osek.oil import parse
from iswhm_dsl.nxt_sim.osek.rta import RtaTask, analyse
from iswhm_dsl.nxt_sim.osek.schedule import simulate

from oracles.rta_oracle import all_worst_responses

CLOCK = 1_000_000  # 1 cycle = 1 us
TICK = 1000


def test_textbook_example():
    # Burns & Wellings: (T, C) = (7, 3), (12, 3), (20, 5) -> R = 3, 6, 20
    tasks = [RtaTask("a", 3, 3, 7, 7), RtaTask("b", 2, 3, 12, 12), RtaTask("c", 1, 5, 20, 20)]
    got = {n: r.bound for n, r in analyse(tasks).items()}
    assert got == {"a": 3, "b": 6, "c": 20}


def test_blocking_by_hand():
    # L holds R (ceiling 3) for 4; N is non-preemptive with C = 6; H (3) is blocked by max(4, 6).
    tasks = [RtaTask("H", 3, 2, 100, 100, True, (("R", 1),)),
             RtaTask("M", 2, 3, 100, 100, True),
             RtaTask("N", 1, 6, 100, 100, False),
             RtaTask("L", 0, 5, 100, 100, True, (("R", 4),))]
    res = analyse(tasks)
    assert [res[n].blocking for n in "HMNL"] == [6, 6, 4, 0]
    assert res["H"].bound == 8 and res["M"].bound == 11 and res["L"].bound == 16


def random_task_set(rng: random.Random, n: int):
    """Tasks as the oracle's dicts plus what is needed to write OIL and costs files."""
    periods = [2, 4, 5, 10, 20, 25, 50]
    budget = rng.uniform(0.3, 0.95)
    shares = [rng.random() + 0.05 for _ in range(n)]
    tasks = []
    synchronous = rng.random() < 0.5
    for k in range(n):
        T = rng.choice(periods) * TICK
        C = max(20, int(budget * shares[k] / sum(shares) * T))
        uses = [r for r in ("R1", "R2") if rng.random() < 0.45]
        body, sections, left = [], [], C
        first = rng.randint(0, left // 3)
        if first:
            body.append({"compute_cycles": first})
            left -= first
        for r in uses:
            length = rng.randint(1, max(1, left // 2))
            body.append({"resource": r, "body": [{"compute_cycles": length}]})
            sections.append((r, length))
            left -= length
        if left > 0:
            body.append({"compute_cycles": left})
        tasks.append({"name": f"T{k}", "prio": rng.randint(1, n + 1), "C": C, "T": T, "D": T,
                      "non": rng.random() < 0.25, "sections": sections, "uses": uses, "body": body,
                      "offset": 1 if synchronous else rng.randint(1, T // TICK)})
    return tasks


def write_files(tasks):
    lines = ["CPU rnd {", "  OS o { STATUS = EXTENDED; };"]
    lines += ["  RESOURCE R1 { RESOURCEPROPERTY = STANDARD; };",
              "  RESOURCE R2 { RESOURCEPROPERTY = STANDARD; };"]
    for t in tasks:
        res = "".join(f" RESOURCE = {r};" for r in t["uses"])
        lines.append(f"  TASK {t['name']} {{ PRIORITY = {t['prio']}; SCHEDULE = "
                     f"{'NON' if t['non'] else 'FULL'}; ACTIVATION = 1; AUTOSTART = FALSE;{res} }};")
    lines.append("  COUNTER SysTimerCnt { MINCYCLE = 1; MAXALLOWEDVALUE = 100000; TICKSPERBASE = 1; };")
    for t in tasks:
        lines.append(f"  ALARM a_{t['name']} {{ COUNTER = SysTimerCnt; ACTION = ACTIVATETASK {{ TASK = "
                     f"{t['name']}; }}; AUTOSTART = TRUE {{ ALARMTIME = {t['offset']}; CYCLETIME = "
                     f"{t['T'] // TICK}; }}; }};")
    lines.append("};")
    cfg = parse("\n".join(lines), "rnd.oil")
    return cfg


def costs_for(tasks, cfg, isr_us=0):
    doc = {"clock_hz": CLOCK, "tick_isr_us": isr_us,
           "tasks": {t["name"]: {"body": t["body"]} for t in tasks}}
    return parse_costs(json.dumps(doc), "rnd.json", cfg)


def test_rta_agrees_with_oracle_on_random_sets():
    rng = random.Random(20240601)
    compared = 0
    for _ in range(300):
        tasks = random_task_set(rng, rng.randint(2, 6))
        cfg = write_files(tasks)
        isr_us = rng.choice([0, 0, 7, 30])
        costs = costs_for(tasks, cfg, isr_us)
        mine = analyse(costs.rta_tasks(cfg, TICK), cfg.ceilings(), (TICK, isr_us))
        oracle = all_worst_responses(tasks, (TICK, isr_us))
        for name, res in mine.items():
            assert res.bound == oracle[name], (name, tasks)
            compared += res.bound is not None
    assert compared > 300  # most tasks get a bound: the test is not vacuous


def test_simulation_never_exceeds_the_oracle():
    rng = random.Random(77)
    checked = 0
    for case in range(70):
        tasks = random_task_set(rng, rng.randint(2, 5))
        cfg = write_files(tasks)
        isr_us = rng.choice([0, 0, 10])
        costs = costs_for(tasks, cfg, isr_us)
        oracle = all_worst_responses(tasks, (TICK, isr_us))
        hyper = math.lcm(*(t["T"] for t in tasks))
        duration_ms = (2 * hyper + max(t["offset"] for t in tasks) * TICK) / TICK
        report, _ = simulate(cfg, costs, duration_ms)
        prios = [t["prio"] for t in tasks]
        plain = (isr_us == 0 and len(set(prios)) == len(prios) and
                 not any(t["non"] or t["uses"] for t in tasks) and tasks[0]["offset"] == 1 and
                 len({t["offset"] for t in tasks}) == 1 and None not in oracle.values() and
                 not any(r.overruns for r in report.tasks))
        for row in report.tasks:
            bound = oracle[row.task]
            if bound is None:
                continue
            checked += 1
            assert row.sim_max_us <= bound, (case, row, tasks)
            assert not row.exceeds_bound
            if plain and row.completions:
                # synchronous release, preemptive, no blocking: the first job meets the bound
                assert row.sim_max_us == bound, (case, row)
    assert checked > 100


def test_simulation_reaches_the_bound_for_synchronous_preemptive_sets():
    rng = random.Random(5)
    hits = 0
    for _ in range(40):
        tasks = random_task_set(rng, 4)
        for k, t in enumerate(tasks):
            t.update(prio=k + 1, non=False, uses=[], sections=[], offset=1, C=int(t["C"] * 0.7))
            t["body"] = [{"compute_cycles": t["C"]}]
        cfg = write_files(tasks)
        costs = costs_for(tasks, cfg)
        oracle = all_worst_responses(tasks)
        report, _ = simulate(cfg, costs, 2 * math.lcm(*(t["T"] for t in tasks)) / TICK + 1)
        if None in oracle.values():
            continue  # an overloaded task loses activations, so the others see less interference
        for row in report.tasks:
            assert row.sim_max_us == oracle[row.task]
            hits += 1
    assert hits >= 40
