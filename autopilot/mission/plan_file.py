"""QGroundControl ``.plan`` files (JSON, QGroundControl's format version 1, mission
version 2): read and write.

``read_plan`` returns ``(items, home)`` with the home item at seq 0 (``file_items``);
``write_plan`` takes the same shape, a leading home item optional (it is rebuilt from
``home``).  The optional ``geoFence`` (polygons and circles with their ``inclusion``
flag, the ``breachReturn`` point) and ``rallyPoints`` sections are read by
``read_plan_areas`` and written by ``write_plan``'s ``fence`` / ``rally``, as a
``Geofence`` and rally points in metres about the plan's home
(``autopilot.mission.areas``, whose ``check_fence`` / ``check_rally`` judge them).
Errors are :class:`MissionFileError` naming the file and the item (counted from 1 as
QGroundControl numbers them).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from autopilot.files import write_atomic
from autopilot.mission.areas import (
    FenceCircle,
    FenceError,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
    check_fence,
    check_rally,
)
from autopilot.mission.codec import home_item
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.file_items import (
    check_latlon,
    read_text,
    strip_home,
    xy_from_file,
    xy_to_file,
)
from autopilot.mission.geo import global_to_local, local_to_global
from autopilot.mission.items.change_speed import CMD_DO_CHANGE_SPEED
from autopilot.mission.mav_frames import GLOBAL_FRAMES
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home

PLAN_FIRMWARE_ARDUPILOT = 3
PLAN_VEHICLE_TRICOPTER = 15

def _plan_number(value: Any) -> float:
    """A .plan param: JSON number, or null for NaN (as QGroundControl writes it)."""
    if value is None:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(value)
    return float(value)


def _plan_item(source: str, number: int, obj: Any) -> MavItem:
    """The ``number``-th (from 1) entry of mission.items as a MavItem with seq ``number``."""

    def fail(text: str, key: str | None = None) -> MissionFileError:
        return MissionFileError(f"{source}: item {number}: {text}", source=source,
                                item=number, key=key)

    if not isinstance(obj, dict):
        raise fail("must be a JSON object")
    kind = obj.get("type")
    if kind == "ComplexItem":
        raise fail(f"ComplexItem '{obj.get('complexItemType', '?')}' is not supported "
                   "(only SimpleItem; expand surveys and patterns in QGroundControl first)",
                   key="type")
    if kind != "SimpleItem":
        raise fail(f"'type' must be \"SimpleItem\", got {kind!r}", key="type")
    for key in ("command", "frame"):
        if key not in obj:
            raise fail(f"key '{key}' is missing", key=key)
        if isinstance(obj[key], bool) or not isinstance(obj[key], int) or obj[key] < 0:
            raise fail(f"key '{key}' must be a non-negative integer, got {obj[key]!r}", key=key)
    params = obj.get("params")
    if not isinstance(params, list) or len(params) != 7:
        raise fail("key 'params' must be a list of 7 numbers (null for NaN)", key="params")
    try:
        p = [_plan_number(v) for v in params]
    except TypeError as exc:
        raise fail(f"key 'params' holds {exc.args[0]!r}, not a number or null",
                   key="params") from None
    auto = obj.get("autoContinue", True)
    if not isinstance(auto, bool):
        raise fail(f"key 'autoContinue' must be true or false, got {auto!r}",
                   key="autoContinue")
    frame = obj["frame"]
    if frame in GLOBAL_FRAMES and not (math.isnan(p[4]) or math.isnan(p[5])):
        check_latlon(fail, p[4], p[5])
    return MavItem(seq=number, frame=frame, command=obj["command"], current=0,
                   autocontinue=int(auto), param1=p[0], param2=p[1], param3=p[2],
                   param4=p[3], x=xy_from_file(frame, p[4]), y=xy_from_file(frame, p[5]),
                   z=p[6])


def _parse_plan(text: str, source: str) -> tuple[list[MavItem], Home]:
    items, home, _doc = parse_plan_doc(text, source)
    return items, home


def parse_plan_doc(text: str, source: str) -> tuple[list[MavItem], Home, dict]:
    """(items with home at seq 0, planned home, the parsed JSON object) of .plan text."""

    def fail(text: str, key: str | None = None) -> MissionFileError:
        return MissionFileError(f"{source}: {text}", source=source, key=key)

    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise fail(f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    if not isinstance(doc, dict):
        raise fail("a .plan file must hold a JSON object")
    if doc.get("fileType") != "Plan":
        raise fail(f"'fileType' must be \"Plan\", got {doc.get('fileType')!r}", key="fileType")
    if doc.get("version") != 1:
        raise fail(f"plan 'version' must be 1, got {doc.get('version')!r}", key="version")
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise fail("key 'mission' must be an object", key="mission")
    if mission.get("version") != 2:
        raise fail(f"mission 'version' must be 2 (QGroundControl 3.2 and later), "
                   f"got {mission.get('version')!r}", key="version")
    hp = mission.get("plannedHomePosition")
    if (not isinstance(hp, list) or len(hp) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in hp)):
        raise fail("mission 'plannedHomePosition' must be [latitude, longitude, altitude]",
                   key="plannedHomePosition")
    check_latlon(lambda t: fail(f"plannedHomePosition: {t}", "plannedHomePosition"),
                  float(hp[0]), float(hp[1]))
    home = Home(lat_deg=float(hp[0]), lon_deg=float(hp[1]), alt_m=float(hp[2]))
    entries = mission.get("items")
    if not isinstance(entries, list):
        raise fail("mission 'items' must be a list", key="items")
    rest = [_plan_item(source, k + 1, obj) for k, obj in enumerate(entries)]
    return [home_item(home)] + rest, home, doc


def _is_number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float))


def _local(v: float) -> float:
    """A local coordinate (m) as fence.py keeps them: 0.1 mm, no negative zero."""
    return round(v, 4) + 0.0


def plan_areas(doc: dict, origin: Home, source: str
                ) -> tuple[Geofence | None, tuple[RallyPoint, ...]]:
    """The ``geoFence`` and ``rallyPoints`` sections of a parsed .plan, in metres about
    ``origin`` (None / () where absent or empty)."""

    def fail(where: str, text: str, key: str) -> MissionFileError:
        return MissionFileError(f"{source}: {where}: {text}", source=source, key=key)

    def point(where: str, value: Any, key: str, n: int) -> list[float]:
        if not (isinstance(value, list) and len(value) == n and all(map(_is_number, value))):
            shape = "[latitude, longitude]" if n == 2 else "[latitude, longitude, altitude]"
            raise fail(where, f"must be {shape}, got {value!r}", key)
        check_latlon(lambda t: fail(where, t, key), float(value[0]), float(value[1]))
        if n == 3 and not math.isfinite(value[2]):
            raise fail(where, "altitude must be finite", key)
        return [float(v) for v in value]

    def local(lat: float, lon: float) -> tuple[float, float]:
        n, e = global_to_local(lat, lon, origin)
        return _local(n), _local(e)

    def section(key: str) -> dict | None:
        sec = doc.get(key)
        if sec is None:
            return None
        if not isinstance(sec, dict):
            raise fail(key, "must be an object", key)
        if sec.get("version") != 2:
            raise fail(key, f"'version' must be 2, got {sec.get('version')!r}", key)
        return sec

    def entries(sec: dict, key: str, name: str) -> list:
        value = sec.get(name, [])
        if not isinstance(value, list):
            raise fail(key, f"'{name}' must be a list", key)
        return value

    def inclusion(where: str, obj: dict) -> bool:
        inc = obj.get("inclusion", True)
        if not isinstance(inc, bool):
            raise fail(where, f"'inclusion' must be true or false, got {inc!r}", "geoFence")
        return inc

    fence = None
    sec = section("geoFence")
    if sec is not None:
        polygons, circles = [], []
        for i, obj in enumerate(entries(sec, "geoFence", "polygons")):
            where = f"geoFence polygon {i + 1}"
            if not isinstance(obj, dict) or not isinstance(obj.get("polygon"), list):
                raise fail(where, "must be an object with a 'polygon' list", "geoFence")
            verts = tuple(local(*point(f"{where} vertex {k + 1}", v, "geoFence", 2))
                          for k, v in enumerate(obj["polygon"]))
            polygons.append(FencePolygon(verts, inclusion(where, obj)))
        for i, obj in enumerate(entries(sec, "geoFence", "circles")):
            where = f"geoFence circle {i + 1}"
            c = obj.get("circle") if isinstance(obj, dict) else None
            if not isinstance(c, dict) or not _is_number(c.get("radius")):
                raise fail(where, "must be an object with 'circle': {'center': [latitude, "
                           "longitude], 'radius': metres}", "geoFence")
            n, e = local(*point(where + " center", c.get("center"), "geoFence", 2))
            circles.append(FenceCircle(n, e, float(c["radius"]), inclusion(where, obj)))
        ret = None
        if sec.get("breachReturn") is not None:
            lat, lon, alt = point("geoFence breachReturn", sec["breachReturn"], "geoFence", 3)
            ret = FenceReturnPoint(*local(lat, lon), alt)
        fence = Geofence(tuple(polygons), tuple(circles), ret)
        try:
            check_fence(fence)
        except FenceError as exc:
            raise fail("geoFence", str(exc), "geoFence") from None
        if fence.empty and ret is None:
            fence = None
    rally: tuple[RallyPoint, ...] = ()
    sec = section("rallyPoints")
    if sec is not None:
        points = [point(f"rallyPoints point {i + 1}", v, "rallyPoints", 3)
                  for i, v in enumerate(entries(sec, "rallyPoints", "points"))]
        rally = tuple(RallyPoint(*local(lat, lon), alt) for lat, lon, alt in points)
        try:
            check_rally(rally)
        except FenceError as exc:
            raise fail("rallyPoints", str(exc), "rallyPoints") from None
    return fence, rally


def read_plan_areas(path: str | Path, home: Home | None = None
                    ) -> tuple[Geofence | None, tuple[RallyPoint, ...]]:
    """The geofence and rally points of a .plan, in metres about ``home`` (default: the
    plan's planned home)."""
    _items, file_home, doc = parse_plan_doc(read_text(Path(path)), str(path))
    return plan_areas(doc, home or file_home, str(path))


def read_plan(path: str | Path) -> tuple[list[MavItem], Home]:
    """Read a QGroundControl .plan: (items with the home item at seq 0, planned home)."""
    return _parse_plan(read_text(Path(path)), str(path))


def _first_speed(items: list[MavItem], default: float = 1.0) -> float:
    for item in items:
        if item.command == CMD_DO_CHANGE_SPEED and math.isfinite(item.param2) and item.param2 > 0:
            return item.param2
    return default


def _geofence_json(fence: Geofence | None, home: Home) -> dict:
    """QGroundControl's geoFence section (version 2) for ``fence`` about ``home``."""
    out: dict[str, Any] = {"circles": [], "polygons": [], "version": 2}
    if fence is None:
        return out
    for c in fence.circles:
        center = list(local_to_global(c.north_m, c.east_m, home))
        out["circles"].append({"circle": {"center": center, "radius": c.radius_m},
                               "inclusion": c.inclusion, "version": 1})
    for p in fence.polygons:
        vertices = [list(local_to_global(n, e, home)) for n, e in p.vertices]
        out["polygons"].append({"inclusion": p.inclusion, "polygon": vertices, "version": 1})
    if fence.return_point is not None:
        r = fence.return_point
        out["breachReturn"] = [*local_to_global(r.north_m, r.east_m, home), r.alt_m]
    return out


def plan_text(items: list[MavItem], home: Home, fence: Geofence | None = None,
              rally: tuple[RallyPoint, ...] = ()) -> str:
    """The .plan JSON text for ``items`` (a leading home item is replaced by ``home``),
    with ``fence`` and ``rally`` (metres about ``home``) as its geoFence and rallyPoints."""
    rest = strip_home(items)

    def num(v: float) -> float | None:
        return None if math.isnan(v) else v

    entries = [
        {
            "autoContinue": bool(item.autocontinue),
            "command": item.command,
            "doJumpId": k + 1,
            "frame": item.frame,
            "params": [num(item.param1), num(item.param2), num(item.param3), num(item.param4),
                       num(xy_to_file(item.frame, item.x)), num(xy_to_file(item.frame, item.y)),
                       num(item.z)],
            "type": "SimpleItem",
        }
        for k, item in enumerate(rest)
    ]
    speed = _first_speed(rest)
    doc = {
        "fileType": "Plan",
        "geoFence": _geofence_json(fence, home),
        "groundStation": "tricopter-gcs",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": PLAN_FIRMWARE_ARDUPILOT,
            "hoverSpeed": speed,
            "items": entries,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
            "vehicleType": PLAN_VEHICLE_TRICOPTER,
            "version": 2,
        },
        "rallyPoints": {"points": [[*local_to_global(p.north_m, p.east_m, home), p.alt_m]
                                   for p in rally], "version": 2},
        "version": 1,
    }
    return json.dumps(doc, indent=4, allow_nan=False) + "\n"


def write_plan(path: str | Path, items: list[MavItem], home: Home,
               fence: Geofence | None = None, rally: tuple[RallyPoint, ...] = ()) -> None:
    """Write a QGroundControl .plan (firmwareType 3 ArduPilot, vehicleType 15 tricopter),
    with the geofence and rally points (metres about ``home``) if given."""
    write_atomic(path, plan_text(items, home, fence, tuple(rally)))

