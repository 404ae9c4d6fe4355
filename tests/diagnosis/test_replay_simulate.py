"""``iswhm simulate`` writes ``signals.csv``; ``iswhm replay SPEC OUTDIR/signals.csv --target T`` gives the
simulator's posteriors cycle by cycle, bit for bit (issue 13).

The oracle is an independent simulator run in Python with the plain ISWHM task (no recording): its
records' P(e), posteriors, below-floor flags and evidence states, against the replay command's
``posteriors.csv``, where every float is printed with ``repr`` (round-trips exactly)."""
from __future__ import annotations

import csv

import pytest

from iswhm_dsl.bundled import SCENARIOS
from iswhm_dsl.cli import main
from iswhm_dsl.nxt_sim.rover.scenario import load_scenario, simulate

CASES = [(sc, t) for sc in ("spurious_touch", "right_motor_blocked") for t in ("q31", "bfp32")]


@pytest.fixture(scope="module", params=CASES, ids=[f"{s}-{t}" for s, t in CASES])
def sim_and_replay(request, tmp_path_factory):
    name, target = request.param
    base = tmp_path_factory.mktemp(f"{name}-{target}")
    path = SCENARIOS / f"{name}.yaml"
    main(["simulate", str(path), "-o", str(base / "sim"), "--target", target])
    scenario = load_scenario(path)
    assert main(["replay", str(scenario.spec), str(base / "sim" / "signals.csv"), "--target", target,
                 "-o", str(base / "replay")]) == 0
    oracle = simulate(scenario, target=target, trace=False)
    rows = list(csv.DictReader((base / "replay" / "posteriors.csv").open()))
    return oracle, rows, base


def test_replay_of_simulate_signals_is_bit_for_bit(sim_and_replay):
    oracle, rows, _ = sim_and_replay
    records = oracle.task.records
    assert len(rows) == len(records) > 15
    for rec, row in zip(records, rows):
        assert abs(float(row["t_ms"]) - rec.t_ms) < 10  # the cycle at the same period boundary
        assert float(row["p_e"]) == rec.p_evidence
        for h, p in rec.posteriors.items():
            assert float(row[f"p:{h}"]) == p, (row["cycle"], h)
        assert row["below_floor"] == str(int(rec.below_floor))
        shown = {k[3:]: v for k, v in row.items() if k.startswith("ev:") and v}
        assert shown == rec.evidence
    # the run diagnoses something, so the comparison covers posteriors that move
    assert min(min(r.posteriors.values()) for r in records) < 0.5


def test_signals_csv_is_a_replayable_integer_trace(sim_and_replay):
    oracle, _, base = sim_and_replay
    lines = (base / "sim" / "signals.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[0] == "t_ms" and set(head[1:]) == set(oracle.task.plan.signals)
    cells = [c for line in lines[1:] for c in line.split(",")[1:] if c]
    assert cells and all(c.lstrip("-").isdigit() for c in cells)  # raw integers, not physical values


def test_simulate_other_outputs_unchanged_by_recording(sim_and_replay):
    """trace.csv and report.json are what the plain ISWHM task gives (the recording changes nothing)."""
    from iswhm_dsl.nxt_sim.rover import outputs

    oracle, _, base = sim_and_replay
    if oracle.task.target != "q31" or oracle.scenario.name != "spurious_touch":
        pytest.skip("one case is enough for the byte comparison")
    full = simulate(oracle.scenario, target="q31")
    assert (base / "sim" / "trace.csv").read_text() == outputs.trace_csv(full)
    assert (base / "sim" / "trace.png").read_bytes() == outputs.trace_png(full)
    assert (base / "sim" / "report.json").read_text() == outputs.run_report_json(full, 0.0)
