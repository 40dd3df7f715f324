"""The two halves of a fleet together: one `autopilot --count 3` process and the ground
station's headless fleet commands over the shared port (real processes, loopback)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.support.gcs_vehicle import ROOT, Autopilot, free_udp_port

pytestmark = pytest.mark.timeout(240)


def gcs(*args: str, timeout_s: float = 180.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "gcs.cli.main", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout_s)


@pytest.fixture
def fleet(tmp_path):
    port = free_udp_port()
    # ideal sensing: the tracking bounds below are the truth's (the paper's)
    vehicle = Autopilot(port, speedup=20.0, log=tmp_path / "fleet.log", extra=(
        "--count", "3", "--listen", "udpin:127.0.0.1:0", "--sdk-out", "none",
        "--sensors", "ideal")).start_ready(sysids=(1, 2, 3))
    yield f"udpin:127.0.0.1:{port}"
    vehicle.stop()


def test_gcs_lists_and_flies_a_fleet_file_on_one_fleet_process(fleet, tmp_path):
    listed = gcs("vehicles", "--connect", fleet, "--json", "--listen-s", "3")
    assert listed.returncode == 0, listed.stderr
    vehicles = json.loads(listed.stdout)["vehicles"]
    assert [v["sysid"] for v in vehicles] == [1, 2, 3]
    # 5 m apart east (--spacing-m default): each home is the previous one moved east.
    lons = [v["home"][1] for v in vehicles]
    assert lons[0] < lons[1] < lons[2] and len({v["home"][0] for v in vehicles}) == 1

    flown = gcs("fly", str(ROOT / "missions" / "fleet_square.yaml"), "--connect", fleet,
                "--json", "--tlog", str(tmp_path / "fleet.tlog"))
    assert flown.returncode == 0, (flown.stdout, flown.stderr)
    out = json.loads(flown.stdout)
    assert out["completed"] and [v["sysid"] for v in out["vehicles"]] == [1, 2, 3]
    for v in out["vehicles"]:
        assert v["completed"] and v["items_reached"] >= 5, v
        assert v["rms_error_m"] < 0.10 and v["max_error_m"] < 0.30, v
