"""Headless `gcs upload` and `gcs download` with a fence and rally points, against the
real vehicle (in-process, on the wall clock), which takes them, and the real vehicle
advertising no fence or rally support (a ``FaultyVehicle``), which gets the mission only."""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.vehicle_identity import CAPABILITIES
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.wire import FENCE, RALLY
from autopilot.mission.wire import MISSION as MISSION_TYPE
from autopilot.mission.yaml_dump import dump_mission
from gcs.cli import headless
from gcs.cli.main import main
from gcs.files.mission_plan import build_plan
from gcs.link.vehicle_link import VehicleLink
from tests.support.gcs_fake_links import LiveTransport
from tests.support.gcs_fenced_mission import ITEMS, MISSION
from tests.support.gcs_real_vehicle import FaultyVehicle, LinkVehicle

R = mavlink2


@pytest.fixture
def port(monkeypatch, tmp_path):
    """`gcs` subcommands against ``port.vehicle`` (default the real vehicle, a
    LinkVehicle; a test may put another there first), stepped on the wall clock by the
    real link thread, instead of UDP; MISSION written to ``tmp_path / "fenced.yaml"`` as
    a file the ground station reads."""
    port = SimpleNamespace(vehicle=LinkVehicle())
    links: list[VehicleLink] = []

    def open_link(url, tlog, timeout_s=10.0, key=None):
        link = VehicleLink(transport=LiveTransport(port.vehicle))
        link.start()
        links.append(link)
        assert link.wait_connected(30.0)
        return link

    monkeypatch.setattr(headless, "open_link", open_link)
    (tmp_path / "fenced.yaml").write_text(dump_mission(MISSION))
    assert load_any_mission(tmp_path / "fenced.yaml") == MISSION   # the file says it all
    yield port
    for link in links:
        link.stop()


def test_headless_upload_sends_all_three_types(port, capsys, tmp_path):
    vehicle = port.vehicle
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    out = capsys.readouterr().out
    assert vehicle.stored(MISSION_TYPE) and len(vehicle.stored(FENCE)) == 9
    assert len(vehicle.stored(RALLY)) == 2
    assert (f"uploaded fenced: {len(build_plan(MISSION).items)} MAVLink items from "
            f"{len(ITEMS)} file items; fence: 9 items (1 inclusion polygon, 1 exclusion "
            "polygon, 1 exclusion circle, return point); rally: 2 points") in out


def test_headless_upload_to_a_vehicle_without_fences_says_so(port, capsys, tmp_path):
    port.vehicle = vehicle = FaultyVehicle(capabilities=CAPABILITIES & ~(
        R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY))
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    captured = capsys.readouterr()
    assert vehicle.stored(MISSION_TYPE) and vehicle.stored(FENCE) == ()
    assert "gcs: warning: the vehicle does not support fences" in captured.err
    assert "uploaded the mission only" in captured.err
    assert "fence:" not in captured.out


def test_headless_download_saves_fence_and_rally(port, capsys, tmp_path):
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    out = tmp_path / "back.plan"
    assert main(["download", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "fence 9 items (1 inclusion polygon, 1 exclusion polygon, 1 exclusion circle, " \
           "return point), rally 2 points to" in captured.out
    doc = json.loads(out.read_text())  # QGroundControl's geoFence and rallyPoints
    assert len(doc["geoFence"]["polygons"]) == 2 and len(doc["geoFence"]["circles"]) == 1
    assert len(doc["rallyPoints"]["points"]) == 2
    wpl = tmp_path / "back.waypoints"
    assert main(["download", "--out", str(wpl)]) == 0
    assert "QGC WPL files hold no fence or rally points" in capsys.readouterr().err
