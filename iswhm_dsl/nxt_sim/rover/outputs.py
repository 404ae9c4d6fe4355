"""What ``iswhm simulate`` writes for one scenario run: trace.csv, trace.png, schedule.png, report.json.

Every output is a pure function of the run, so the same scenario, seed and target give the same
bytes: CSV numbers are printed with fixed precision, PNGs come from matplotlib's Agg backend with
the software/date metadata removed, JSON keys are sorted.
"""
from __future__ import annotations

import json


NOTABLE = ("deadline", "error", "limit")


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}"


def health_names(run) -> list[str]:
    return [run.task.model.names[i] for i in run.task.model.health_outputs()]


def _events_by_row(run, step_ms: int) -> dict[int, list[str]]:
    """Notable kernel events (deadline misses, errors, refused activations), ISWHM completions
    and fault onsets/ends, keyed by the 10 ms row that contains them."""
    k = run.world.kernel
    per_ms = k.clock_hz / 1000.0
    rows: dict[int, list[str]] = {}

    def add(t_ms: float, text: str) -> None:
        key = int(-(-t_ms // step_ms) * step_ms)  # the row at or after the event
        rows.setdefault(key, []).append(text)

    for ev in k.trace:
        if ev.kind in NOTABLE or (ev.kind == "terminate" and ev.task == "TaskISWHM"):
            add(ev.time / per_ms, f"{ev.kind}:{ev.task}")
    for f in run.scenario.faults:
        add(f.onset_ms, f"fault_onset:{f.kind}")
        if f.duration_ms is not None:
            add(f.onset_ms + f.duration_ms, f"fault_end:{f.kind}")
    return rows


def trace_csv(run) -> str:
    """One row per 10 ms sample: plant signals, control mode, the latest ISWHM evidence and the
    published posteriors P(health = ok), and the task events of that interval."""
    healths = health_names(run)
    ev_names = [v.name for v in run.task.plan.vars]
    records = run.task.records
    step = run.world.log_every_ms
    events = _events_by_row(run, step)
    head = ["t_ms", "x_m", "v_mps", "motor_dps_L", "motor_dps_R", "axle_dps_L", "axle_dps_R",
            "current_A_L", "current_A_R", "battery_V", "sonar_cm", "touch", "acc_x", "acc_y", "acc_z",
            "duty_L", "duty_R", "mode"] + [f"ev:{n}" for n in ev_names] + [f"p:{h}" for h in healths] + ["events"]
    lines = [",".join(head)]
    r = -1
    for s in run.world.samples:
        while r + 1 < len(records) and records[r + 1].t_ms <= s.t_ms:
            r += 1
        ev = records[r].evidence if r >= 0 else {}
        row = [str(s.t_ms), _fmt(s.x), _fmt(s.v), _fmt(s.motor_dps[0], 2), _fmt(s.motor_dps[1], 2),
               _fmt(s.axle_dps[0], 2), _fmt(s.axle_dps[1], 2), _fmt(s.current[0]), _fmt(s.current[1]),
               _fmt(s.battery_v), str(s.sonar_cm), str(int(s.touch)), _fmt(s.acc[0], 3), _fmt(s.acc[1], 3),
               _fmt(s.acc[2], 3), _fmt(s.duty[0], 2), _fmt(s.duty[1], 2), s.mode]
        row += [ev.get(n, "") for n in ev_names]
        row += [_fmt(s.health[h], 6) if h in s.health else "" for h in healths]
        row.append(";".join(events.get(s.t_ms, [])))
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _figure_bytes(fig) -> bytes:
    from iswhm_dsl.nxt_sim.rover.schedule_plot import figure_bytes

    return figure_bytes(fig)


def _pyplot():
    from iswhm_dsl.nxt_sim.rover.schedule_plot import pyplot

    return pyplot()


def trace_png(run) -> bytes:
    """trace.png, drawn in matplotlib's default style whatever the local matplotlibrc says."""
    from iswhm_dsl.nxt_sim.rover.schedule_plot import fixed_style

    with fixed_style():
        return _trace_png(run)


def _trace_png(run) -> bytes:
    """Figure 7's panels: battery, sonar (its "no echo" drawn as such), touch on its own axis, wheel and
    motor speeds with the drive commands, accelerometer, and every health posterior labelled, with the
    fault onset and the detection time marked."""
    plt = _pyplot()
    S = run.world.samples
    t = [s.t_ms for s in S]
    fig, ax = plt.subplots(6, 1, figsize=(9, 12), sharex=True,
                           gridspec_kw={"height_ratios": [1, 1.2, 0.4, 1.2, 1, 1.6]})
    ax[0].plot(t, [s.battery_v for s in S], color="tab:pink", lw=1)
    ax[0].set_ylabel("battery [V]")
    ax[1].plot(t, [s.sonar_cm if s.sonar_cm != 255 else float("nan") for s in S], color="tab:blue", lw=1,
               label="sonar echo")
    silent = [s.t_ms for s in S if s.sonar_cm == 255]
    if silent:
        top = max([s.sonar_cm for s in S if s.sonar_cm != 255] or [100]) * 1.05 + 5
        ax[1].plot(silent, [top] * len(silent), "|", color="tab:gray", ms=6, label="no echo (255)")
    ax[1].set_ylabel("sonar [cm]")
    ax[1].legend(loc="upper right", fontsize=7)
    ax[2].step(t, [int(s.touch) for s in S], where="post", color="tab:red", lw=1)
    ax[2].set_yticks([0, 1], ["open", "pressed"])
    ax[2].set_ylim(-0.2, 1.2)
    ax[2].set_ylabel("touch")
    for side, name in ((0, "L"), (1, "R")):
        ax[3].plot(t, [s.axle_dps[side] for s in S], lw=1, color="black" if side else "gray",
                   label=f"wheel {name}")
        ax[3].plot(t, [s.motor_dps[side] for s in S], lw=1, ls="--", color="tab:green" if side else "olive",
                   label=f"motor {name}")
    drive = ax[3].twinx()
    drive.step(t, [s.duty[0] for s in S], where="post", color="tab:purple", lw=0.8, alpha=0.7, label="duty L")
    drive.step(t, [s.duty[1] for s in S], where="post", color="tab:cyan", lw=0.8, alpha=0.7, label="duty R")
    drive.set_ylabel("drive command (duty)", fontsize=8)
    drive.legend(loc="lower right", fontsize=7)
    ax[3].set_ylabel("speed [deg/s]")
    ax[3].legend(loc="upper right", fontsize=7, ncol=2)
    for i, axis in enumerate("xyz"):
        ax[4].plot(t, [s.acc[i] for s in S], lw=0.8, label=f"acc {axis}")
    ax[4].set_ylabel("accelerometer")
    ax[4].legend(loc="upper right", fontsize=7, ncol=3)
    culprit = run.scenario.expect.culprit
    for h in health_names(run):
        pts = [(r.t_ms, r.posteriors[h]) for r in run.task.records]
        if not pts:
            continue
        xs, ys = zip(*pts)
        bold = h == culprit or (h == "Health_SW" and culprit is None)
        ax[5].step(xs, ys, where="post", lw=2 if bold else 0.9, color="tab:red" if bold else None,
                   alpha=1 if bold else 0.8, label=h)
    ax[5].axhline(0.5, color="gray", lw=0.5, ls=":")
    ax[5].set_ylim(-0.05, 1.05)
    ax[5].set_ylabel("P(health ok)")
    ax[5].set_xlabel("t [ms]")
    ax[5].legend(loc="lower left", fontsize=6, ncol=3)
    onset = run.scenario.onset_ms
    detected = getattr(run.outcome, "detected_ms", None)
    for a in ax:
        if onset is not None:
            a.axvline(onset, color="tab:orange", ls="--", lw=1)
        if detected is not None:
            a.axvline(detected, color="tab:red", ls="-.", lw=1)
        a.grid(alpha=0.3)
    ax[0].set_title(f"scenario {run.scenario.name} (seed {run.scenario.seed}, {run.task.target})"
                    + (f", fault onset {onset:g} ms" if onset is not None else "")
                    + (f", detected {detected:g} ms" if detected is not None else ""), fontsize=10)
    fig.tight_layout()
    return _figure_bytes(fig)


def schedule_window(run, width_ms: float = 25.0):
    """The chart's window (``schedule_plot.run_window``): around the ISWHM job that first detected
    the fault, else the fault onset, else the first deadline miss, else the first ISWHM job."""
    from iswhm_dsl.nxt_sim.rover.schedule_plot import run_window

    return run_window(run, width_ms)


def schedule_png(run, window=None) -> bytes:
    """A Gantt chart of the OSEK tasks over ``window`` (a ``trace.Window``; default
    :func:`schedule_window`): releases, deadlines, preemptions, misses (``schedule_plot``)."""
    from iswhm_dsl.nxt_sim.rover.schedule_plot import gantt_png

    onset = run.scenario.onset_ms
    detected = getattr(run.outcome, "detected_ms", None)
    marks = tuple(m for m in (("fault onset", onset, "tab:orange", "--"),
                              ("detection", detected, "tab:red", "-.")) if m[1] is not None)
    return gantt_png(run.world.kernel, window or schedule_window(run),
                     f"OSEK schedule of scenario {run.scenario.name} (seed {run.scenario.seed})", marks)


def run_report(run, wall_s: float) -> dict:
    """report.json: the outcome, speed, engine, and per task the kernel's observations."""
    k = run.world.kernel
    out = run.outcome.to_json_dict()
    out.pop("wall_s", None)  # timing varies between runs; the speed goes to stdout instead
    tasks = {}
    for name in sorted(k.tasks):
        st = k.stats(name)
        tasks[name] = {"activations": st.activations, "completions": st.completions,
                       "deadline_misses": st.deadline_misses, "overruns": st.overruns,
                       "worst_response_us": round(st.resp_max * 1e6 / k.clock_hz, 3),
                       "mean_response_us": round(st.resp_mean * 1e6 / k.clock_hz, 3),
                       "preemptions": st.preemptions, "stack_high_water": st.stack_hwm}
    mins = {}
    for rec in run.task.records:
        for h, p in rec.posteriors.items():
            mins[h] = min(mins.get(h, 1.0), p)
    det = next((r for r in run.task.records if r.t_ms == run.outcome.detected_ms), None)
    out.update(description=run.scenario.description, paper=run.scenario.paper,
               iswhm_cycles=run.task.cycles(run.world.software.cost), circuit_ops={"add": run.task.n_add,
                                                                                   "mul": run.task.n_mul},
               min_posterior=mins, evidence_at_detection=det.evidence if det else None,
               posteriors_at_detection=det.posteriors if det else None, tasks=tasks)
    return out


def run_report_json(run, wall_s: float) -> str:
    return json.dumps(run_report(run, wall_s), indent=2, sort_keys=True) + "\n"
