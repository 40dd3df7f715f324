"""Geofence and rally points and their MAVLink items (mission_type 1 and 2).

The model, geometry, breach checks and RTL destination are ``autopilot.mission.areas``;
local frame as the mission model: metres north/east of home, altitude above home (up).

MAVLink (mission_type 1, fence; 2, rally), as ArduPilot stores them:

- MAV_CMD_NAV_FENCE_RETURN_POINT (5000): x/y the return point (alt is ignored by Copter).
- MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION (5001) / _EXCLUSION (5002): one item per
  vertex, param1 the polygon's vertex count; consecutive vertices of one polygon.
  An inclusion polygon's param2 is its inclusion group (kept, not used).
- MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION (5003) / _EXCLUSION (5004): x/y the centre,
  param1 the radius (m).
- MAV_CMD_NAV_RALLY_POINT (5100): x/y/z a rally point (z above home in frame 3/6, AMSL in
  0/5).

``fence_from_mav_items`` / ``rally_from_mav_items`` validate a whole upload and raise
:class:`FenceError` (naming the item's seq) for anything the vehicle would not store:
a polygon of fewer than 3 vertices, vertex counts that disagree with param1, a
non-finite or out-of-range coordinate or radius, an unsupported command or frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.mission.areas import (
    MAX_VERTICES,
    FenceCircle,
    FenceError,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
)
from autopilot.mission.geo import deg_to_e7, e7_to_deg, global_to_local, local_to_global
from autopilot.mission.mav_frames import ABSOLUTE_FRAMES, FRAME_GLOBAL_RELATIVE_ALT, RELATIVE_FRAMES
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home

FENCE_TYPE, RALLY_TYPE = 1, 2
CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_POLYGON_INCLUSION = 5001
CMD_FENCE_POLYGON_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_RALLY_POINT = 5100
FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})


# --------------------------------------------------------------------------- MAVLink items


def _latlon(item: MavItem, seq: int, home: Home) -> tuple[float, float]:
    if item.frame not in ABSOLUTE_FRAMES + RELATIVE_FRAMES:
        raise FenceError(f"item {seq}: frame {item.frame} is not a global frame "
                         "(0, 3, 5 or 6)", seq)
    lat, lon = e7_to_deg(item.x), e7_to_deg(item.y)
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise FenceError(f"item {seq}: latitude/longitude out of range: {lat}, {lon}", seq)
    north, east = global_to_local(lat, lon, home)
    return round(north, 4) + 0.0, round(east, 4) + 0.0


def _finite(value: float, what: str, seq: int) -> float:
    if not math.isfinite(value):
        raise FenceError(f"item {seq}: {what} must be finite, got {value}", seq)
    return float(value)


def fence_from_mav_items(items: Sequence[MavItem], home: Home) -> Geofence:
    """The fence an upload describes; raises FenceError (and nothing is stored)."""
    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    ret: FenceReturnPoint | None = None
    i = 0
    while i < len(items):
        item = items[i]
        cmd = item.command
        if cmd not in FENCE_COMMANDS:
            raise FenceError(f"item {i}: command {cmd} is not a fence item "
                             "(5000-5004)", i)
        if cmd in (CMD_FENCE_POLYGON_INCLUSION, CMD_FENCE_POLYGON_EXCLUSION):
            count_f = _finite(item.param1, "param1 (vertex count)", i)
            count = int(count_f)
            if count != count_f or count < 3:
                raise FenceError(f"item {i}: a polygon needs at least 3 vertices, param1 "
                                 f"says {item.param1:g}", i)
            if count > MAX_VERTICES:
                raise FenceError(f"item {i}: at most {MAX_VERTICES} vertices per polygon, "
                                 f"param1 says {count}", i)
            vertices = []
            for k in range(count):
                j = i + k
                if j >= len(items) or items[j].command != cmd or items[j].param1 != item.param1:
                    raise FenceError(f"item {j}: polygon starting at item {i} has "
                                     f"{k} vertices, param1 says {count}", j)
                vertices.append(_latlon(items[j], j, home))
            polygons.append(FencePolygon(tuple(vertices), cmd == CMD_FENCE_POLYGON_INCLUSION,
                                         int(_finite(item.param2, "param2 (group)", i))
                                         if cmd == CMD_FENCE_POLYGON_INCLUSION else 0))
            i += count
            continue
        north, east = _latlon(item, i, home)
        if cmd == CMD_FENCE_RETURN_POINT:
            ret = FenceReturnPoint(north, east, _finite(item.z, "altitude z", i))
        else:
            radius = _finite(item.param1, "param1 (radius)", i)
            if radius <= 0.0:
                raise FenceError(f"item {i}: circle radius must be > 0 m, got {radius:g}", i)
            circles.append(FenceCircle(north, east, radius, cmd == CMD_FENCE_CIRCLE_INCLUSION))
        i += 1
    return Geofence(tuple(polygons), tuple(circles), ret)


def _item(seq: int, command: int, north_m: float, east_m: float, home: Home,
          mission_type: int, param1: float = 0.0, param2: float = 0.0, z: float = 0.0,
          ) -> MavItem:
    lat, lon = local_to_global(north_m, east_m, home)
    return MavItem(seq=seq, frame=FRAME_GLOBAL_RELATIVE_ALT, command=command, param1=param1,
                   param2=param2, x=deg_to_e7(lat), y=deg_to_e7(lon), z=z,
                   mission_type=mission_type)


def fence_to_mav_items(fence: Geofence, home: Home) -> list[MavItem]:
    """MISSION_ITEM_INT fields of a fence (mission_type 1, frame 3), seq from 0."""
    out: list[MavItem] = []
    if fence.return_point is not None:
        r = fence.return_point
        out.append(_item(len(out), CMD_FENCE_RETURN_POINT, r.north_m, r.east_m, home,
                         FENCE_TYPE, z=r.alt_m))
    for p in fence.polygons:
        cmd = CMD_FENCE_POLYGON_INCLUSION if p.inclusion else CMD_FENCE_POLYGON_EXCLUSION
        for north, east in p.vertices:
            out.append(_item(len(out), cmd, north, east, home, FENCE_TYPE,
                             param1=float(len(p.vertices)), param2=float(p.group)))
    for c in fence.circles:
        cmd = CMD_FENCE_CIRCLE_INCLUSION if c.inclusion else CMD_FENCE_CIRCLE_EXCLUSION
        out.append(_item(len(out), cmd, c.north_m, c.east_m, home, FENCE_TYPE,
                         param1=c.radius_m))
    return out


def rally_from_mav_items(items: Sequence[MavItem], home: Home) -> tuple[RallyPoint, ...]:
    """The rally points an upload describes; raises FenceError (and nothing is stored)."""
    points = []
    for i, item in enumerate(items):
        if item.command != CMD_RALLY_POINT:
            raise FenceError(f"item {i}: command {item.command} is not a rally point "
                             "(5100)", i)
        north, east = _latlon(item, i, home)
        z = _finite(item.z, "altitude z", i)
        alt = z - home.alt_m if item.frame in ABSOLUTE_FRAMES else z
        points.append(RallyPoint(north, east, round(alt, 4)))
    return tuple(points)


def rally_to_mav_items(points: Sequence[RallyPoint], home: Home) -> list[MavItem]:
    """MISSION_ITEM_INT fields of rally points (mission_type 2, frame 3), seq from 0."""
    return [_item(i, CMD_RALLY_POINT, p.north_m, p.east_m, home, RALLY_TYPE, z=p.alt_m)
            for i, p in enumerate(points)]
