"""The tuner on Dask: a short two-stage tune (ceilings and the robustness term on) gives
bit for bit the gains, costs and cost histories of a single-process run with the same
seed, on a 2-worker LocalCluster and on a `dask scheduler` + `dask worker --nworkers 1
--nthreads 1` pair on loopback, also when the worker is killed mid-stage."""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from autopilot.cli import tune as tune_cli
from autopilot.control.gains import Gains, gains_to_yaml, load_gains_file
from autopilot.engine.cluster import dask_client
from autopilot.tuning.executor import WARMUP_PLUGIN
from autopilot.tuning.pso import PsoProgress, PsoSettings
from autopilot.tuning.tune import TuneResult, TuneSettings, tune
from tests.support.dask_cluster import ROOT, WAIT_S, free_port, scheduler_and_worker

SHORT = TuneSettings("pid", pso=PsoSettings(swarm_size=7, max_iterations=4), seed=11)
"""Both stages, robustness on the full plant, ceilings on; 7 particles split unevenly."""

pytestmark = pytest.mark.timeout(900)  # a fresh numba cache compiles in every worker


def _outcome(result: TuneResult) -> dict:
    """What must not depend on where the swarm was evaluated (all but times)."""
    return {"values": result.gains.values,
            "stages": [(s.stage, s.cost_before, s.cost_after, s.iterations, s.evaluations,
                        s.stop_reason, s.periods_flown, s.history.tobytes())
                       for s in result.stages]}


def write_reference(path: str) -> None:
    """Run the short tune in this process (no Dask) and pickle what it found to ``path``:
    the outcome, the compile_s keys and the share the ceilings cut short per stage."""
    result = tune(SHORT, date="test")
    doc = {"outcome": _outcome(result), "compile_s": sorted(result.compile_s),
           "pruned": [s.pruned_fraction for s in result.stages]}
    Path(path).write_bytes(pickle.dumps(doc))


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> dict:
    """The short tune, single-process, in a fresh process that loads the kernels from
    numba's cache, as every worker does: a first subprocess compiles them (when the
    cache is stale or empty) and the reference runs in a second one.

    Why: a process that compiles the fast-math kernels itself and one that loads them
    from the cache run different machine code (here the full plant's ITAE differs in the
    last bits: 14.470973480136994 against ...987 for the PID hand gains' inner stage),
    so "the same build" means "loaded from the same cache".  This process never runs a
    kernel: the Dask path evaluates everything, the starting cost included, on the
    workers.
    """
    path = tmp_path_factory.mktemp("reference") / "reference.pickle"
    code = f"from tests.test_tune_dask import write_reference; write_reference({str(path)!r})"
    for _ in ("compile", "reference"):
        subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=WAIT_S * 5)
    return pickle.loads(path.read_bytes())


def test_the_reference_ran_in_process_and_pruned(reference):
    assert reference["compile_s"] == ["local"]
    assert all(0.0 < f < 1.0 for f in reference["pruned"])  # the ceilings cut work short


def test_local_cluster_matches_a_single_process_run(reference):
    settings = replace(SHORT, workers=2)
    result = tune(settings, date="test")
    assert _outcome(result) == reference["outcome"]
    assert len(result.compile_s) == 2 and "local" not in result.compile_s
    assert result.gains.tuning["workers"] == 2


@pytest.fixture
def remote(tmp_path):
    """A `dask scheduler` and one `dask worker --nworkers 1 --nthreads 1` on 127.0.0.1."""
    with scheduler_and_worker(tmp_path, nworkers=1) as address:
        yield address


def test_remote_cluster_matches_and_survives_a_killed_worker(reference, remote, tmp_path,
                                                             capsys):
    settings = replace(SHORT, scheduler=remote)
    killed: list[int] = []
    with dask_client(remote, 1, timeout_s=WAIT_S) as client:
        result = tune(settings, date="test", client=client)
        assert _outcome(result) == reference["outcome"]
        assert list(result.compile_s) == list(client.scheduler_info()["workers"])

        def kill_the_worker(stage: str, p: PsoProgress, rate: float) -> None:
            if not killed and stage == "inner" and p.iteration == 2:
                (pid,) = client.run(os.getpid).values()
                os.kill(pid, signal.SIGKILL)  # its nanny starts a new one
                killed.append(pid)

        again = tune(settings, progress=kill_the_worker, date="test", client=client)
        assert killed and _outcome(again) == reference["outcome"]
        client.wait_for_workers(1, timeout=WAIT_S)
        assert list(client.run(os.getpid).values()) != killed  # a new process ...
        warmed = client.run(lambda dask_worker: dask_worker.plugins[WARMUP_PLUGIN].seconds)
        assert all(s is not None for s in warmed.values())  # ... that compiled again
    out = tmp_path / "tuned.yaml"
    args = ["--controller", "pid", "--swarm", "7", "--iterations", "4", "--seed", "11",
            "--scheduler", remote, "--out", str(out), "--json", "--quiet"]
    assert tune_cli.main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert len(doc["compile_s"]) == 1
    tuned = Gains("pid", reference["outcome"]["values"])
    (tmp_path / "ref.yaml").write_text(gains_to_yaml(tuned))
    written, want = (load_gains_file(p)["pid"].values for p in (out, tmp_path / "ref.yaml"))
    assert written == want  # both to the gains file's 6 digits
    costs = [st[2] for st in reference["outcome"]["stages"]]
    assert list(doc["cost_after"].values()) == [float(f"{c:.6g}") for c in costs]


def test_unreachable_scheduler_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("autopilot.engine.cluster.CONNECT_TIMEOUT_S", 2.0)
    args = ["--controller", "pid", "--scheduler", f"tcp://127.0.0.1:{free_port()}",
            "--out", str(tmp_path / "x.yaml"), "--quiet"]
    assert tune_cli.main(args) == 2
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists()
