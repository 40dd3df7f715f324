"""Helpers for the third-party-client tests (MAVSDK, MAVProxy, DroneKit): the real
`autopilot` process on loopback ports and its stop, what to do when a client is not
installed, and arming once the vehicle allows it."""

from __future__ import annotations

import asyncio
import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from autopilot.mission.model import Home
from gcs.cli.launch import stop as stop_process

ROOT = Path(__file__).resolve().parents[2]
HOME = Home()


def start_autopilot(*outs: int, speedup: float = 10.0) -> subprocess.Popen:
    args = [sys.executable, "-m", "autopilot.cli", "--speedup", str(speedup)]
    for port in outs:
        args += ["--out", f"udpout:127.0.0.1:{port}"]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def stop(proc: subprocess.Popen) -> int:
    stop_process(proc, 10.0)
    return proc.returncode


def client_missing(why: str) -> None:
    """A third-party client this test drives is not installed: under CI (``CI=true``, as
    CI services set it) the test fails, so a broken install cannot pass as skips;
    elsewhere it is skipped."""
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{why} (CI=true: a missing client fails the run)", pytrace=False)
    pytest.skip(why)


def require_mavsdk() -> None:
    """MAVSDK-Python 4.x, or ``client_missing``."""
    if importlib.util.find_spec("mavsdk") is None:
        client_missing("MAVSDK-Python is not installed (pip install -e '.[interop]')")
    try:
        import mavsdk.asyncio  # noqa: F401  (the 4.x native binding)
    except ImportError:
        client_missing("needs MAVSDK-Python 4.x (the native binding with mavsdk.asyncio)")


def require_dronekit() -> None:
    """DroneKit 2.9.2, importable on this Python, or ``client_missing``.

    DroneKit's last release imports ``MutableMapping`` and friends from ``collections``,
    which Python 3.10 moved to ``collections.abc``: the aliases are put back first."""
    import collections
    import collections.abc

    for name in ("MutableMapping", "Mapping", "MutableSet", "Sequence"):
        if not hasattr(collections, name):
            setattr(collections, name, getattr(collections.abc, name))
    if importlib.util.find_spec("dronekit") is None:
        client_missing("DroneKit is not installed (pip install -e '.[interop]')")


def require_mavproxy() -> None:
    """MAVProxy, or ``client_missing``."""
    if importlib.util.find_spec("MAVProxy") is None:
        client_missing("MAVProxy is not installed (pip install -e '.[interop]')")


async def arm_when_ready(action, timeout_s: float = 120.0) -> None:
    """Arm once the vehicle allows it (it refuses "System not initialised" while its
    flight kernels load), as a ground station waits for its pre-arm checks."""
    from mavsdk.asyncio.plugins.action import ActionError

    end = time.monotonic() + timeout_s
    while True:
        try:
            await action.arm()
            return
        except ActionError:
            if time.monotonic() > end:
                raise
            await asyncio.sleep(0.5)
