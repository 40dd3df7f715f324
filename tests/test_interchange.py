"""The .plan / QGC WPL interchange files: written and read back, sample files as
QGroundControl, MAVProxy and Mission Planner write them (tests/data), and the errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pymap3d
import pytest

from autopilot.mission.codec import is_home_item, mission_to_mav_items
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.change_speed import ChangeSpeed
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.land import Land
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Home
from autopilot.mission.plan_file import read_plan, write_plan
from autopilot.mission.wpl_file import read_wpl, write_wpl
from autopilot.mission.yaml_file import load_mission
from tests.support.mission_cases import (
    ALL_ITEMS,
    HOME,
    MISSIONS,
    WGS84,
    close_missions,
    same_items,
)

DATA = Path(__file__).resolve().parent / "data"


def test_plan_write_read_round_trip(tmp_path: Path) -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME, with_home_item=True)
    path = tmp_path / "all.plan"
    write_plan(path, items, HOME)
    doc = json.loads(path.read_text())
    assert (doc["fileType"], doc["version"]) == ("Plan", 1)
    mission = doc["mission"]
    assert (mission["version"], mission["firmwareType"], mission["vehicleType"]) == (2, 3, 15)
    assert mission["plannedHomePosition"] == [HOME.lat_deg, HOME.lon_deg, HOME.alt_m]
    assert len(mission["items"]) == len(items) - 1  # home lives in plannedHomePosition
    first_wp = mission["items"][3]
    assert first_wp["type"] == "SimpleItem" and first_wp["doJumpId"] == 4
    assert first_wp["params"][3] is None and len(first_wp["params"]) == 7  # NaN -> null
    assert first_wp["autoContinue"] is True
    back, home = read_plan(path)
    assert home == HOME and same_items(back, items)
    # without a home item the same file comes out
    write_plan(tmp_path / "b.plan", items[1:], HOME)
    assert (tmp_path / "b.plan").read_text() == path.read_text()


def test_wpl_write_read_round_trip(tmp_path: Path) -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME, "local", with_home_item=True)
    items += mission_to_mav_items(ALL_ITEMS, HOME, "global")  # both kinds of x/y
    items = [replace(i, seq=k) for k, i in enumerate(items)]
    path = tmp_path / "all.waypoints"
    write_wpl(path, items, HOME)
    lines = path.read_text().splitlines()
    assert lines[0] == "QGC WPL 110"
    assert lines[1].split("\t") == ["0", "1", "0", "16", "0", "0", "0", "0",
                                    "47.397742", "8.545594", "488.0", "1"]
    assert all(len(line.split("\t")) == 12 for line in lines[1:])
    back, home = read_wpl(path)
    assert home == HOME and same_items(back, items)


def ned_from_home(lat: float, lon: float, home: Home) -> tuple[float, float]:
    """pymap3d's north/east (m) of a point at home's height: the independent oracle."""
    n, e, _d = pymap3d.geodetic2ned(lat, lon, home.alt_m, home.lat_deg, home.lon_deg,
                                    home.alt_m, WGS84)
    return n, e


# The sample files in tests/data were written by hand in the formats those programs
# write (none of them comes from this code): MAVProxy's ``wp save`` (pymavlink mavwp:
# "%u\t%u\t%u\t%u\t%f..." and "# comment" lines), Mission Planner's (home row with
# its own precision, 8 decimals for params and lat/lon, 6 for altitude, CRLF) and
# QGroundControl's .plan (Qt's indented JSON, keys sorted, shortest doubles, null
# for NaN params).  degE7 (1.1 cm of latitude) bounds what survives a file: 6 mm.
DEGE7_M = 0.006


def test_mavproxy_written_wpl_loads() -> None:
    path = DATA / "mavproxy_zurich.txt"
    m = load_any_mission(path)
    assert m.home == HOME and m.name == "mavproxy_zurich" and m.source == str(path)
    takeoff, near, loiter, speed, local, delay, land, rtl = m.items
    assert takeoff == Takeoff(5.0)
    assert isinstance(near, Waypoint) and (near.hold_s, near.alt_m) == (2.0, 5.0)
    assert near.yaw_deg is None  # param4 nan: keep the yaw mode
    assert (near.north_m, near.east_m) == pytest.approx(
        ned_from_home(47.398191, 8.546187, HOME), abs=DEGE7_M)
    assert isinstance(loiter, Waypoint) and loiter.hold_s == 3.0
    assert loiter.alt_m == 2.5  # frame 0: 490.5 m AMSL, home at 488 m
    assert (loiter.north_m, loiter.east_m) == pytest.approx(
        ned_from_home(47.397826, 8.547033, HOME), abs=DEGE7_M)
    assert speed == ChangeSpeed(2.5)
    assert local == Waypoint(2.5, -1.0, 4.0, yaw_deg=0.0)  # frame 1: metres, z down
    assert delay == Delay(2.0)
    assert land == Land() and rtl == ReturnToLaunch()


def test_mission_planner_written_waypoints_load() -> None:
    m = load_any_mission(DATA / "missionplanner_canberra.waypoints")
    home = Home(-35.363262, 149.165237, 584.09)
    assert m.home == home
    takeoff, first, second, rtl = m.items
    assert takeoff == Takeoff(20.0) and rtl == ReturnToLaunch()
    assert (first.hold_s, first.alt_m, first.yaw_deg) == (3.0, 20.0, 0.0)
    assert (first.north_m, first.east_m) == pytest.approx(
        ned_from_home(-35.36154040, 149.16447530, home), abs=DEGE7_M)
    assert (second.north_m, second.east_m, second.alt_m) == pytest.approx(
        (*ned_from_home(-35.36006830, 149.16813710, home), 30.0), abs=DEGE7_M)


def test_mission_planner_home_row_command_0(tmp_path: Path) -> None:
    path = tmp_path / "mp.waypoints"
    path.write_text("QGC WPL 110\r\n0\t1\t0\t0\t0\t0\t0\t0\t-35.3632621\t149.1652374\t584.09\t1\r\n"
                    "1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t10\t1\r\n")
    items, home = read_wpl(path)
    assert home == Home(-35.3632621, 149.1652374, 584.09)
    assert is_home_item(items[0]) and items[1].command == 22
    assert load_any_mission(path).items == (Takeoff(10.0),)


def test_qgc_written_plan_loads() -> None:
    path = DATA / "qgc_zurich.plan"
    doc = json.loads(path.read_text())
    assert (doc["fileType"], doc["version"], doc["groundStation"]) == (
        "Plan", 1, "QGroundControl")
    m = load_any_mission(path)
    assert m.home == HOME and "QGroundControl plan" in m.description
    takeoff, speed, wp1, held, loiter, delay, far, land = m.items
    assert takeoff == Takeoff(10.0)  # its lat/lon are home's: a takeoff climbs in place
    assert speed == ChangeSpeed(3.5)
    points = [(item, entry["params"]) for item, entry in zip(
        m.items, doc["mission"]["items"], strict=True) if entry["command"] in (16, 19, 21)]
    for item, params in points:
        want = ned_from_home(params[4], params[5], HOME)
        assert (item.north_m, item.east_m) == pytest.approx(want, abs=DEGE7_M), item
    assert (wp1.alt_m, wp1.hold_s, wp1.yaw_deg) == (10.0, 0.0, None)  # null yaw
    assert (held.alt_m, held.hold_s, held.yaw_deg) == (15.5, 5.0, 90.0)
    assert isinstance(loiter, Waypoint) and (loiter.hold_s, loiter.yaw_deg) == (12.0, None)
    assert delay == Delay(7.0)
    assert far.alt_m == 40.0 and math.hypot(far.north_m, far.east_m) > 2600.0  # ~2.7 km
    assert isinstance(land, Land) and land.north_m == pytest.approx(2010.524, abs=DEGE7_M)


def test_load_any_mission_dispatch(tmp_path: Path) -> None:
    m = load_any_mission(MISSIONS / "square.yaml")
    assert m == load_mission(MISSIONS / "square.yaml")
    items = mission_to_mav_items(m, HOME, with_home_item=True)
    write_plan(tmp_path / "sq.json", items, HOME)   # unknown extension: sniffed as JSON
    write_wpl(tmp_path / "sq.mission", items, HOME)  # unknown extension: sniffed as WPL
    a, b = load_any_mission(tmp_path / "sq.json"), load_any_mission(tmp_path / "sq.mission")
    assert a.items == b.items and close_missions(a, m, tol_m=0.006)
    other = Home(47.0, 8.0, 400.0)
    moved = load_any_mission(tmp_path / "sq.json", home=other)
    assert moved.home == other and moved.items[1].north_m > 40000.0  # ~44 km north


@pytest.mark.parametrize(
    ("name", "text", "message"),
    [
        ("a.txt", "hello\n", r"a\.txt: line 1: not a QGC WPL file: the first line must be"),
        ("b.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t400\t1\n1\t0\t3\t22\t0\n",
         r"b\.waypoints: line 3: expected 12 tab-separated fields"),
        ("c.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t400\t1\n"
                        "1\t0\t3\t22\tx\t0\t0\t0\t0\t0\t5\t1\n",
         r"c\.waypoints: line 3: field 5 \(param1\) must be a number, got 'x'"),
        ("d.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t400\t1\n\n"
                        "1\t0\t3\t31\t0\t0\t0\t0\t47\t8\t5\t1\n",
         r"d\.waypoints: line 4 \(seq 1, MAV_CMD_NAV_LOITER_TO_ALT\): command 31 is not supp"),
        ("e.waypoints", "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47\t8\t400\t1\n"
                        "2\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5\t1\n",
         r"e\.waypoints: line 3: seq 2 out of order \(expected 1\)"),
        ("f.plan", "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {\"version\": 2, "
                   "\"firmwareType\": 3, \"plannedHomePosition\": [47, 8, 400], \"items\": ["
                   "{\"type\": \"SimpleItem\", \"command\": 22, \"frame\": 3, \"autoContinue\": "
                   "true, \"params\": [0, 0, 0, null, 0, 0, 5]}, {\"type\": \"ComplexItem\", "
                   "\"complexItemType\": \"survey\"}]}}",
         r"f\.plan: item 2: ComplexItem 'survey' is not supported"),
        ("g.plan", "{\"fileType\": \"Plan\", \"version\": 1, \"mission\": {\"version\": 2, "
                   "\"plannedHomePosition\": [47, 8, 400], \"items\": [{\"type\": \"SimpleItem"
                   "\", \"command\": 16, \"frame\": 3, \"params\": [0, 0, 0, 0, 47, 8, -1]}, "
                   "{\"type\": \"SimpleItem\", \"command\": 16, \"frame\": 3, "
                   "\"params\": [-3, 0, 0, 0, 47, 8, 5]}]}}",
         r"g\.plan: item 2 \(NAV_WAYPOINT\): hold time param1 must be >= 0 s, got -3"),
        ("h.plan", "{\"fileType\": \"Plan\", ", r"h\.plan: invalid JSON at line 1, column"),
        ("i.plan", "{\"fileType\": \"Mission\"}", r"i\.plan: 'fileType' must be \"Plan\""),
    ],
)
def test_interchange_errors_name_file_and_line_or_item(
    tmp_path: Path, name: str, text: str, message: str
) -> None:
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MissionFileError, match=message):
        load_any_mission(path)


def test_interchange_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match=r"nope\.plan: file not found"):
        load_any_mission(tmp_path / "nope.plan")
    with pytest.raises(MissionFileError, match=r"nope\.waypoints: file not found"):
        read_wpl(tmp_path / "nope.waypoints")


