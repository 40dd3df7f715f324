"""How long a mission may take: the time limit of offline and ground-station flights.

Shared by ``autopilot fly`` (``autopilot.flight.fly``) and ``gcs fly``; pure.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.mission.items.delay import Delay
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.lissajous import Lissajous
from autopilot.mission.items.loiter_turns import LoiterTurns
from autopilot.mission.items.spline_waypoint import SplineWaypoint
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Mission

CIRCLE_RATE_RAD_S = math.radians(20.0)
DEFAULT_CIRCLE_RADIUS_M = 10.0


def default_time_limit(mission: Mission) -> float:
    """A generous time limit (s): the nominal flight time times three, plus a minute.

    Nominal: climbs at 1 m/s plus 3 s, legs (and spline legs) at the mission's cruise
    speed plus their hold and 3 s, curves for their duration plus 10 s and a 10 m
    transit, loiter turns for their circles at the cruise speed (at most 20 deg/s) plus
    a transit of one radius, delays for their length, the items a jump repeats once per
    repeat (none for a jump for ever), anything else 30 s.
    """
    times: list[float] = []
    here = np.zeros(3)
    for item in mission.items:
        t = 30.0
        if isinstance(item, Takeoff):
            t = item.alt_m + 3.0
            here = np.array([here[0], here[1], item.alt_m])
        elif isinstance(item, Waypoint | SplineWaypoint):
            p = np.array([item.north_m, item.east_m, item.alt_m])
            t = float(np.linalg.norm(p - here)) / mission.speed_m_s + item.hold_s + 3.0
            here = p
        elif isinstance(item, Lissajous):
            t = item.duration_s + 10.0 + 10.0 / mission.speed_m_s
        elif isinstance(item, LoiterTurns):
            r = item.radius_m if item.radius_m > 0.0 else DEFAULT_CIRCLE_RADIUS_M
            speed = min(mission.speed_m_s, CIRCLE_RATE_RAD_S * r)
            t = 2.0 * math.pi * r * item.turns / speed + r / mission.speed_m_s + 10.0
        elif isinstance(item, Delay):
            t = item.seconds
        elif isinstance(item, Jump) and item.repeat > 0:
            t = item.repeat * sum(times[item.target:]) if item.target < len(times) else 0.0
        times.append(t)
    return 3.0 * sum(times) + 60.0
