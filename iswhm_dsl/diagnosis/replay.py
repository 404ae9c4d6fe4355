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
FLOAT = "float64"  # the host's float64 circuit: uncertified, the only target that takes soft evidence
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


def soft_inputs(model) -> tuple[dict[str, tuple[str, ...]], tuple[str, ...]]:
    """The variables a trace may give soft evidence (SENSOR/CMD without an evidence mapping: name ->
    states) and the mapped ones (whose state comes from their signal)."""
    mapped = {pv.var for pv in plan_of(model).vars}
    soft = {v.name: tuple(v.states) for i, v in enumerate(model.variables)
            if v.kind in (Kind.SENSOR, Kind.CMD) and i not in mapped}
    return soft, tuple(model.variables[i].name for i in sorted(mapped))


def refuse_soft_on_tables(trace, target: str) -> None:
    """E711: soft evidence with a certified-table target. The tables' bound analysis (docs/fixed-point.md)
    and the certificate assume every indicator is 0 or 1; a likelihood in [0, 1] is outside what they
    prove, so such a run would report posteriors under an unproven error bound."""
    if trace.soft_vars and target != FLOAT:
        raise IswhmError.at("E711", f"soft evidence on {', '.join(trace.soft_vars)} with --target {target}: the "
                            "certified tables' error bound is proven for indicator values 0 and 1 only, not for "
                            "likelihoods in [0, 1]; no certificate covers this run", trace.soft_span,
                            f"replay soft evidence with --target {FLOAT} (the uncertified float64 circuit)")


class FloatTask:
    """The replay's float64 engine: the same integer preprocessing, the float64 circuit (numpy back
    end, which takes soft evidence), no floor and no certificate."""

    engine = "float64 circuit (numpy, uncertified)"

    def __init__(self, model):
        from iswhm_dsl.codegen.preprocess import Preprocessor
        from iswhm_dsl.infer.query import compile_model

        self.model, self.plan = model, plan_of(model)
        self.pre = Preprocessor(self.plan)
        self.compiled = compile_model(model)
        self.health = [v for v in model.of_kind(Kind.HEALTH)]
        self.soft: dict[str, list[float]] = {}

    def run(self, observed: dict[int, int]) -> tuple[dict[str, float], float, bool]:
        ev = {self.model.variables[v].name: self.model.variables[v].states[s] for v, s in observed.items()}
        ev.update({k: list(v) for k, v in self.soft.items()})
        try:
            r = self.compiled.query(ev, backend="numpy")
        except IswhmError as exc:
            if exc.code != "E453":
                raise
            return {v.name: math.nan for v in self.health}, 0.0, True  # P(e) = 0
        return {v.name: float(r.posteriors[v.name][v.states[0]]) for v in self.health}, \
            float(r.evidence_probability), False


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
    post, pe, below = (task if isinstance(task, FloatTask) else task.eval).run(observed)
    return RunRecord(t_ms, shown, values, post, pe, below)


def replay(model, trace, *, circuit=None, target: str = "bfp32", period_ms: float = DEFAULT_PERIOD_MS) -> Replay:
    """Run ``trace`` through ``model``: one record per multiple of ``period_ms`` from the first row's
    time to the last row's (the rows at or before each instant are pushed first)."""
    if not (period_ms > 0 and math.isfinite(period_ms)):
        raise IswhmError.at("E710", f"the ISWHM period must be a positive number of ms, found {period_ms:g}")
    refuse_soft_on_tables(trace, target)
    task = FloatTask(model) if target == FLOAT else IswhmTask(model, circuit, target=target)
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
                for var, like in rows[i].soft:
                    task.soft[var] = list(like)
                i += 1
            records.append(cycle(task, t))
            k += 1
    return Replay(model, trace, target, float(period_ms), task.engine, records)
