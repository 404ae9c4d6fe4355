"""A campaign on a Dask LocalCluster (loopback only) gives the same report as the local run.

The oracle is the serial in-process run of the same seed. Skipped when dask.distributed (the
optional ``iswhm[dask]`` extra) is not installed.
"""
from __future__ import annotations

import json

import pytest

distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed (pip install 'iswhm[dask]')")

from iswhm_dsl.errors import IswhmError  # noqa: E402
from iswhm_dsl.nxt_sim.campaign.runner import plan_campaign, run_campaign  # noqa: E402


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1",
                                  dashboard_address=None) as c:
        yield c


def test_dask_report_equals_local_report(cluster):
    plan = plan_campaign(seed=77)
    local = run_campaign(plan, runs=4, jobs=1, per_run=True)
    remote = run_campaign(plan, runs=4, dask=cluster.scheduler_address, per_run=True)
    assert remote.failures == [] and remote.executor.startswith("dask")
    assert json.dumps(remote.report) == json.dumps(local.report)


def test_dask_client_is_used_and_left_open(cluster):
    plan = plan_campaign(seed=78)
    with distributed.Client(cluster) as client:
        a = run_campaign(plan, runs=2, dask=client)
        b = run_campaign(plan, runs=2, dask=client)  # the client still works
        assert client.status == "running"
    assert json.dumps(a.report) == json.dumps(b.report) == json.dumps(run_campaign(plan, runs=2, jobs=1).report)


def test_unreachable_scheduler_is_E671():
    with pytest.raises(IswhmError) as e:
        run_campaign(plan_campaign(seed=1), runs=1, dask="tcp://127.0.0.1:1", dask_timeout_s=1.0)
    assert e.value.code == "E671"
