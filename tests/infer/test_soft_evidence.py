"""Soft (virtual) evidence in CompiledModel.query and ``iswhm query -e 'VAR=[l1,...,lk]'``, checked
against pgmpy's virtual evidence."""
from __future__ import annotations

import json
import logging
import warnings

import numpy as np
import pytest

from iswhm_dsl.bundled import SPECS
from iswhm_dsl.cli import main
from iswhm_dsl.errors import IswhmError
from iswhm_dsl.infer.query import compile_model
from iswhm_dsl.loader import load

FS = SPECS / "examples" / "filesystem.yaml"
EPS = SPECS / "examples" / "eps" / "eps.yaml"


def _pgmpy(model):
    pytest.importorskip("pgmpy")
    logging.getLogger("pgmpy").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    from pgmpy.factors.discrete import TabularCPD
    from pgmpy.inference import VariableElimination
    from pgmpy.models import DiscreteBayesianNetwork

    net = DiscreteBayesianNetwork()
    net.add_nodes_from(model.names)
    net.add_edges_from((p, v.name) for v in model.variables for p in v.parents)
    for v in model.variables:
        table = model.cpt_array(v.name).reshape(-1, v.card).T
        net.add_cpds(TabularCPD(v.name, v.card, table, evidence=list(v.parents) or None,
                                evidence_card=[model[p].card for p in v.parents] or None,
                                state_names={n: list(model[n].states) for n in (v.name, *v.parents)}))
    return VariableElimination(net), TabularCPD


@pytest.mark.parametrize("spec, hard, soft", [
    (FS, {}, {"SE": [0.9, 0.1]}),
    (FS, {"SF": "he"}, {"SE": [0.3, 0.6]}),
    (EPS, {"Cmd_sun": "sun", "Sensor_load": "nominal"}, {"Sensor_vbat": [0.1, 0.7, 0.2], "Sensor_temp": [0.4, 0.6]}),
])
def test_soft_evidence_equals_pgmpy_virtual_evidence(spec, hard, soft):
    model = load(spec)
    ve, TabularCPD = _pgmpy(model)
    clamps = {v.name: v.clamp for v in model.variables if v.clamp is not None}
    result = compile_model(model).query({**hard, **soft})
    virtual = [TabularCPD(n, len(w), np.array(w, dtype=float).reshape(-1, 1) / sum(w),
                          state_names={n: list(model[n].states)}) for n, w in soft.items()]
    for var in model.variables:
        if var.name in hard or var.name in clamps:
            continue
        theirs = ve.query([var.name], evidence={**hard, **clamps}, virtual_evidence=virtual, show_progress=False)
        for s, p in zip(var.states, theirs.values):
            assert result.posteriors[var.name][s] == pytest.approx(float(p), abs=1e-9), (var.name, s)


def test_soft_evidence_of_a_one_hot_likelihood_is_hard_evidence():
    cm = compile_model(load(FS))
    hard, soft = cm.query({"SE": "er"}), cm.query({"SE": [1, 0]})
    assert soft.evidence_probability == pytest.approx(hard.evidence_probability, abs=1e-15)
    for name in ("FS", "SF"):
        for s, p in hard.posteriors[name].items():
            assert soft.posteriors[name][s] == pytest.approx(p, abs=1e-12)


def test_cli_soft_evidence(capsys):
    assert main(["query", str(FS), "-e", "SE=[0.9,0.1]", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["evidence_probability"] == pytest.approx(0.066 * 0.9 + 0.934 * 0.1)
    assert sum(doc["posteriors"]["FS"].values()) == pytest.approx(1.0)


@pytest.mark.parametrize("arg, code", [("SE=[0.9,x]", "E457"), ("SE=[0.9,0.1", "E457"), ("SE=[0.9]", "E460"),
                                       ("SE=[-1,2]", "E460"), ("SE=[0,0]", "E460"), ("SE=[nan,1]", "E460"),
                                       ("XX=[0.5,0.5]", "E450")])
def test_bad_soft_evidence_is_exit_2(capsys, arg, code):
    assert main(["query", str(FS), "-e", arg]) == 2
    assert f"error[{code}]" in capsys.readouterr().err


def test_soft_evidence_refuses_mpe_c_backend_and_clamped_variables():
    cm = compile_model(load(EPS))
    for kw in ({"mpe": True}, {"backend": "c"}):
        with pytest.raises(IswhmError) as exc:
            cm.query({"Sensor_temp": [0.5, 0.5]}, **kw)
        assert exc.value.code in ("E460", "E455")
    with pytest.raises(IswhmError) as exc:
        cm.query({"rule.charging_needs_the_array": [0.5, 0.5]})
    assert exc.value.code == "E460" and "clamped" in str(exc.value)
