"""Spread a PSO swarm's cost evaluation over worker processes (the ``--workers N`` option).

:func:`make_batch_cost` turns a per-chunk cost function into the batch cost that
:func:`autopilot.tuning.pso.minimise` calls. It only uses ``executor.submit(fn, arg)`` and
``future.result()``, so a ``concurrent.futures.ProcessPoolExecutor`` works today and a Dask
``distributed.Client`` can be passed later unchanged.

``cost_one_chunk`` must be picklable when an executor is used: a top-level (module-level)
function, or a ``functools.partial`` of one whose bound arguments are picklable (plain
settings objects, arrays). Lambdas, closures and bound methods of unpicklable objects fail.
It receives a (k, dim) array and must return (k,) costs for exactly those rows.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager

import numpy as np

ChunkCost = Callable[[np.ndarray], np.ndarray]


def _checked_costs(costs: object, rows: int) -> np.ndarray:
    """Costs of one chunk as a float (rows,) array, or ValueError."""
    values = np.asarray(costs, dtype=float)
    if values.shape != (rows,):
        raise ValueError(f"cost_one_chunk returned shape {values.shape} for {rows} rows")
    return values


def make_batch_cost(
    cost_one_chunk: ChunkCost, executor: Executor | None, n_chunks: int
) -> Callable[[np.ndarray], np.ndarray]:
    """Return ``batch(positions (swarm, dim)) -> costs (swarm,)`` evaluating in chunks.

    The swarm is split into at most ``n_chunks`` contiguous, near-equal chunks (never an
    empty one); each is submitted to ``executor`` and the costs are concatenated in row
    order. With ``executor=None`` the chunks are evaluated in this process, in order, so
    results match the parallel path exactly.
    """
    if int(n_chunks) != n_chunks or n_chunks < 1:
        raise ValueError(f"n_chunks must be an integer >= 1, got {n_chunks!r}")
    n_chunks = int(n_chunks)

    def batch(positions: np.ndarray) -> np.ndarray:
        x = np.asarray(positions, dtype=float)
        if x.ndim != 2:
            raise ValueError(f"positions must be a (swarm, dim) array, got shape {x.shape}")
        chunks = [c for c in np.array_split(x, min(n_chunks, max(x.shape[0], 1))) if len(c)]
        if executor is None:
            parts = [_checked_costs(cost_one_chunk(c), len(c)) for c in chunks]
        else:
            futures = [executor.submit(cost_one_chunk, c) for c in chunks]
            parts = [
                _checked_costs(f.result(), len(c)) for f, c in zip(futures, chunks, strict=True)
            ]
        return np.concatenate(parts) if parts else np.empty(0)

    return batch


@contextmanager
def worker_pool(workers: int) -> Iterator[Executor | None]:
    """``None`` for ``workers <= 1`` (in-process), else a ProcessPoolExecutor, shut down
    on exit. Use ``n_chunks=workers`` (or a small multiple) with :func:`make_batch_cost`.
    """
    if int(workers) != workers or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if workers == 1:
        yield None
        return
    pool = ProcessPoolExecutor(max_workers=int(workers))
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
