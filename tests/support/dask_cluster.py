"""Real Dask clusters for the tests: a free loopback port, and a `dask scheduler` +
`dask worker` subprocess pair on 127.0.0.1 (started the ordinary way, with the shipped
worker config), killed at the end."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).parent / "dask"
WAIT_S = 120.0
"""Bound (s) on every wait for a cluster: generous, a slow machine only waits longer."""


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on (just now)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def scheduler_and_worker(cwd: Path, nworkers: int) -> Iterator[str]:
    """Address of a `dask scheduler` and a `dask worker --nworkers N --nthreads 1` on
    127.0.0.1, once the scheduler listens (the workers may still be joining: wait for
    them with ``Client.wait_for_workers``); both process groups killed on exit."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1",
           "DASK_CONFIG": str(ROOT / "missions" / "campaigns" / "dask")}
    common = dict(cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                  stderr=subprocess.DEVNULL, start_new_session=True)
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], **common)]
    try:
        procs.append(subprocess.Popen([str(DASK), "worker", address, "--nworkers",
                                       str(nworkers), "--nthreads", "1", "--no-dashboard",
                                       "--host", "127.0.0.1"], **common))
        deadline = time.monotonic() + WAIT_S
        while True:  # the scheduler may take a moment to listen
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=1):
                    break
            except OSError:
                assert time.monotonic() < deadline, "the scheduler did not start"
                assert procs[0].poll() is None, "the scheduler exited"
                time.sleep(0.1)
        yield address
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=30)
