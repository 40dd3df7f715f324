"""Suite-wide setup: compile the closed-loop kernels in the background; and the fixtures
several test modules use.

On an empty numba cache the closed-loop entries take 10-60 s each to compile, minutes
of a fresh test run, one after the other in whichever test needs each first.  A
background ``python -m autopilot.flight.warmup --reverse`` compiles those that many
tests fly (the ideal and sensed closed loops, the ideal swarm; not the sensed swarm,
which one test module flies on one combination)
from the last combination while the tests work from the first, so most are loaded
from the cache when a test reaches them; on a warm cache it finishes in a second or
two.  It is stopped when the session ends.  ``TRICOPTER_NO_WARMUP=1`` turns it off; the
suite sets it for the processes it starts, so the vehicles under test do not start
their own (``autopilot --background-warmup``).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from tests.support.autopilot_process import Vehicle

_WARMUP: list[subprocess.Popen] = []


def pytest_sessionstart(session: pytest.Session) -> None:
    if os.environ.get("TRICOPTER_NO_WARMUP") == "1" or hasattr(session.config, "workerinput"):
        return  # (a pytest-xdist worker: the controller started the one warm-up)
    _WARMUP.append(subprocess.Popen(
        [sys.executable, "-m", "autopilot.flight.warmup", "--reverse", "--kind", "run",
         "--kind", "batch", "--kind", "sensed"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    # The vehicles the tests start would otherwise each start a background warm-up of
    # their own after compiling their first kernel: the same work, twice at once.
    os.environ["TRICOPTER_NO_WARMUP"] = "1"


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    for proc in _WARMUP:
        if proc.poll() is None:
            proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()


@pytest.fixture
def vehicle(tmp_path):
    """A real `autopilot` process (``tests.support.autopilot_process.Vehicle``) in
    ``tmp_path``, stopped at the end, which must exit 0."""
    v = Vehicle(tmp_path)
    yield v
    assert v.stop() == 0
