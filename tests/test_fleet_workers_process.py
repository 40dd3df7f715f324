"""The real `autopilot --count 4 --workers 2` process: a fleet over two worker processes
behind one command behaves as one process does (its ports, routing by target_system,
broadcasts, one parameter file, one exit summary), and its workers end with it."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tests.support.fleet_process import ARM, GUIDED, ROOT, SET_MODE, TAKEOFF, Fleet, R
from tests.support.gcs_vehicle import free_udp_port

COUNT = 4


def children(pid: int) -> list[int]:
    """Live child processes of ``pid``."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue
    return out


def alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, waiting to be reaped, has ended)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


@pytest.fixture
def fleet(tmp_path):
    f = Fleet(tmp_path, COUNT, "--workers", "2", "--sensors", "ideal")
    yield f
    if f.proc.poll() is None:
        assert f.stop() == 0, f.stderr_text()


def test_two_workers_serve_every_vehicle_as_one_process_does(fleet):
    banner = fleet.proc.stdout.readline()
    assert banner.startswith(f"autopilot: fleet of {COUNT} tricopters")
    assert "2 worker processes" in banner
    assert len(children(fleet.proc.pid)) >= 1  # the second worker
    # a broadcast reaches both workers' vehicles, whichever socket got it
    assert fleet.read_from_all("SYSID_THISMAV") == {s: float(s) for s in fleet.sysids}
    # commands to a vehicle of each worker, through whichever socket pymavlink answers
    for sysid in (1, COUNT):
        assert fleet.command(sysid, SET_MODE, 1, GUIDED) == 0
        assert fleet.command(sysid, ARM, 1) == 0
        assert fleet.command(sysid, TAKEOFF, 0, 0, 0, math.nan, 0, 0, 3.0) == 0

    def climbed() -> bool:
        for s in (2, 3):
            assert not fleet.armed(s), f"sysid {s} armed by a command to another"
        return all((p := fleet.last[s].get("LOCAL_POSITION_NED")) is not None
                   and abs(-p.z - 3.0) < 0.1 for s in (1, COUNT))
    fleet.until(climbed, 60.0, "sysids 1 and 4 did not both climb to 3 m")
    # a parameter set on the second worker's vehicle: saved by the file's one writer
    fleet.conn.mav.param_set_send(COUNT, 1, b"WPNAV_SPEED", 150.0, R.MAV_PARAM_TYPE_REAL32)
    msg = fleet.wait(COUNT, "PARAM_VALUE", 10.0, lambda m: m.param_id == "WPNAV_SPEED")
    assert msg.param_value == 150.0

    def saved() -> bool:
        try:
            data = yaml.safe_load(fleet.params_file.read_text()) or {}
        except FileNotFoundError:
            return False
        return data.get(f"sysid_{COUNT}", {}).get("WPNAV_SPEED") == 150
    fleet.until(saved, 10.0, "the second worker's parameter was not saved")
    assert set(yaml.safe_load(fleet.params_file.read_text())) == {f"sysid_{COUNT}"}
    workers = children(fleet.proc.pid)
    assert fleet.stop() == 0, fleet.stderr_text()
    summary = fleet.stderr_text().strip().splitlines()[-1]
    assert summary.startswith(f"autopilot: fleet of {COUNT} stopped"), summary
    routed = int(summary.split("routing: ")[1].split(" routed")[0])
    assert routed >= 1  # some command crossed from one worker to the other
    assert not [p for p in workers if alive(p)]  # reaped by the command


def test_a_worker_whose_command_process_is_killed_stops(tmp_path):
    fleet = Fleet(tmp_path, COUNT, "--workers", "2", "--sensors", "ideal")
    workers = children(fleet.proc.pid)
    assert workers
    os.kill(fleet.proc.pid, signal.SIGKILL)
    fleet.proc.wait(10)
    end = time.monotonic() + 20.0
    while any(alive(p) for p in workers):
        assert time.monotonic() < end, "a worker outlived its command"
        time.sleep(0.1)
    fleet.conn.close()


def test_more_workers_than_vehicles_is_refused_before_anything_starts():
    res = subprocess.run(
        [sys.executable, "-m", "autopilot.cli", "--count", "2", "--workers", "3",
         "--out", f"udpout:127.0.0.1:{free_udp_port()}", "--sdk-out", "none"],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "--workers must be auto or 1..2" in res.stderr
    assert not res.stdout
