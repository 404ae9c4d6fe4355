"""The raw ISWHM signals of a rover scenario run, as a signal trace (docs/diagnosis-tests.md).

``iswhm simulate``'s trace.csv holds the plant's physical quantities (rates, volts, g) every 10 ms
and the evidence states, not the integer signals the ISWHM task pushes into the preprocessing
(cumulative encoder degrees, accelerometer counts, the software's per-period counters), so it cannot
be replayed bit for bit. :class:`RecordingTask` is the ISWHM task noting every value it pushes: the
sensor readings at their own times, the per-run software and command signals at the time of the
newest reading of that run, which is where a replay at the same period pushes them again.
``iswhm simulate`` runs with it and writes the result as ``signals.csv`` beside ``trace.csv``;
``python -m iswhm_dsl.diagnosis.rover_signals SCENARIO OUT.csv [--target T]`` writes one run's alone.
"""
from __future__ import annotations

import sys

from iswhm_dsl.diagnosis.trace import trace_csv
from iswhm_dsl.nxt_sim.rover.iswhm_task import SAMPLE_SIGNALS, IswhmTask, sample_signals


class RecordingTask(IswhmTask):
    """The ISWHM task, recording each pushed signal value as (t_ms, signal, value)."""

    def __init__(self, *args, **kw):
        super().__init__(*args, **kw)
        self.pushed: list[tuple[float, str, int]] = []
        self._stamp = 0.0

    def _push(self, name: str, value: int) -> None:
        if name in self._sig:
            self.pushed.append((self._stamp, name, int(value)))
        super()._push(name, value)

    def preprocess(self, snapshot, t_ms: float, signals: dict) -> None:
        fresh = [r for r in snapshot.history if r.t_ms > self._last_t]
        for reading in fresh:  # the readings' own pushes, at their own times
            self._stamp = reading.t_ms
            for name, value in sample_signals(reading).items():
                self._push(name, value)
        self._last_t = fresh[-1].t_ms if fresh else self._last_t
        self._stamp = self._last_t if self._last_t >= 0 else t_ms
        super().preprocess(snapshot, t_ms, signals)  # pushes the per-run signals (no reading is new)


def signal_rows(task: RecordingTask) -> list[tuple[float, dict[str, int]]]:
    """The pushed values as trace rows, one per instant (a signal pushed twice at one instant, as
    no rover signal is, would keep its last value)."""
    rows: dict[float, dict[str, int]] = {}
    for t, name, value in task.pushed:
        rows.setdefault(t, {})[name] = value
    return sorted(rows.items())


def signals_csv(task: RecordingTask) -> str:
    """The run's signal trace: readings every 10 ms, per-run signals at each run's newest reading."""
    signals = tuple(s for s in SAMPLE_SIGNALS if s in task.pre.signal_index) + tuple(
        s for s in task.plan.signals if s not in SAMPLE_SIGNALS)
    return trace_csv(signals, signal_rows(task))


def main(argv: list[str] | None = None) -> int:
    """Run one scenario and write its signal trace (exit 2 with a located error for bad input)."""
    import argparse

    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.io import atomic_write
    from iswhm_dsl.nxt_sim.rover.scenario import load_scenario, simulate

    p = argparse.ArgumentParser(prog="python -m iswhm_dsl.diagnosis.rover_signals",
                                description="write the ISWHM signals of one rover scenario run as a signal trace")
    p.add_argument("scenario")
    p.add_argument("output")
    p.add_argument("--target", default="bfp32", choices=("bfp32", "q31", "q15", "float32"))
    args = p.parse_args(argv)
    try:
        run = simulate(load_scenario(args.scenario), target=args.target, trace=False, task_type=RecordingTask)
        atomic_write(args.output, signals_csv(run.task))
    except IswhmError as exc:
        print(exc.format(), file=sys.stderr)
        return 2
    print(f"wrote {args.output}: {len(run.task.pushed)} signal values, {len(run.task.records)} ISWHM runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
