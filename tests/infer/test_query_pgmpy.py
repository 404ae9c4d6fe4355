"""Posteriors, P(e) and batch results against pgmpy's VariableElimination on the networks pgmpy ships.

For each network: 50 seeded evidence sets (half observe a random subset of a forward-sampled joint
state, so P(e) > 0; half observe uniformly random states, skipped when P(e) = 0). Every unobserved
variable's posterior is compared with pgmpy (max abs difference <= 1e-9), P(e) is compared through
the chain rule P(e) = prod_i P(e_i | e_1..e_{i-1}) on the first sets, and the batch evaluation of
all sets must equal the single-case queries.
"""
from __future__ import annotations

import logging
import random
import warnings

import numpy as np
import pytest

from oracles.networks import pgmpy_network

NETWORKS = ["asia", "cancer", "earthquake", "survey", "sachs", "alarm", "child", "insurance"]
N_SETS = 50
CHAIN_SETS = 8
TOL = 1e-9


def _pgmpy(name):
    pytest.importorskip("pgmpy")
    logging.getLogger("pgmpy").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    from pgmpy.inference import VariableElimination
    from pgmpy.utils import get_example_model

    net = get_example_model(name)
    for cpd in net.get_cpds():          # some files' rows sum to 1 +- 1e-7; our loader renormalises
        cpd.normalize(inplace=True)     # them exactly (W211), so the oracle must use the same model
    return net, VariableElimination(net)


def _forward_sample(model, rng):
    states = {}
    for name in model.topological_order():
        var = model[name]
        row = 0
        for p in var.parents:
            row = row * model[p].card + model[p].state_index(states[p])
        weights = [float(x) for x in var.cpt[row]]
        states[name] = rng.choices(var.states, weights)[0]
    return states


def evidence_sets(model, seed):
    rng = random.Random(seed)
    out = []
    for k in range(N_SETS):
        size = rng.randint(1, min(6, len(model) - 1))
        chosen = rng.sample(model.names, size)
        if k % 2 == 0:
            full = _forward_sample(model, rng)
            out.append({v: full[v] for v in chosen})
        else:
            out.append({v: rng.choice(model[v].states) for v in chosen})
    return out


@pytest.mark.parametrize("name", NETWORKS)
def test_posteriors_match_pgmpy(name):
    from iswhm_dsl.infer.query import compile_model
    from iswhm_dsl.errors import IswhmError
    from iswhm_dsl.loader import load

    model = load(pgmpy_network(name))
    net, infer = _pgmpy(name)
    cm = compile_model(model)
    sets = evidence_sets(model, seed=NETWORKS.index(name))
    compared = 0
    batch = cm.query_batch(sets)
    for k, ev in enumerate(sets):
        try:
            r = cm.query(ev, backend="numpy")
        except IswhmError as exc:
            assert exc.code == "E453"
            assert batch.evidence_probability[k] == 0.0
            continue
        free = [v for v in model.names if v not in ev]
        worst = 0.0
        for v in free:               # one variable per query: pgmpy's joint=False builds the joint
            f = infer.query([v], evidence=ev, show_progress=False)
            names = f.state_names[v]
            for s, p in zip(names, f.values):
                worst = max(worst, abs(r.posteriors[v][s] - float(p)))
        assert worst <= TOL, f"{name} evidence {ev}: max difference {worst:.3g}"
        for v, s in ev.items():
            assert r.posteriors[v][s] == 1.0
        if compared < CHAIN_SETS:
            pe, seen = 1.0, {}
            for v, s in ev.items():
                f = infer.query([v], evidence=dict(seen), show_progress=False)
                pe *= float(f.values[f.state_names[v].index(s)])
                seen[v] = s
            assert abs(r.evidence_probability - pe) <= TOL * max(1.0, pe)
        # batch == single (C when available, else NumPy)
        assert abs(batch.evidence_probability[k] - r.evidence_probability) <= 1e-12
        single = np.concatenate([[r.posteriors[v][s] for s in model[v].states] for v in model.names])
        assert np.allclose(batch.posterior[k], single, rtol=0, atol=1e-12)
        compared += 1
    assert compared >= N_SETS // 2          # most sets are possible; the comparisons really ran
