"""The fenced mission of the ground station's geofence tests (every kind of item, an
inclusion and an exclusion polygon, an exclusion circle, a return point and two rally
points), its home, and ``key`` to compare MAVLink items."""

from __future__ import annotations

from pathlib import Path

from autopilot.mission.areas import (
    FenceCircle,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
)
from autopilot.mission.items.command import Command
from autopilot.mission.items.condition_yaw import ConditionYaw
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.land import Land
from autopilot.mission.items.land_start import LandStart
from autopilot.mission.items.loiter_turns import LoiterTurns
from autopilot.mission.items.roi import SetRoi
from autopilot.mission.items.spline_waypoint import SplineWaypoint
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission

HOME = Home(47.397742, 8.545594, 488.0)


MISSIONS = Path(__file__).resolve().parents[2] / "missions"


FENCE = Geofence(
    polygons=(FencePolygon(((-20.0, -20.0), (-20.0, 20.0), (20.0, 20.0), (20.0, -20.0))),
              FencePolygon(((5.0, 5.0), (5.0, 8.0), (8.0, 8.0)), inclusion=False)),
    circles=(FenceCircle(0.0, 10.0, 3.0, inclusion=False),),
    return_point=FenceReturnPoint(1.0, 1.0, 5.0))


RALLY_POINTS = (RallyPoint(10.0, -10.0, 8.0), RallyPoint(-10.0, 12.0, 6.0))


ITEMS = (Takeoff(3.0), Waypoint(5.0, 0.0, 3.0), LoiterTurns(5.0, 0.0, 3.0, 2.0, 4.0),
         SplineWaypoint(5.0, 5.0, 3.0), ConditionYaw(90.0), SetRoi(0.0, 10.0, 1.0),
         Jump(1, 2), LandStart(), Command(183, (9.0, 1900.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
         Land())


MISSION = Mission("fenced", ITEMS, fence=FENCE, rally=RALLY_POINTS)


def key(item: MavItem) -> tuple:
    return (item.seq, item.command, item.frame, item.x, item.y, item.param1)
