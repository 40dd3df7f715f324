"""Tests for the swarm-evaluation plumbing (autopilot/tuning/executor.py): batches in this
process, and the same batches on a real Dask LocalCluster."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from functools import partial

import numpy as np
import pytest

from autopilot.tuning.executor import (
    WARMUP_PLUGIN,
    compile_kernels,
    make_batch_cost,
    swarm_client,
)
from autopilot.tuning.pso import Bounds, PsoSettings, minimise
from tests.support.dask_cluster import ROOT, WAIT_S


def shifted_sphere(x: np.ndarray, shift: float = 0.0) -> np.ndarray:
    """Top-level (picklable) chunk cost."""
    return np.sum((x - shift) ** 2, axis=1)


def chunk_pid(x: np.ndarray) -> np.ndarray:
    """Cost = id of the process that evaluated the row."""
    return np.full(len(x), float(os.getpid()))


def bad_shape(x: np.ndarray) -> np.ndarray:
    return np.zeros(len(x) + 1)


def capped_sphere(x: np.ndarray, ceiling: np.ndarray | None = None):
    """Chunk cost with ceilings: returns (costs, periods) where periods counts rows
    whose cost stayed at or below the ceiling, and caps the others at ceiling + 1."""
    cost = np.sum(x**2, axis=1)
    if ceiling is None:
        return cost, len(x)
    over = cost > ceiling
    return np.where(over, ceiling + 1.0, cost), int(np.sum(~over))


def record_warm_up() -> None:
    """A warm-up that leaves a mark in the process that ran it."""
    os.environ["AUTOPILOT_TEST_WARMED"] = str(os.getpid())


@pytest.fixture(scope="module")
def client():
    """The tuner's LocalCluster: 2 processes, one thread each."""
    with swarm_client(2, timeout_s=WAIT_S) as c:
        yield c


def test_local_cluster_is_two_one_thread_processes(client) -> None:
    workers = client.scheduler_info()["workers"]
    assert len(workers) == 2 and all(w["nthreads"] == 1 for w in workers.values())
    env = client.run(lambda: os.environ.get("NUMBA_NUM_THREADS"))
    assert set(env.values()) == {"1"}
    assert make_batch_cost(shifted_sphere, client).n_chunks == 2  # one per worker thread
    assert make_batch_cost(shifted_sphere).n_chunks == 1


def test_dask_matches_in_process_and_keeps_order(client) -> None:
    x = np.random.default_rng(0).normal(size=(30, 5))
    cost = partial(shifted_sphere, shift=0.5)
    expected = np.sum((x - 0.5) ** 2, axis=1)
    with make_batch_cost(cost, client, n_chunks=4) as batch:
        parallel = batch(x)
    serial = make_batch_cost(cost, None, n_chunks=4)(x)
    np.testing.assert_array_equal(parallel, expected)
    np.testing.assert_array_equal(serial, expected)


def test_batches_run_in_worker_processes(client) -> None:
    with make_batch_cost(chunk_pid, client, n_chunks=2) as batch:
        pids = batch(np.zeros((10, 3)))
    assert pids.shape == (10,)
    workers = set(client.run(os.getpid).values())
    assert set(pids.astype(int)) <= workers and os.getpid() not in workers
    in_process = make_batch_cost(chunk_pid, None, n_chunks=2)(np.zeros((4, 3)))
    assert set(in_process.astype(int)) == {os.getpid()}


def test_the_cost_function_is_sent_once_and_released(client) -> None:
    x = np.ones((6, 2))
    with make_batch_cost(shifted_sphere, client) as batch:
        batch(x)
        key = batch._remote.key
        batch(x)
        assert batch._remote.key == key  # the same copy, every iteration
        assert key in client.who_has()
    assert batch._remote is None
    deadline = time.monotonic() + WAIT_S
    while key in client.who_has():  # the scheduler forgets it once released
        assert time.monotonic() < deadline, "the cost function was kept"
        time.sleep(0.05)


def test_more_chunks_than_particles(client) -> None:
    x = np.arange(6.0).reshape(3, 2)
    for engine in (client, None):
        with make_batch_cost(shifted_sphere, engine, n_chunks=8) as batch:
            np.testing.assert_array_equal(batch(x), np.sum(x**2, axis=1))


@pytest.mark.parametrize("ceilings", [False, True])
def test_pso_on_dask_is_identical_to_serial(client, ceilings) -> None:
    bounds = Bounds(np.full(3, -2.0), np.full(3, 2.0))
    settings = PsoSettings(swarm_size=12, max_iterations=15)
    with make_batch_cost(capped_sphere, client, 3) as batch:
        a = minimise(batch, bounds, settings, np.random.default_rng(5), ceilings=ceilings)
    serial = make_batch_cost(capped_sphere)
    b = minimise(serial, bounds, settings, np.random.default_rng(5), ceilings=ceilings)
    np.testing.assert_array_equal(a.history_best_cost, b.history_best_cost)
    np.testing.assert_array_equal(a.best_position, b.best_position)
    assert batch.periods_flown == serial.periods_flown


def test_wrong_chunk_shape_raises(client) -> None:
    with pytest.raises(ValueError, match="returned shape"):
        with make_batch_cost(bad_shape, client, 2) as batch:
            batch(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="returned shape"):
        make_batch_cost(bad_shape, None, 2)(np.zeros((4, 2)))


def test_invalid_arguments_raise() -> None:
    with pytest.raises(ValueError, match="n_chunks"):
        make_batch_cost(shifted_sphere, None, 0)
    with pytest.raises(ValueError, match="positions must be"):
        make_batch_cost(shifted_sphere, None, 2)(np.zeros(4))
    with pytest.raises(ValueError, match="workers"):
        with swarm_client(0):
            pass


def test_one_worker_is_this_process_without_dask() -> None:
    code = ("import sys, numpy as np\n"
            "from autopilot.tuning.executor import compile_kernels, make_batch_cost, "
            "swarm_client\n"
            "with swarm_client(1) as c:\n"
            "    assert c is None\n"
            "    assert set(compile_kernels(c, lambda: None)) == {'local'}\n"
            "    assert make_batch_cost(np.ravel, c)(np.ones((3, 1))).tolist() == [1, 1, 1]\n"
            "assert 'distributed' not in sys.modules and 'dask' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, timeout=WAIT_S)


def test_ceilings_are_split_with_the_rows_and_periods_add_up(client) -> None:
    x = np.arange(30.0).reshape(10, 3) / 10.0
    ceiling = np.linspace(0.0, 20.0, 10)
    for engine in (client, None):
        with make_batch_cost(capped_sphere, engine, n_chunks=3) as batch:
            got = batch(x, ceiling)
            want, kept = capped_sphere(x, ceiling)
            np.testing.assert_array_equal(got, want)
            assert batch.periods_flown == kept
            batch(x)
            assert batch.periods_flown == kept + 10
            costs, flown = batch.evaluate(x, ceiling)  # not counted
            np.testing.assert_array_equal(costs, want)
            assert flown == kept and batch.periods_flown == kept + 10
    with pytest.raises(ValueError, match="ceiling must have shape"):
        make_batch_cost(capped_sphere, None, 2)(x, ceiling[:3])


def test_compile_kernels_runs_once_per_worker(client, monkeypatch) -> None:
    monkeypatch.setenv("AUTOPILOT_TEST_WARMED", "")  # restored after the test
    seconds = compile_kernels(client, record_warm_up)
    workers = client.run(os.getpid)
    assert set(seconds) == set(workers) and all(s >= 0 for s in seconds.values())
    marks = client.run(lambda: os.environ.get("AUTOPILOT_TEST_WARMED"))
    assert {w: int(m) for w, m in marks.items()} == workers
    plugins = client.run(lambda dask_worker: sorted(dask_worker.plugins))
    assert all(WARMUP_PLUGIN in names for names in plugins.values())
    local = compile_kernels(None, record_warm_up)
    assert set(local) == {"local"} and os.environ["AUTOPILOT_TEST_WARMED"] == str(os.getpid())
