"""Independent response-time oracle for the tests (not shared with iswhm_dsl.nxt_sim.osek.rta).

Instead of the fixed-point iteration it walks the time axis: the level-i demand
    W(t) = C_i + B_i + sum_{j: prio_j >= prio_i, j != i} ceil(t / T_j) C_j (+ the interrupt)
is constant between consecutive release instants k*T_j, so on each such interval (a, b] the first
t with W(t) <= t is max(a + 1, W(b)) if that is <= b. The first interval where that happens gives the
worst-case response time. Blocking is worked out from the list of non-preemptable regions of
lower-priority tasks. Tasks are plain dicts: name, prio, C, T, D, non, sections [(res, len)],
uses [resources declared in the OIL file].
"""
from __future__ import annotations


def ceiling_table(tasks):
    table = {}
    for t in tasks:
        for r in t["uses"]:
            table.setdefault(r, []).append(t["prio"])
    return {r: max(ps) for r, ps in table.items()}


def blocking_time(i, tasks):
    ceil = ceiling_table(tasks)
    regions = [0]
    for low in tasks:
        if low["prio"] < i["prio"]:
            if low["non"]:
                regions.append(low["C"])
            regions.extend(length for res, length in low["sections"] if ceil[res] >= i["prio"])
    return max(regions)


def worst_response(i, tasks, isr=None):
    others = [(j["T"], j["C"]) for j in tasks if j is not i and j["prio"] >= i["prio"]]
    if isr is not None and isr[1] > 0:
        others.append(isr)
    base = i["C"] + blocking_time(i, tasks)
    horizon = i["T"]
    points = {horizon}
    for period, _ in others:
        points.update(range(period, horizon + 1, period))
    a = 0
    for b in sorted(points):
        w = base + sum(((b + period - 1) // period) * cost for period, cost in others)
        t = max(a + 1, w)
        if t <= b:
            return t
        a = b
    return None


def all_worst_responses(tasks, isr=None):
    return {t["name"]: worst_response(t, tasks, isr) for t in tasks}
