"""`gcs` headless commands: errors without a vehicle, and flights against a real
`autopilot --speedup 20` process."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from gcs.cli.main import main
from tests.support.gcs_vehicle import ROOT, Autopilot, free_udp_port

MISSIONS = ROOT / "missions"


def gcs(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gcs: "), proc.stderr
    return lines[0]


# ---- errors (no vehicle needed) -------------------------------------------------------


def test_broken_mission_file_is_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nitems:\n  - takeoff: {z: -1}\n")
    assert main(["fly", str(bad), "--connect-timeout", "0.2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"gcs: {bad}: item 1 (takeoff): key 'z' must be > 0 m, got -1"


def test_missing_file_and_bad_controller(tmp_path, capsys):
    assert main(["upload", str(tmp_path / "nope.yaml")]) == 2
    assert "file not found" in capsys.readouterr().err
    square = str(MISSIONS / "square.yaml")
    # the GCS names no controllers: it checks the form before connecting (a CTRL_TYPE
    # number >= 0 or a label); whether the vehicle has it, the vehicle says
    assert main(["fly", square, "--controller", "-1"]) == 2
    assert "CTRL_TYPE must be >= 0, got -1" in capsys.readouterr().err
    assert main(["fly", square, "--controller", " "]) == 2
    assert "--controller needs a CTRL_TYPE number or a controller label" in \
        capsys.readouterr().err


def test_no_vehicle_and_busy_port(capsys):
    port = free_udp_port()
    assert main(["download", "--connect", f"udpin:127.0.0.1:{port}",
                 "--connect-timeout", "0.3"]) == 2
    assert "no vehicle heartbeat on udpin:127.0.0.1:" in capsys.readouterr().err
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        busy = s.getsockname()[1]
        assert main(["download", "--connect", f"udpin:127.0.0.1:{busy}"]) == 2
    assert "cannot open udpin:127.0.0.1:" in capsys.readouterr().err
    assert main(["upload", str(MISSIONS / "square.yaml"), "--connect", "tcp:x:1"]) == 2
    assert "bad endpoint" in capsys.readouterr().err


def test_plot_errors(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "none.tlog"), "-o", str(tmp_path / "x.png")]) == 2
    assert "no such file" in capsys.readouterr().err
    junk = tmp_path / "junk.tlog"
    junk.write_bytes(b"\x00" * 100)
    assert main(["plot", str(junk), "-o", str(tmp_path / "x.png")]) == 2
    assert "no LOCAL_POSITION_NED" in capsys.readouterr().err


def test_subprocess_error_has_no_traceback(tmp_path):
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json")
    line = one_line_error(gcs("upload", str(bad)))
    assert "bad.plan" in line


# ---- against a real vehicle -----------------------------------------------------------


@pytest.fixture(scope="module")
def port(tmp_path_factory):
    p = free_udp_port()
    # ideal sensing: the tracking bounds below are the truth's (0.10 m rms, 0.30 m max, as
    # `autopilot fly` on the paper plant); on estimates the GCS would see the GPS's error
    # too (realistic tracking: tests/test_sensed_flight.py)
    ap = Autopilot(p, log=tmp_path_factory.mktemp("ap") / "autopilot.log",
                   extra=("--sensors", "ideal")).start_ready()
    yield p
    ap.stop()


@pytest.mark.slow
@pytest.mark.parametrize("mission", ["square.yaml", "figure_eight_pid.yaml"])
def test_fly_json_within_tracking_bounds(port, mission, tmp_path):
    tlog = tmp_path / "fly.tlog"
    proc = gcs("fly", f"missions/{mission}", "--json", "--connect", f"udpin:127.0.0.1:{port}",
               "--tlog", str(tlog), "--controller", "pid")  # found by its announced label
    assert proc.returncode == 0, (proc.stdout, proc.stderr)
    out = json.loads(proc.stdout)
    assert out["completed"] and out["mission"] == Path(mission).stem
    assert out["controller"] == "pid" and out["ctrl_type"] == 0
    assert out["rms_error_m"] < 0.10 and out["max_error_m"] < 0.30
    assert out["itae"] > 0 and out["duration_s"] > 20.0
    assert abs(out["final_pos_ned"][2]) < 0.05  # on the ground
    png = tmp_path / "track.png"
    plot = gcs("plot", str(tlog), "-o", str(png))
    assert plot.returncode == 0, plot.stderr
    assert png.stat().st_size > 10_000 and "rms error" in plot.stdout


@pytest.mark.slow
def test_upload_then_download_round_trip(port, tmp_path):
    url = f"udpin:127.0.0.1:{port}"
    up = gcs("upload", "missions/point_to_point.yaml", "--connect", url)
    assert up.returncode == 0, up.stderr
    assert "uploaded point_to_point" in up.stdout
    out = tmp_path / "vehicle.yaml"
    down = gcs("download", "--out", str(out), "--connect", url)
    assert down.returncode == 0, down.stderr
    items = load_any_mission(out).items
    assert items == (Takeoff(5.0), Waypoint(5.0, 5.0, 5.0), Land())
    plan = tmp_path / "vehicle.plan"
    assert gcs("download", "--out", str(plan), "--connect", url).returncode == 0
    assert [type(i) for i in load_any_mission(plan).items] == [Takeoff, Waypoint, Land]


def test_launcher_stops_the_vehicle_when_the_gcs_exits(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "gcs.cli.launch", "--port", str(free_udp_port()), "--missions",
         str(tmp_path / "none"), "--log-dir", str(tmp_path)],
        cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert "no such folder" in proc.stderr and "vehicle stopped" in proc.stdout
    (log,) = tmp_path.glob("autopilot-*.log")
    assert "autopilot" in log.read_text()  # the vehicle ran and said so


def test_launcher_port_choice():
    from gcs.cli.launch import pick_port

    assert pick_port(15000) == 15000
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = pick_port(None)
        assert 0 < port < 65536 and port != s.getsockname()[1]
