"""The real `autopilot --count 3` process: three vehicles flown at once over one shared port.

The test's pymavlink ``udpin`` socket is the fleet's shared ground-station endpoint
(``--out``); pymavlink answers whichever vehicle it heard from last, so every command
below reaches some vehicle's socket and the fleet routes it by target_system.  The SDK
ports (``--sdk-out``) are a free range; the listen ports are ephemeral
(``--listen udpin:127.0.0.1:0``).  Stopped with SIGTERM, the process must exit 0.
"""

from __future__ import annotations

import asyncio
import math
import subprocess
import sys
import time

import pytest
import yaml

from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.geo import global_to_local
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission
from tests.support.fleet_process import (
    ARM,
    AUTO,
    GUIDED,
    HOME,
    LAND,
    ROOT,
    SET_MODE,
    SPACING_M,
    TAKEOFF,
    Fleet,
    R,
    vehicle_home,
)
from tests.support.gcs_vehicle import free_udp_port


@pytest.fixture
def fleet(tmp_path):
    f = Fleet(tmp_path)
    yield f
    assert f.stop() == 0, f.stderr_text()
    print(f.stderr_text())  # the exit line: pacing, routing and link counters


MISSIONS = {  # sysid -> (points north, east, alt above its own home), each different
    1: [(4.0, 0.0, 3.0)],
    2: [(0.0, 4.0, 3.0), (2.0, 4.0, 3.0)],
    3: [(-3.0, -3.0, 4.0)],
}


def mission_items(sysid: int):
    points = MISSIONS[sysid]
    mission = Mission(name=f"m{sysid}", items=(
        Takeoff(points[0][2]), *(Waypoint(n, e, a) for n, e, a in points), Land()))
    return mission_to_mav_items(mission, vehicle_home(sysid - 1))


def test_three_vehicles_fly_different_missions_at_once_each_addressed_by_sysid(fleet):
    line = fleet.proc.stdout.readline()
    assert line.startswith("autopilot: fleet of 3 tricopters")
    for i, sysid in enumerate(fleet.sysids):  # each its own home, SPACING_M further east
        home = fleet.wait(sysid, "HOME_POSITION")
        north, east = global_to_local(home.latitude / 1e7, home.longitude / 1e7, HOME)
        assert abs(north) < 0.01 and east == pytest.approx(i * SPACING_M, abs=0.01)
        gp = fleet.wait(sysid, "GLOBAL_POSITION_INT")   # the estimate: near its home
        n_est, e_est = global_to_local(gp.lat / 1e7, gp.lon / 1e7, HOME)
        assert math.hypot(n_est - north, e_est - east) < 1.5
    # A broadcast (target 0) is answered by every vehicle, whichever socket it reached.
    assert fleet.read_from_all("SYSID_THISMAV") == {1: 1.0, 2: 2.0, 3: 3.0}
    # A command to sysid 2 moves sysid 2 only.
    assert fleet.command(2, SET_MODE, 1, GUIDED) == 0
    assert fleet.command(2, ARM, 1) == 0
    assert fleet.command(2, TAKEOFF, 0, 0, 0, math.nan, 0, 0, 3.0) == 0
    others_moved: list[float] = []

    def climbed() -> bool:
        for s in (1, 3):   # SIMSTATE: the true position (the estimate jitters)
            sim = fleet.last[s].get("SIMSTATE")
            if sim is not None:
                n, e = global_to_local(sim.lat / 1e7, sim.lng / 1e7, HOME)
                others_moved.append(math.hypot(n, e - (s - 1) * SPACING_M))
            assert not fleet.armed(s), f"sysid {s} armed by a command to sysid 2"
        pos = fleet.last[2].get("LOCAL_POSITION_NED")
        return pos is not None and abs(-pos.z - 3.0) < 0.1
    fleet.until(climbed, 60.0, "sysid 2 did not climb to 3 m")
    assert others_moved and max(others_moved) < 0.01
    assert fleet.last[1]["HEARTBEAT"].custom_mode == 0  # still STABILIZE
    assert fleet.command(2, SET_MODE, 1, LAND) == 0
    fleet.until(lambda: not fleet.armed(2), 60.0, "sysid 2 did not land and disarm")
    # Different missions on all three at once.
    items = {s: mission_items(s) for s in fleet.sysids}
    for s in fleet.sysids:
        assert fleet.upload(s, items[s]) == R.MAV_MISSION_ACCEPTED
    for s in fleet.sysids:
        assert fleet.command(s, SET_MODE, 1, AUTO) == 0
        assert fleet.command(s, ARM, 1) == 0
    fleet.until(lambda: all(fleet.armed(s) for s in fleet.sysids) or all(
        len(fleet.reached[s]) > 0 for s in fleet.sysids), 30.0, "not all flying")
    fleet.until(lambda: not any(fleet.armed(s) for s in fleet.sysids)
                and all(len(fleet.reached[s]) == len(items[s]) for s in fleet.sysids),
                120.0, "the missions did not all finish")
    for s in fleet.sysids:
        assert fleet.reached[s] == list(range(len(items[s])))
        assert "Landed, disarmed" in fleet.texts[s]
        n, e, _alt = MISSIONS[s][-1]
        sim = fleet.wait(s, "SIMSTATE")   # the truth: where it landed, about its own home
        true_n, true_e = global_to_local(sim.lat / 1e7, sim.lng / 1e7, HOME)
        true_e -= (s - 1) * SPACING_M
        assert math.dist((true_n, true_e), (n, e)) < 0.3, (s, true_n, true_e)
        pos = fleet.wait(s, "LOCAL_POSITION_NED")   # the estimate: near the truth
        assert math.dist((pos.x, pos.y), (true_n, true_e)) < 1.0 and abs(pos.z) < 0.5, pos
        print(f"sysid {s}: reached {fleet.reached[s]}, landed at {true_n:.2f}, {true_e:.2f}")


def test_a_parameter_set_on_one_vehicle_is_saved_in_its_section_only(fleet):
    fleet.conn.mav.param_set_send(3, 1, b"WPNAV_SPEED", 150.0, R.MAV_PARAM_TYPE_REAL32)
    msg = fleet.wait(3, "PARAM_VALUE", 10.0, lambda m: m.param_id == "WPNAV_SPEED")
    assert msg.param_value == 150.0
    for s in (1, 2):
        fleet.conn.mav.param_request_read_send(s, 1, b"WPNAV_SPEED", -1)
        assert fleet.wait(s, "PARAM_VALUE", 10.0,
                          lambda m: m.param_id == "WPNAV_SPEED").param_value == 100.0

    def saved() -> bool:
        try:
            data = yaml.safe_load(fleet.params_file.read_text())
        except FileNotFoundError:
            return False
        return data.get("sysid_3", {}).get("WPNAV_SPEED") == 150
    fleet.until(saved, 10.0, "not saved")
    assert set(yaml.safe_load(fleet.params_file.read_text())) == {"sysid_3"}


@pytest.mark.parametrize("argv, words", [
    (["--count", "0"], "--count must be 1..255"),
    (["--count", "300"], "--count must be 1..255"),
    (["--count", "3", "--sysid", "249"], "249..251"),
])
def test_bad_fleet_options_exit_2_with_a_clear_message(argv, words):
    res = subprocess.run([sys.executable, "-m", "autopilot.cli", *argv], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and words in res.stderr and not res.stdout


def test_two_fleets_on_the_same_ports_the_second_exits_2_naming_the_port(tmp_path):
    first = Fleet(tmp_path, 2)
    try:
        line = first.proc.stdout.readline() + first.proc.stdout.readline()
        assert "vehicle 0 sysid 1" in line
        listen = line.split("listening on udpin:")[1].split(";")[0].strip()
        host, port = listen.rsplit(":", 1)
        res = subprocess.run(
            [sys.executable, "-m", "autopilot.cli", "--count", "2", "--sdk-out", "none",
             "--out", f"udpout:127.0.0.1:{free_udp_port()}", "--listen",
             f"udpin:{host}:{port}", "--background-warmup", "none"],
            cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert res.returncode == 2, res.stderr
        assert "vehicle 0 (sysid 1)" in res.stderr and port in res.stderr
        assert not res.stdout  # nothing started: no banner
    finally:
        assert first.stop() == 0


@pytest.mark.interop
async def test_mavsdk_finds_each_vehicle_on_its_sdk_port_and_all_on_the_shared_one(tmp_path):
    from tests.support.interop import require_mavsdk

    require_mavsdk()
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    fleet = Fleet(tmp_path)
    try:
        for i, sysid in enumerate(fleet.sysids):
            config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
            async with Mavsdk(config) as sdk:
                await sdk.add_any_connection(f"udpin://127.0.0.1:{fleet.sdk_base + i}")
                system = await sdk.first_autopilot(timeout_s=30.0)
                assert system is not None, f"MAVSDK found no autopilot on port {i}"
                assert await system.get_system_id() == sysid
        fleet.conn.close()  # the shared port, for MAVSDK now: every vehicle on it
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{fleet.port}")
            end = time.monotonic() + 30.0
            while await sdk.system_count() < 3 and time.monotonic() < end:
                await asyncio.sleep(0.1)
            ids = sorted([await system.get_system_id() for system in await sdk.get_systems()])
            assert ids == [1, 2, 3]
    finally:
        assert fleet.stop() == 0
