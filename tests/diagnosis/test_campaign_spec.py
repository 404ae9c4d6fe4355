"""``iswhm campaign SPEC --sample N --seed S [--faults] [--jobs J] [--dask ADDR]``: the model-based
campaign under the name the issue asks for; ``model-campaign`` stays as its alias.

Oracles: the serial in-process run (``run_samples`` with one job) for --jobs and --dask, and a
hand-computed count of hypotheses drawn for the sample count."""
from __future__ import annotations

import json

import pytest

from iswhm_dsl.bundled import SPECS
from iswhm_dsl.cli import main
from iswhm_dsl.diagnosis.model_campaign import run_samples, score
from iswhm_dsl.loader import load

EPS = str(SPECS / "examples" / "eps" / "eps.yaml")


def _json(capsys, *argv) -> dict:
    assert main([*map(str, argv), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _oracle(n: int, seed: int, faults: str = "single") -> dict:
    report = score(load(EPS), faults, run_samples(EPS, n, seed, faults, 1))
    report["seed"] = seed
    return json.loads(json.dumps(report, sort_keys=True))


def test_campaign_with_a_spec_is_the_model_campaign(capsys):
    a = _json(capsys, "campaign", EPS, "--sample", 300, "--seed", 4)
    assert a == _oracle(300, 4) and a["samples"] == 300
    assert a == _json(capsys, "model-campaign", EPS, "--sample", 300, "--seed", 4)  # the alias
    assert a == _json(capsys, "campaign", EPS, "--sample", 300, "--seed", 4, "--jobs", 2)
    d = _json(capsys, "campaign", EPS, "--sample", 120, "--seed", 9, "--faults", "double")
    assert any("+" in row for row in d["confusion"]) and d == _oracle(120, 9, "double")


def test_campaign_text_output(capsys):
    assert main(["campaign", EPS, "--sample", "50", "--seed", "1"]) == 0
    out = capsys.readouterr().out
    assert "health node" in out and "ambiguity groups:" in out and "50 samples" in out


@pytest.mark.parametrize("argv, code, needle", [
    ([EPS, "--sample", "10", "--runs", "3"], "E744", "--runs"),
    ([EPS, "--sample", "10", "--mix", "all"], "E744", "--mix"),
    ([EPS], "E744", "--sample"),
    (["--runs", "3", "--sample", "10"], "E744", "--sample"),
    (["--runs", "3", "--faults", "double"], "E744", "--faults"),
    ([], "E744", "--runs"),
    ([EPS, "--sample", "0"], "E740", "--sample"),
])
def test_mixed_or_missing_options_are_located_errors(capsys, argv, code, needle):
    assert main(["campaign", *argv]) == 2
    err = capsys.readouterr().err
    assert f"error[{code}]" in err and needle in err and "Traceback" not in err


def test_campaign_on_dask_equals_local(capsys):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed")
    local = _oracle(600, 3)  # 3 chunks of CHUNK samples: several tasks on the cluster
    with distributed.LocalCluster(n_workers=2, processes=False, dashboard_address=None) as cluster:
        remote = _json(capsys, "campaign", EPS, "--sample", 600, "--seed", 3, "--dask", cluster.scheduler_address)
        with distributed.Client(cluster) as client:
            from iswhm_dsl.diagnosis.model_campaign import run_samples as rs

            assert rs(EPS, 600, 3, "single", dask=client) == run_samples(EPS, 600, 3, "single", 1)
            assert client.status == "running"  # a Client passed in is used and left open
    assert remote == local


def test_dask_unreachable_is_e671(capsys):
    pytest.importorskip("distributed", reason="dask.distributed is not installed")
    from iswhm_dsl.diagnosis.model_campaign import run_samples as rs
    from iswhm_dsl.errors import IswhmError

    with pytest.raises(IswhmError) as exc:
        rs(EPS, 10, 0, "single", dask="tcp://127.0.0.1:9", dask_timeout_s=1.0)
    assert exc.value.code == "E671"
