"""Replay of a signal trace through a spec's evidence mappings and model, once per ISWHM period.

Exactly what the rover's ISWHM task (:mod:`iswhm_dsl.nxt_sim.rover.iswhm_task`) does each run, with
the trace in place of the simulator: at every multiple of the period the rows up to that instant
are pushed into the spec's integer preprocessing (:mod:`iswhm_dsl.codegen.preprocess`, bit for bit
the generated C), each mapped variable whose signal has a sample is observed, and the circuit is
evaluated and differentiated in the target's bit-exact emulation. Same samples, same target: same
posteriors as the simulator, cycle by cycle.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from iswhm_dsl.codegen.preprocess import plan_of
from iswhm_dsl.errors import IswhmError, Span
from iswhm_dsl.model import Kind
from iswhm_dsl.nxt_sim.rover.iswhm_task import IswhmTask, RunRecord

DEFAULT_PERIOD_MS = 500.0  # the rover's TaskISWHM period
THRESHOLD = 0.5


@dataclass
class Replay:
    model: object
    trace: object
    target: str
    period_ms: float
    engine: str
    records: list[RunRecord]

    @property
    def health(self) -> list[str]:
        return [v.name for v in self.model.of_kind(Kind.HEALTH)]


def needed_signals(model) -> tuple[str, ...]:
    """The evidence signals of ``model`` (sorted); a model without any cannot be replayed (E709)."""
    signals = plan_of(model).signals
    if not signals:
        raise IswhmError.at("E709", f"model {model.name!r} has no evidence mappings: no signal would ever enter "
                            "it", Span(model.source) if model.source else None,
                            "give its SENSOR/CMD variables 'evidence:' (docs/spec-format.md)")
    return signals


def most_likely_fault(posteriors: dict[str, float], threshold: float = THRESHOLD) -> str:
    """The health node with the lowest P(ok) when it is below ``threshold`` (first in model order on
    a tie), else ``none``."""
    if not posteriors:
        return "none"
    node = min(posteriors, key=posteriors.get)
    return node if posteriors[node] < threshold else "none"


def cycle(task: IswhmTask, t_ms: float) -> RunRecord:
    """One ISWHM run on what was pushed so far: set evidence, evaluate, differentiate."""
    states = task.pre.evidence()
    observed, shown, values = {}, {}, {}
    for k, (pv, s) in enumerate(zip(task.plan.vars, states)):
        values[pv.name] = task.pre.values[k]
        if s >= 0:
            observed[pv.var] = s
            shown[pv.name] = task.model.variables[pv.var].states[s]
    post, pe, below = task.eval.run(observed)
    return RunRecord(t_ms, shown, values, post, pe, below)


def replay(model, trace, *, circuit=None, target: str = "bfp32", period_ms: float = DEFAULT_PERIOD_MS) -> Replay:
    """Run ``trace`` through ``model``: one record per multiple of ``period_ms`` from the first row's
    time to the last row's (the rows at or before each instant are pushed first)."""
    if not (period_ms > 0 and math.isfinite(period_ms)):
        raise IswhmError.at("E710", f"the ISWHM period must be a positive number of ms, found {period_ms:g}")
    task = IswhmTask(model, circuit, target=target)
    rows = trace.rows
    records: list[RunRecord] = []
    if rows:
        k = max(1, math.ceil(rows[0].t_ms / period_ms))
        i = 0
        while k * period_ms <= rows[-1].t_ms:
            t = k * period_ms
            while i < len(rows) and rows[i].t_ms <= t:
                for signal, value in rows[i].values:
                    task.pre.push(signal, value)
                i += 1
            records.append(cycle(task, t))
            k += 1
    return Replay(model, trace, target, float(period_ms), task.engine, records)
