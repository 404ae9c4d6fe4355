"""What ``iswhm replay`` writes: posteriors.csv, trace.png and report.json (byte-identical for the
same inputs: floats printed with repr, PNG without software metadata, JSON keys sorted)."""
from __future__ import annotations

import io
import json
from pathlib import Path

from iswhm_dsl.diagnosis.replay import THRESHOLD, most_likely_fault


def posteriors_csv(rep) -> str:
    """Per cycle: time, each mapped variable's evidence state (empty while unobserved), P(e), every
    health posterior P(ok), the below-floor flag and the most likely fault."""
    ev = _evidence_names(rep)
    head = ["cycle", "t_ms"] + [f"ev:{n}" for n in ev] + ["p_e"] + [f"p:{h}" for h in rep.health] + [
        "below_floor", "most_likely_fault"]
    lines = [",".join(head)]
    for k, r in enumerate(rep.records):
        row = [str(k), f"{r.t_ms:g}"] + [r.evidence.get(n, "") for n in ev] + [repr(r.p_evidence)]
        row += [repr(r.posteriors[h]) for h in rep.health] + [str(int(r.below_floor)),
                                                              most_likely_fault(r.posteriors)]
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


def _evidence_names(rep) -> list[str]:
    from iswhm_dsl.codegen.preprocess import plan_of

    return [pv.name for pv in plan_of(rep.model).vars]


def trace_png(rep) -> bytes:
    """One panel per signal (its samples) and one of every health posterior, each curve labelled."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    signals = rep.trace.signals
    fig, ax = plt.subplots(len(signals) + 1, 1, figsize=(9, 1.1 * len(signals) + 3.5), sharex=True,
                           gridspec_kw={"height_ratios": [1] * len(signals) + [3]})
    for a, s in zip(ax, signals):
        ts, xs = rep.trace.series(s)
        a.step(ts, xs, where="post", lw=0.8, label=s)
        a.set_ylabel(s, rotation=0, ha="right", fontsize=7)
        a.tick_params(labelsize=6)
    t = [r.t_ms for r in rep.records]
    for h in rep.health:
        ax[-1].plot(t, [r.posteriors[h] for r in rep.records], lw=1, marker=".", ms=3, label=h)
    ax[-1].axhline(THRESHOLD, color="grey", lw=0.6, ls="--")
    ax[-1].set_ylim(-0.02, 1.02)
    ax[-1].set_ylabel("P(health = ok)")
    ax[-1].set_xlabel("t [ms]")
    ax[-1].legend(loc="lower left", fontsize=6, ncol=3)
    fig.suptitle(f"{rep.model.name}: replay of {Path(rep.trace.path).name} ({rep.target}, {rep.period_ms:g} ms period)",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def report(rep) -> dict:
    """The replay's summary: inputs, engine, and per health node its lowest posterior and the first
    cycle time it fell below the threshold."""
    lowest, first_below = {}, {}
    for r in rep.records:
        for h, p in r.posteriors.items():
            lowest[h] = min(lowest.get(h, 1.0), p)
            if p < THRESHOLD and h not in first_below:
                first_below[h] = r.t_ms
    return {"model": rep.model.name, "trace": rep.trace.path, "target": rep.target, "engine": rep.engine,
            "period_ms": rep.period_ms, "cycles": len(rep.records), "rows": len(rep.trace.rows),
            "signals": list(rep.trace.signals), "threshold": THRESHOLD, "min_posterior": lowest,
            "first_below_threshold_ms": first_below,
            "below_floor_cycles": sum(r.below_floor for r in rep.records),
            "diagnosed": [h for h in rep.health if h in first_below]}


def report_json(rep) -> str:
    return json.dumps(report(rep), indent=2, sort_keys=True) + "\n"
