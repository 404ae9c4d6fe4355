"""iswhm model-campaign: fault campaigns on the model itself, for any spec."""
from __future__ import annotations

import json

import numpy as np

from iswhm_dsl.bundled import ROVER_SPEC, SPECS
from iswhm_dsl.cli import main
from iswhm_dsl.diagnosis.model_campaign import Sampler, hypotheses, run_samples, score
from iswhm_dsl.loader import load

EPS = SPECS / "examples" / "eps" / "eps.yaml"

TWINS = """model: twins
variables:
  H1: {kind: HEALTH, states: [ok, bad], prior: [0.7, 0.3]}
  H2: {kind: HEALTH, states: [ok, bad], prior: [0.7, 0.3]}
  H3: {kind: HEALTH, states: [ok, bad], prior: [0.9, 0.1]}
  Both:
    kind: STATUS
    states: [fine, off]
    parents: [H1, H2]
    cpt: {"ok, ok": [0.99, 0.01], default: [0.05, 0.95]}
  S: {kind: SENSOR, states: [fine, off], parents: [Both], cpt: {fine: [0.98, 0.02], off: [0.02, 0.98]}}
  T: {kind: SENSOR, states: [fine, off], parents: [H3], cpt: {ok: [0.98, 0.02], bad: [0.02, 0.98]}}
"""


def _report(capsys, *argv) -> dict:
    assert main(["model-campaign", *map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_eps_campaign_is_the_same_whatever_the_jobs(capsys, tmp_path):
    one = _report(capsys, EPS, "--sample", 300, "--seed", 5)
    two = _report(capsys, EPS, "--sample", 300, "--seed", 5, "--jobs", 2, "-o", tmp_path / "r.json")
    assert one == two == json.loads((tmp_path / "r.json").read_text())
    assert one != _report(capsys, EPS, "--sample", 300, "--seed", 6)
    assert one["samples"] == 300 and sum(sum(r.values()) for r in one["confusion"].values()) == 300
    for node, d in one["per_node"].items():
        assert d["faulted"] + d["healthy"] == 300
        assert d["false_alarm_rate"] < 0.02, node
    assert one["per_node"]["adcs.health"]["detection_rate"] > 0.6
    nominal = one["confusion"]["nominal"]
    assert nominal["none"] > 0.8 * sum(nominal.values())


def test_double_faults_inject_pairs(capsys):
    r = _report(capsys, EPS, "--sample", 200, "--seed", 1, "--faults", "double")
    assert any("+" in row for row in r["confusion"])
    model = load(EPS)
    assert len(hypotheses(model, "double")) == 1 + 7 + 21


def test_rover_campaign_runs_and_labels_multi_state_faults(capsys):
    r = _report(capsys, ROVER_SPEC, "--sample", 150, "--seed", 2)
    labels = {h.label for h in hypotheses(load(ROVER_SPEC), "single")}
    assert {"Health_touch=fault_open", "Health_touch=fault_closed", "R_motor.health=bad"} <= labels
    assert set(r["confusion"]) <= labels
    assert r["samples"] == 150 and len(r["per_node"]) == 12


def test_identical_faults_form_an_ambiguity_group(tmp_path, capsys):
    (tmp_path / "twins.yaml").write_text(TWINS)
    r = _report(capsys, tmp_path / "twins.yaml", "--sample", 400, "--seed", 0)
    assert r["ambiguity_groups"] == [["H1", "H2"]]
    assert r["per_node"]["H3"]["isolation_rate"] > 0.9
    assert main(["model-campaign", str(tmp_path / "twins.yaml"), "--sample", "50"]) == 0
    out = capsys.readouterr().out
    assert "ambiguity groups:" in out and "health node" in out


def test_forward_sampling_matches_the_network(tmp_path):
    """Under H1 = bad the sensor reads off with P = 0.95 * 0.98 + 0.05 * 0.02 = 0.932."""
    (tmp_path / "twins.yaml").write_text(TWINS)
    model = load(tmp_path / "twins.yaml")
    sampler = Sampler(model)
    hyp = next(h for h in hypotheses(model, "single") if h.label == "H1")
    rng = np.random.default_rng(0)
    s = model.index("S")
    off = np.mean([sampler.sample(rng, hyp)[0][s] == 1 for _ in range(4000)])
    assert abs(off - 0.932) < 5 * np.sqrt(0.932 * 0.068 / 4000)


def test_bad_input_is_exit_2(tmp_path, capsys):
    assert main(["model-campaign", str(EPS), "--sample", "0"]) == 2
    assert "error[E740]" in capsys.readouterr().err
    (tmp_path / "none.yaml").write_text("model: none\nvariables:\n  S: {kind: SENSOR, states: [a, b], "
                                        "prior: [0.5, 0.5]}\n")
    assert main(["model-campaign", str(tmp_path / "none.yaml"), "--sample", "5"]) == 2
    assert "error[E742]" in capsys.readouterr().err
    assert run_samples(str(EPS), 3, 0, "single") == run_samples(str(EPS), 3, 0, "single")
    assert score(load(EPS), "single", [])["samples"] == 0
