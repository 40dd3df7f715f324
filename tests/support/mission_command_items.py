"""Mission items for the mission-command tests, as a ground station sends them: ``at`` a
local point (GLOBAL_RELATIVE_ALT_INT about ``HOME``) and position-less ``cmd`` items
(MAV_FRAME_MISSION)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.geo import deg_to_e7, local_to_global
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home

M = mavlink2
HOME = Home()
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MIS = M.MAV_FRAME_MISSION


def at(seq: int, command: int, north: float, east: float, alt: float, *params: float
       ) -> MavItem:
    """An item at a local point (m), in GLOBAL_RELATIVE_ALT_INT as QGroundControl sends."""
    lat, lon = local_to_global(north, east, HOME)
    p = list(params) + [0.0] * (4 - len(params))
    return MavItem(seq=seq, frame=REL, command=command, param1=p[0], param2=p[1],
                   param3=p[2], param4=p[3], x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt)


def cmd(seq: int, command: int, *params: float) -> MavItem:
    """A position-less command (MAV_FRAME_MISSION), params 1-7 (5, 6 as integers)."""
    p = list(params) + [0.0] * (7 - len(params))
    return MavItem(seq=seq, frame=MIS, command=command, param1=p[0], param2=p[1],
                   param3=p[2], param4=p[3], x=int(p[4]), y=int(p[5]), z=p[6])
