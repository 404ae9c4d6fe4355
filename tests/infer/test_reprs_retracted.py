"""`retracted` means P(x | e - X) (normalised) in the API as in the CLI, the joint P(x, e - X) is
`retracted_joint`; Model, CompiledModel and results have short reprs and an HTML table for notebooks.
Oracles: brute-force enumeration of the joint (oracles.circuit_oracles) and the CLI's printed text."""
from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from oracles.circuit_oracles import brute_force, random_model
from iswhm_dsl.cli import main
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load

ROOT = Path(__file__).resolve().parents[2]
ROVER = ROOT / "specs" / "rover" / "rover.yaml"
FILESYSTEM = ROOT / "specs" / "examples" / "filesystem.yaml"


@pytest.mark.parametrize("seed", range(4))
def test_retracted_is_normalised_and_joint_is_not(seed):
    model = random_model(3000 + seed, n_vars=5, max_parents=2, zero_prob=0.0)
    cm = compile_model(model)
    rng = random.Random(seed)
    ev = {v: rng.randrange(model.variables[v].card) for v in rng.sample(range(len(model)), 2)}
    named = {model.variables[v].name: model.variables[v].states[s] for v, s in ev.items()}
    pe, _, retr = brute_force(model, ev)
    r = cm.query(named, backend="numpy")
    batch = cm.query_batch([named], backend="numpy")
    for v, var in enumerate(model.variables):
        total = float(sum(retr[v]))
        for s, state in enumerate(var.states):
            assert r.retracted_joint[var.name][state] == pytest.approx(float(retr[v][s]), abs=1e-12)
            assert r.retracted[var.name][state] == pytest.approx(float(retr[v][s]) / total, abs=1e-12)
            assert batch.result(0).retracted[var.name][state] == pytest.approx(r.retracted[var.name][state],
                                                                               abs=1e-12)
        assert np.allclose(batch.retracted_of(var.name)[0], [r.retracted[var.name][s] for s in var.states],
                           atol=1e-12)
        assert r.retracted_posterior(var.name) == r.retracted[var.name]


def test_api_retracted_is_what_the_cli_prints(capsys):
    assert main(["query", str(FILESYSTEM), "-e", "SE=er", "-e", "SF=he"]) == 0
    text = capsys.readouterr().out
    r = compile_model(load(FILESYSTEM)).query({"SE": "er", "SF": "he"})
    line = next(l for l in text.splitlines() if l.strip().startswith("SE ") and "without it" in l)
    assert abs(sum(r.retracted["SE"].values()) - 1) < 1e-12
    for state, p in r.retracted["SE"].items():
        assert f"{state}={p:.6f}" in line, (line, state, p)


def test_reprs_are_short_and_say_what_it_is():
    model = load(ROVER)
    text = repr(model)
    assert len(text) < 300 and model.name in text and f"{len(model)} variables" in text
    cm = compile_model(load(FILESYSTEM))
    assert len(repr(cm)) < 300 and "CompiledModel" in repr(cm) and f"{cm.stats()['nodes']} nodes" in repr(cm)
    r = cm.query({"SE": "er"})
    assert len(repr(r)) < 400 and "SE='er'" in repr(r) and "0.066" in repr(r)
    batch = cm.query_batch([{"SE": "er"}, {"SE": "ok"}])
    assert len(repr(batch)) < 300 and "2 cases" in repr(batch)


def test_html_reprs_are_tables_of_posteriors():
    cm = compile_model(load(FILESYSTEM))
    r = cm.query({"SE": "er"})
    html = r._repr_html_()
    assert html.startswith("<table") and html.count("<tr>") >= 1 + len(cm.model)
    for var, dist in r.posteriors.items():
        assert f"<td>{var}</td>" in html
        for state, p in dist.items():
            assert f"{state}: {p:.4f}" in html
    mhtml = cm.model._repr_html_()
    assert mhtml.startswith("<table") and all(f"<td>{v.name}</td>" in mhtml for v in cm.model.variables)
