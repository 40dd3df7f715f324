"""Fence and rally points in files: QGroundControl's .plan geoFence / rallyPoints, the
YAML ``fence:`` / ``rally:`` sections, and their errors."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pymap3d
import pytest

from autopilot.mission.areas import (
    FenceCircle,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
)
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Home
from autopilot.mission.plan_file import read_plan_areas, write_plan
from autopilot.mission.yaml_dump import dump_mission
from autopilot.mission.yaml_file import load_mission

ROOT = Path(__file__).resolve().parent.parent
HOME = Home()
FENCE = Geofence(
    polygons=(FencePolygon(((-20.0, -20.0), (-20.0, 20.0), (20.0, 20.0), (20.0, -20.0))),
              FencePolygon(((5.0, 5.0), (8.0, 5.0), (8.0, 8.5)), inclusion=False)),
    circles=(FenceCircle(-10.0, 10.0, 3.5, inclusion=False), FenceCircle(0.0, 0.0, 60.0)),
    return_point=FenceReturnPoint(0.0, 5.0, 10.0))
RALLY = (RallyPoint(8.0, 0.0, 6.0), RallyPoint(-12.25, 3.5, 10.0))


def square():
    return load_mission(ROOT / "missions" / "square.yaml")


def test_plan_round_trip_of_mission_fence_and_rally(tmp_path):
    m = square()
    path = tmp_path / "sq.plan"
    write_plan(path, mission_to_mav_items(m, HOME, with_home_item=True), HOME,
               fence=FENCE, rally=RALLY)
    doc = json.loads(path.read_text())
    gf, rp = doc["geoFence"], doc["rallyPoints"]
    assert (gf["version"], rp["version"]) == (2, 2)
    assert [p["inclusion"] for p in gf["polygons"]] == [True, False]
    assert len(gf["polygons"][0]["polygon"]) == 4 and len(gf["polygons"][0]["polygon"][0]) == 2
    assert gf["circles"][0]["circle"]["radius"] == 3.5 and gf["circles"][0]["inclusion"] is False
    assert len(rp["points"]) == 2 and rp["points"][0][2] == 6.0
    back = load_any_mission(path)
    assert back.fence == FENCE and back.rally == RALLY
    assert read_plan_areas(path) == (FENCE, RALLY)
    assert [type(i) for i in back.items] == [type(i) for i in m.items]
    # and once more: the written file is a fixed point
    write_plan(tmp_path / "again.plan", mission_to_mav_items(back, HOME, with_home_item=True),
               HOME, fence=back.fence, rally=back.rally)
    assert json.loads((tmp_path / "again.plan").read_text())["geoFence"] == gf


# As QGroundControl 4 writes a plan with a fence and rally points (hand-written here).
QGC_PLAN = {
    "fileType": "Plan",
    "geoFence": {
        "circles": [{"circle": {"center": [47.3979, 8.5458], "radius": 15.5},
                     "inclusion": False, "version": 1}],
        "polygons": [{"inclusion": True, "polygon": [[47.3970, 8.5450], [47.3970, 8.5465],
                                                     [47.3985, 8.5465], [47.3985, 8.5450]],
                      "version": 1}],
        "version": 2,
    },
    "groundStation": "QGroundControl",
    "mission": {
        "cruiseSpeed": 15, "firmwareType": 3, "hoverSpeed": 5, "vehicleType": 2,
        "items": [
            {"autoContinue": True, "command": 22, "doJumpId": 1, "frame": 3,
             "params": [0, 0, 0, None, 0, 0, 5], "type": "SimpleItem"},
            {"autoContinue": True, "command": 16, "doJumpId": 2, "frame": 3,
             "params": [0, 0, 0, None, 47.3979, 8.5457, 5], "type": "SimpleItem"},
            {"autoContinue": True, "command": 20, "doJumpId": 3, "frame": 2,
             "params": [0, 0, 0, 0, 0, 0, 0], "type": "SimpleItem"},
        ],
        "plannedHomePosition": [HOME.lat_deg, HOME.lon_deg, HOME.alt_m],
        "version": 2,
    },
    "rallyPoints": {"points": [[47.3978, 8.5460, 12.0]], "version": 2},
    "version": 1,
}


def enu(lat: float, lon: float) -> tuple[float, float]:
    """(north, east) from home by pymap3d, on the home's tangent plane."""
    e, n, _u = pymap3d.geodetic2enu(lat, lon, HOME.alt_m, HOME.lat_deg, HOME.lon_deg,
                                    HOME.alt_m)
    return n, e


def test_reads_a_qgc_style_plan_literal(tmp_path):
    path = tmp_path / "qgc.plan"
    path.write_text(json.dumps(QGC_PLAN, indent=4))
    m = load_any_mission(path)
    (poly,) = m.fence.polygons
    assert poly.inclusion and len(poly.vertices) == 4
    for (n, e), (lat, lon) in zip(poly.vertices, QGC_PLAN["geoFence"]["polygons"][0]["polygon"],
                                  strict=True):
        want = enu(lat, lon)
        assert abs(n - want[0]) < 0.01 and abs(e - want[1]) < 0.01
    (c,) = m.fence.circles
    want = enu(47.3979, 8.5458)
    assert not c.inclusion and c.radius_m == 15.5
    assert abs(c.north_m - want[0]) < 0.01 and abs(c.east_m - want[1]) < 0.01
    (r,) = m.rally
    want = enu(47.3978, 8.5460)
    assert abs(r.north_m - want[0]) < 0.01 and abs(r.east_m - want[1]) < 0.01 and r.alt_m == 12


@pytest.mark.parametrize(("change", "words"), [
    (lambda d: d["geoFence"]["polygons"][0].update(polygon=[[47.397, 8.545], [47.398, 8.546]]),
     "geoFence: polygon 1: needs 3"),
    (lambda d: d["geoFence"]["polygons"][0]["polygon"][1].__setitem__(0, 91.0),
     "geoFence polygon 1 vertex 2: latitude must be between -90 and 90"),
    (lambda d: d["geoFence"]["circles"][0]["circle"].update(radius=-1),
     "geoFence: circle 1: radius must be > 0"),
    (lambda d: d["geoFence"].update(version=1), "geoFence: 'version' must be 2"),
    (lambda d: d["rallyPoints"]["points"].append([47.3, 8.5]),
     "rallyPoints point 2: must be [latitude, longitude, altitude]"),
    (lambda d: d["geoFence"]["circles"][0].update(inclusion="no"),
     "geoFence circle 1: 'inclusion' must be true or false"),
])
def test_bad_plan_fence_or_rally_is_a_clear_error(tmp_path, change, words):
    doc = json.loads(json.dumps(QGC_PLAN))
    change(doc)
    path = tmp_path / "bad.plan"
    path.write_text(json.dumps(doc))
    with pytest.raises(MissionFileError) as err:
        load_any_mission(path)
    assert str(err.value).startswith(f"{path}: ") and words in str(err.value)


# --------------------------------------------------------------------------- YAML


YAML_TEXT = """\
name: fenced
items:
  - takeoff: {z: 3}
  - rtl: {}
fence:
  polygons:
    - {vertices: [[-20, -20], [-20, 20], [20, 20], [20, -20]]}
    - {inclusion: false, vertices: [[5, 5], [8, 5], [8, 8.5]]}
  circles:
    - {x: -10, y: 10, radius_m: 3.5, inclusion: false}
    - {x: 0, y: 0, radius_m: 60}
  return_point: {x: 0, y: 5, z: 10}
rally:
  - {x: 8, y: 0, z: 6}
  - {x: -12.25, y: 3.5, z: 10}
"""


def test_yaml_fence_and_rally_parse_and_dump_round_trip(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text(YAML_TEXT)
    m = load_mission(path)
    assert m.fence == FENCE and m.rally == RALLY
    text = dump_mission(m)
    assert "fence:" in text and "rally:" in text
    (tmp_path / "g.yaml").write_text(text)
    assert load_mission(tmp_path / "g.yaml") == m
    # a mission without them writes neither section
    bare = dump_mission(replace(m, fence=None, rally=()))
    assert "fence:" not in bare and "rally:" not in bare


@pytest.mark.parametrize(("old", "new", "words"), [
    ("{vertices: [[-20, -20],", "{vertex: [[-20, -20],",
     "fence polygon 1: key 'vertex' is not allowed (allowed: vertices, inclusion, group); "
     "did you mean 'vertices'?"),
    ("[[5, 5], [8, 5], [8, 8.5]]", "[[5, 5], [8, 5]]", "fence: polygon 2: needs 3"),
    ("radius_m: 3.5", "radius_m: -3.5", "fence circle 1: key 'radius_m' must be > 0 m"),
    ("radius_m: 60}", "radius_m: 60, inclusion: maybe}",
     "fence circle 2: key 'inclusion' must be true or false"),
    ("{x: 8, y: 0, z: 6}", "{x: 8, y: 0}", "rally point 1: key 'z' is missing"),
    ("{x: 8, y: 0, z: 6}", "{x: 8, y: 0, z: .nan}", "rally point 1: key 'z' must be a finite"),
    ("  return_point:", "  return:", "fence: key 'return' is not allowed"),
    ("[8, 8.5]]}", "[8, 8.5, 1]]}", "fence polygon 2: key 'vertices': vertex 3 must be [x, y]"),
])
def test_yaml_errors_name_file_entry_and_key(tmp_path, old, new, words):
    assert old in YAML_TEXT
    path = tmp_path / "bad.yaml"
    path.write_text(YAML_TEXT.replace(old, new, 1))
    with pytest.raises(MissionFileError) as err:
        load_mission(path)
    assert str(err.value) == f"{path}: {words}" or (
        str(err.value).startswith(f"{path}: ") and words in str(err.value)), str(err.value)
