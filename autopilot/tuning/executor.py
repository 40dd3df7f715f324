"""Spread a PSO swarm's cost evaluation over worker processes (the ``--workers N`` option).

:func:`make_batch_cost` turns a per-chunk cost function into the batch cost that
:func:`autopilot.tuning.pso.minimise` calls. It only uses ``executor.submit(fn, arg)`` and
``future.result()``, so a ``concurrent.futures.ProcessPoolExecutor`` works today and a Dask
``distributed.Client`` can be passed later unchanged.

``cost_one_chunk`` must be picklable when an executor is used: a top-level (module-level)
function, or a ``functools.partial`` of one whose bound arguments are picklable (plain
settings objects, arrays). Lambdas, closures and bound methods of unpicklable objects fail.
It receives a (k, dim) array (and, when the PSO passes personal-best ceilings, a (k,)
array of them) and must return (k,) costs for exactly those rows, or (costs, control
periods flown).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager

import numpy as np

ChunkCost = Callable[..., object]


def _checked_costs(result: object, rows: int) -> tuple[np.ndarray, int]:
    """(costs (rows,) float, periods flown) of one chunk's result, or ValueError.

    A chunk returns its costs, or (costs, control periods flown).
    """
    flown = 0
    if isinstance(result, tuple):
        result, flown = result
    values = np.asarray(result, dtype=float)
    if values.shape != (rows,):
        raise ValueError(f"cost_one_chunk returned shape {values.shape} for {rows} rows")
    return values, int(flown)


class ChunkedBatchCost:
    """``batch(positions (swarm, dim), ceiling=None) -> costs (swarm,)`` in chunks.

    The swarm is split into at most ``n_chunks`` contiguous, near-equal chunks (never an
    empty one); each is submitted to ``executor`` and the costs are concatenated in row
    order.  With ``executor=None`` the chunks are evaluated in this process, in order, so
    results match the parallel path exactly.  A ``ceiling`` (swarm,) is split the same way
    and passed as the chunk's second argument.  ``periods_flown`` adds up the periods the
    chunks report.
    """

    def __init__(self, cost_one_chunk: ChunkCost, executor: Executor | None,
                 n_chunks: int) -> None:
        if int(n_chunks) != n_chunks or n_chunks < 1:
            raise ValueError(f"n_chunks must be an integer >= 1, got {n_chunks!r}")
        self.cost_one_chunk = cost_one_chunk
        self.executor = executor
        self.n_chunks = int(n_chunks)
        self.periods_flown = 0

    def __call__(self, positions: np.ndarray, ceiling: np.ndarray | None = None
                 ) -> np.ndarray:
        x = np.asarray(positions, dtype=float)
        if x.ndim != 2:
            raise ValueError(f"positions must be a (swarm, dim) array, got shape {x.shape}")
        n = min(self.n_chunks, max(x.shape[0], 1))
        chunks = [c for c in np.array_split(x, n) if len(c)]
        args: list[tuple[np.ndarray, ...]]
        if ceiling is None:
            args = [(c,) for c in chunks]
        else:
            ceil = np.asarray(ceiling, dtype=float)
            if ceil.shape != (x.shape[0],):
                raise ValueError(f"ceiling must have shape ({x.shape[0]},), got {ceil.shape}")
            args = [(c, cc) for c, cc in zip(chunks, np.array_split(ceil, n), strict=True)]
        if self.executor is None:
            parts = [_checked_costs(self.cost_one_chunk(*a), len(a[0])) for a in args]
        else:
            futures = [self.executor.submit(self.cost_one_chunk, *a) for a in args]
            parts = [_checked_costs(f.result(), len(a[0]))
                     for f, a in zip(futures, args, strict=True)]
        self.periods_flown += sum(p[1] for p in parts)
        return np.concatenate([p[0] for p in parts]) if parts else np.empty(0)


def make_batch_cost(cost_one_chunk: ChunkCost, executor: Executor | None,
                    n_chunks: int) -> ChunkedBatchCost:
    """The batch cost PSO calls, evaluating ``cost_one_chunk`` in chunks (see the class)."""
    return ChunkedBatchCost(cost_one_chunk, executor, n_chunks)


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
