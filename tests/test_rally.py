"""Rally points and fences flown offline (``autopilot fly``): where RTL lands, and a
breach answered with an RTL to the rally point, with the flight's tracking metrics."""

from __future__ import annotations

import json
import math

import numpy as np

from autopilot.cli.fly import main as fly_main
from autopilot.flight.closed_loop import LOG_POS
from autopilot.flight.flight import Flight
from autopilot.flight.fly import fly_mission
from autopilot.mission.areas import FencePolygon, Geofence, RallyPoint, RallySettings
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission


def out_and_back(rally: tuple[RallyPoint, ...], fence: Geofence | None = None) -> Mission:
    return Mission("rally", (Takeoff(3.0), Waypoint(5.0, 0.0, 3.0), ReturnToLaunch()),
                   fence=fence, rally=rally)


def landing(rec) -> np.ndarray:
    return rec.log[-1, LOG_POS:LOG_POS + 3]


def test_rtl_flown_offline_lands_at_the_nearest_rally_point_within_the_limit():
    # from (5, 0): rally (8, 0) is 3 m away (within RALLY_LIMIT_KM 0.004), (-20, 0) 25 m
    rally = (RallyPoint(-20.0, 0.0, 4.0), RallyPoint(8.0, 0.0, 4.0))
    rec = fly_mission(out_and_back(rally), Flight(plant="paper"),
                      rally_settings=RallySettings(0.004, False))
    assert rec.completed and rec.reason == "done" and rec.fence_breaches == []
    n, e, d = landing(rec)
    assert math.hypot(n - 8.0, e - 0.0) < 0.5 and abs(d) < 0.05
    m = rec.metrics()
    assert m["rms_error_m"] < 0.5 and math.isfinite(m["itae"])
    # it returned at the highest of RTL_ALT (5 m), its altitude (3 m), the point's (4 m)
    assert -rec.log[:, LOG_POS + 2].min() > 4.9


def test_rtl_flown_offline_lands_home_when_the_rally_point_is_beyond_the_limit():
    # from (5, 0): rally (12, 0) 7 m away > 4 m, home 5 m away and nearer
    rec = fly_mission(out_and_back((RallyPoint(12.0, 0.0, 4.0),)), Flight(plant="paper"),
                      rally_settings=RallySettings(0.004, False))
    assert rec.completed
    n, e, _d = landing(rec)
    assert math.hypot(n, e) < 0.5


FIELD = Geofence((FencePolygon(((-4.0, -4.0), (-4.0, 4.0), (4.0, 4.0), (4.0, -4.0))),))


def test_a_breach_in_an_offline_flight_is_reported_and_flies_rtl_to_the_rally_point():
    # the waypoint at 5 m north leaves the 8 m square; the rally point is inside it
    rally = (RallyPoint(2.0, 2.0, 3.0),)
    rec = fly_mission(out_and_back(rally, FIELD), Flight(plant="paper"),
                      rally_settings=RallySettings(0.3, False))
    assert [text for _t, text in rec.fence_breaches] == ["Polygon fence breached: RTL"]
    t_breach = rec.fence_breaches[0][0]
    # the breach time is when the logged position first left the square (one chunk)
    pos = rec.log[:, LOG_POS:LOG_POS + 3]
    first_out = rec.t_s[np.argmax(np.abs(pos[:, 0]) > 4.0)]
    assert first_out <= t_breach <= first_out + 0.5 + 1e-9
    assert not rec.completed and rec.reason.startswith("fence breach")
    n, e, d = landing(rec)
    assert math.hypot(n - 2.0, e - 2.0) < 0.5 and abs(d) < 0.05


def test_autopilot_fly_reports_the_breach(tmp_path, capsys):
    path = tmp_path / "fenced.yaml"
    path.write_text("""\
name: fenced
items:
  - takeoff: {z: 3}
  - waypoint: {x: 0, y: 0, z: 8}
  - land: {}
fence:
  circles:
    - {x: 0, y: 0, radius_m: 50}
rally:
  - {x: 1, y: 1, z: 3}
""")
    # inside the 50 m circle all along: no breach, completed
    code = fly_main([str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["fence_breaches"] == [] and out["completed"]
    # a 0.5 m circle around home and a waypoint 3 m out: breached, RTL to the rally point
    path.write_text(path.read_text().replace("radius_m: 50", "radius_m: 0.5")
                    .replace("x: 0, y: 0, z: 8", "x: 3, y: 0, z: 3"))
    code = fly_main([str(path), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and not out["completed"]
    assert [b["text"] for b in out["fence_breaches"]] == ["Polygon fence breached: RTL"]
