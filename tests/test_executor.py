"""Tests for the swarm-evaluation plumbing (autopilot/tuning/executor.py)."""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from functools import partial

import numpy as np
import pytest

from autopilot.tuning.executor import make_batch_cost, worker_pool
from autopilot.tuning.pso import Bounds, PsoSettings, minimise


def shifted_sphere(x: np.ndarray, shift: float = 0.0) -> np.ndarray:
    """Top-level (picklable) chunk cost."""
    return np.sum((x - shift) ** 2, axis=1)


def chunk_pid(x: np.ndarray) -> np.ndarray:
    """Cost = id of the process that evaluated the row."""
    return np.full(len(x), float(os.getpid()))


def bad_shape(x: np.ndarray) -> np.ndarray:
    return np.zeros(len(x) + 1)


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(2) as executor:
        yield executor


def test_process_pool_matches_in_process_and_keeps_order(pool) -> None:
    x = np.random.default_rng(0).normal(size=(30, 5))
    cost = partial(shifted_sphere, shift=0.5)
    expected = np.sum((x - 0.5) ** 2, axis=1)
    parallel = make_batch_cost(cost, pool, n_chunks=4)(x)
    serial = make_batch_cost(cost, None, n_chunks=4)(x)
    np.testing.assert_array_equal(parallel, expected)
    np.testing.assert_array_equal(serial, expected)


def test_chunks_run_in_worker_processes(pool) -> None:
    pids = make_batch_cost(chunk_pid, pool, n_chunks=2)(np.zeros((10, 3)))
    assert pids.shape == (10,)
    assert os.getpid() not in set(pids.astype(int))
    in_process = make_batch_cost(chunk_pid, None, n_chunks=2)(np.zeros((4, 3)))
    assert set(in_process.astype(int)) == {os.getpid()}


def test_more_chunks_than_particles(pool) -> None:
    x = np.arange(6.0).reshape(3, 2)
    np.testing.assert_array_equal(
        make_batch_cost(shifted_sphere, pool, n_chunks=8)(x), np.sum(x**2, axis=1)
    )


def test_pso_with_pool_is_identical_to_serial(pool) -> None:
    bounds = Bounds(np.full(3, -2.0), np.full(3, 2.0))
    settings = PsoSettings(swarm_size=12, max_iterations=15)
    a = minimise(
        make_batch_cost(shifted_sphere, pool, 2), bounds, settings, np.random.default_rng(5)
    )
    b = minimise(
        make_batch_cost(shifted_sphere, None, 2), bounds, settings, np.random.default_rng(5)
    )
    np.testing.assert_array_equal(a.history_best_cost, b.history_best_cost)
    np.testing.assert_array_equal(a.best_position, b.best_position)


def test_wrong_chunk_shape_raises(pool) -> None:
    with pytest.raises(ValueError, match="returned shape"):
        make_batch_cost(bad_shape, pool, 2)(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="returned shape"):
        make_batch_cost(bad_shape, None, 2)(np.zeros((4, 2)))


def test_invalid_arguments_raise() -> None:
    with pytest.raises(ValueError, match="n_chunks"):
        make_batch_cost(shifted_sphere, None, 0)
    with pytest.raises(ValueError, match="positions must be"):
        make_batch_cost(shifted_sphere, None, 2)(np.zeros(4))
    with pytest.raises(ValueError, match="workers"):
        with worker_pool(0):
            pass


def test_worker_pool() -> None:
    with worker_pool(1) as executor:
        assert executor is None
    with worker_pool(2) as executor:
        assert isinstance(executor, ProcessPoolExecutor)
        assert executor.submit(shifted_sphere, np.ones((2, 2))).result().tolist() == [2.0, 2.0]


def capped_sphere(x: np.ndarray, ceiling: np.ndarray | None = None):
    """Chunk cost with ceilings: returns (costs, periods) where periods counts rows
    whose cost stayed at or below the ceiling, and caps the others at ceiling + 1."""
    cost = np.sum(x**2, axis=1)
    if ceiling is None:
        return cost, len(x)
    over = cost > ceiling
    return np.where(over, ceiling + 1.0, cost), int(np.sum(~over))


def test_ceilings_are_split_with_the_rows_and_periods_add_up(pool) -> None:
    x = np.arange(30.0).reshape(10, 3) / 10.0
    ceiling = np.linspace(0.0, 20.0, 10)
    for executor in (pool, None):
        batch = make_batch_cost(capped_sphere, executor, n_chunks=3)
        got = batch(x, ceiling)
        want, kept = capped_sphere(x, ceiling)
        np.testing.assert_array_equal(got, want)
        assert batch.periods_flown == kept
        batch(x)
        assert batch.periods_flown == kept + 10
    with pytest.raises(ValueError, match="ceiling must have shape"):
        make_batch_cost(capped_sphere, None, 2)(x, ceiling[:3])
