"""Campaigns on real Dask clusters: a LocalCluster, and a `dask scheduler` + `dask worker`
subprocess pair on loopback; results bit for bit those of a run in this process, also
when a worker process is killed mid-campaign."""

import json
import os
import signal
from pathlib import Path

import pytest
from distributed import Client

from autopilot.campaign import results
from autopilot.campaign.run import WARMUP_PLUGIN, run_campaign
from autopilot.campaign.spec import load_campaign
from autopilot.engine.batches import map_batches
from autopilot.engine.cluster import dask_client
from tests.support.dask_cluster import ROOT, WAIT_S, free_port, scheduler_and_worker

CAMPAIGN = ROOT / "tests" / "data" / "campaign_small.yaml"
TASK_S = 0.1  # many small batches: a killed worker surely holds one


def _rows(out: Path) -> list[dict]:
    """The saved rows but ``wall_s``, each value as its repr: floats exactly (a NaN
    equals a NaN, -0.0 differs from 0.0)."""
    return [{k: repr(v) for k, v in r.items() if k != "wall_s"}
            for r in results.read_flights(out / "flights.parquet")]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The campaign flown in this process, one batch after the other."""
    out = tmp_path_factory.mktemp("reference")
    run_campaign(load_campaign(CAMPAIGN), out, task_s=TASK_S, plots=False)
    return _rows(out)


def _square(x: int) -> int:
    return x * x


def test_map_batches_in_order_with_and_without_a_client():
    seen = []
    assert map_batches(_square, [3, 1, 2], on_done=lambda i, r: seen.append((i, r))) == [9, 1, 4]
    assert seen == [(0, 9), (1, 1), (2, 4)]


def test_local_cluster_matches_a_single_process_run(tmp_path, reference):
    campaign = load_campaign(CAMPAIGN)
    with dask_client(None, 2) as client:
        workers = client.scheduler_info()["workers"]
        assert len(workers) == 2 and all(w["nthreads"] == 1 for w in workers.values())
        env = client.run(lambda: os.environ.get("NUMBA_NUM_THREADS"))
        assert set(env.values()) == {"1"}
        assert map_batches(_square, list(range(7)), client=client) == [i * i for i in range(7)]
        seen = []
        res = run_campaign(campaign, tmp_path, client=client, task_s=TASK_S,
                           progress=lambda d, n: seen.append((d, n)))
    assert _rows(tmp_path) == reference
    assert len(res.compile_s) == 2 and all(s > 0 for s in res.compile_s.values())
    assert seen[-1] == (len(reference), len(reference))
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert (tmp_path / "rms_vs_wind_paper.png").stat().st_size > 0
    assert (tmp_path / "success_vs_wind_full.png").stat().st_size > 0


@pytest.fixture
def remote_cluster(tmp_path):
    """A `dask scheduler` and a `dask worker --nworkers 2 --nthreads 1` on 127.0.0.1."""
    with scheduler_and_worker(tmp_path, nworkers=2) as address:
        yield address


def test_remote_cluster_survives_a_killed_worker(tmp_path, reference, remote_cluster):
    campaign = load_campaign(CAMPAIGN)
    killed = []

    def kill_a_busy_worker(done: int, total: int) -> None:
        if killed or done == 0:
            return
        busy = [w for w, keys in client.processing().items() if keys]
        if not busy:
            return
        pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    with dask_client(remote_cluster, 2, timeout_s=WAIT_S) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        settings = client.run(lambda: ("MALLOC_TRIM_THRESHOLD_" in os.environ,
                                       os.environ.get("NUMBA_NUM_THREADS")))
        assert set(settings.values()) == {(False, "1")}  # the shipped worker config
        res = run_campaign(campaign, tmp_path, client=client, task_s=TASK_S, plots=False,
                           progress=kill_a_busy_worker)
        assert killed, "no worker was busy when batches came back"
        assert res.batches > 4
        # The nanny restarted the killed process; it compiled again through the plugin.
        client.wait_for_workers(2, timeout=WAIT_S)
        assert all(s is not None for s in client.run(
            lambda dask_worker: dask_worker.plugins[WARMUP_PLUGIN].seconds).values())
    assert _rows(tmp_path) == reference


def test_unreachable_scheduler_is_a_clear_error():
    from autopilot.engine.cluster import ClusterError

    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler"):
        with dask_client(f"tcp://127.0.0.1:{free_port()}", timeout_s=2):
            pass


def test_client_type_is_distributed():
    assert Client.__module__.startswith("distributed")


def test_cli_runs_on_a_local_cluster_and_resumes(tmp_path, capsys, reference):
    from autopilot.cli import main as autopilot_main

    out = tmp_path / "out"
    args = ["campaign", str(CAMPAIGN), "--workers", "1", "--out", str(out), "--json"]
    assert autopilot_main(args) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["flights"] == first["flown"] == len(reference)
    assert first["summary"]["flights"] == len(reference)
    assert len(first["compile_s"]) == 1
    assert {Path(p).name for p in first["files"]} >= {"flights.parquet", "summary.md",
                                                     "summary.json"}
    assert json.loads((out / "summary.json").read_text()) == first["summary"]
    assert autopilot_main([*args, "--resume"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["flown"] == 0 and again["batches_resumed"] == again["batches"]
    assert _rows(out) == reference  # other batches (default size), the same flights
