"""QGroundControl ``.plan`` (JSON) and ``QGC WPL 110`` (MAVProxy, Mission Planner) files.

Both readers return ``(items, home)`` with ``items`` as a vehicle holds them:
``items[0]`` is the home item (NAV_WAYPOINT, MAV_FRAME_GLOBAL, AMSL altitude, see
:func:`autopilot.mission.codec.is_home_item`), the mission follows from seq 1.
Both writers take the same shape; a leading home item is optional (it is rebuilt from
``home``).  Positions are MISSION_ITEM_INT style inside (degE7, metres * 1e4); the files
hold degrees and metres, and NaN in a file stands for INT32_MAX ("unset") in x/y.

A .plan's optional ``geoFence`` (polygons and circles with their ``inclusion`` flag, the
``breachReturn`` point) and ``rallyPoints`` sections (QGroundControl's format, version 2)
are read by ``read_plan_areas`` and written by ``write_plan``'s ``fence`` / ``rally``, as a
``Geofence`` and rally points in metres about the plan's home (``autopilot.mission.fence``,
whose ``check_fence`` / ``check_rally`` judge them).

``load_any_mission`` reads any of the three formats (YAML, .plan, WPL) into a Mission
(with the .plan's fence and rally points).
Errors are :class:`MissionFileError` naming the file and the item (``.plan``, counted
from 1 as QGroundControl numbers them) or the line (WPL).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from autopilot.files import write_atomic
from autopilot.mission.codec import (
    CMD_DO_CHANGE_SPEED,
    CMD_DO_JUMP,
    CMD_NAV_WAYPOINT,
    GLOBAL_FRAMES,
    INT32_MAX,
    LOCAL_FRAMES,
    MissionCodecError,
    home_item,
    is_home_item,
    mav_items_to_mission,
)
from autopilot.mission.fence import (
    FenceCircle,
    FenceError,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
    check_fence,
    check_rally,
)
from autopilot.mission.geo import deg_to_e7, e7_to_deg, global_to_local, local_to_global
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.yaml_file import MissionFileError, load_mission

PLAN_FIRMWARE_ARDUPILOT = 3
PLAN_VEHICLE_TRICOPTER = 15
WPL_HEADER = "QGC WPL 110"
YAML_SUFFIXES = (".yaml", ".yml")
PLAN_SUFFIXES = (".plan",)
WPL_SUFFIXES = (".waypoints", ".txt", ".wpl")


# --------------------------------------------------------------------------- x/y scaling


def _xy_from_file(frame: int, value: float) -> int:
    """A file's x or y (deg or m, NaN = unset) as the MISSION_ITEM_INT integer."""
    if math.isnan(value):
        return INT32_MAX
    if frame in GLOBAL_FRAMES:
        return deg_to_e7(value)
    if frame in LOCAL_FRAMES:
        return int(round(value * 1e4))
    return int(round(value))


def _xy_to_file(frame: int, value: int) -> float:
    """The MISSION_ITEM_INT x or y as the file's float (deg or m, NaN = unset)."""
    if value == INT32_MAX:
        return math.nan
    if frame in GLOBAL_FRAMES:
        return e7_to_deg(value)
    if frame in LOCAL_FRAMES:
        return value / 1e4
    return float(value)


def _strip_home(items: list[MavItem]) -> list[MavItem]:
    """The items after home, numbered as a vehicle numbers them (home = seq 0).

    Items without a home item (MAVSDK style, the first flown item at seq 0) move up by
    one, and so do their DO_JUMP targets, which count from that first item.
    """
    if items and is_home_item(items[0]):
        return list(items[1:])
    return [replace(item, seq=item.seq + 1,
                    param1=item.param1 + 1 if item.command == CMD_DO_JUMP else item.param1)
            for item in items]


def _with_home(home: Home, rest: list[MavItem], current: int = 1) -> list[MavItem]:
    """Home item at seq 0, ``rest`` renumbered from 1."""
    first = replace(home_item(home), current=current)
    return [first] + [replace(item, seq=k + 1) for k, item in enumerate(rest)]


def _check_latlon(fail: Any, lat: float, lon: float) -> None:
    if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
        raise fail(f"latitude must be between -90 and 90 degrees, got {lat}")
    if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
        raise fail(f"longitude must be between -180 and 180 degrees, got {lon}")


def _read_text(path: Path) -> str:
    source = str(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MissionFileError(f"{source}: file not found", source=source) from None
    except IsADirectoryError:
        raise MissionFileError(f"{source}: is a directory, not a file", source=source) from None
    except UnicodeDecodeError as exc:
        raise MissionFileError(f"{source}: not UTF-8 text (byte {exc.start})",
                               source=source) from None
    except OSError as exc:
        raise MissionFileError(f"{source}: cannot read: {exc.strerror}", source=source) from None


# --------------------------------------------------------------------------- .plan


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
        _check_latlon(fail, p[4], p[5])
    return MavItem(seq=number, frame=frame, command=obj["command"], current=0,
                   autocontinue=int(auto), param1=p[0], param2=p[1], param3=p[2],
                   param4=p[3], x=_xy_from_file(frame, p[4]), y=_xy_from_file(frame, p[5]),
                   z=p[6])


def _parse_plan(text: str, source: str) -> tuple[list[MavItem], Home]:
    items, home, _doc = _parse_plan_doc(text, source)
    return items, home


def _parse_plan_doc(text: str, source: str) -> tuple[list[MavItem], Home, dict]:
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
    _check_latlon(lambda t: fail(f"plannedHomePosition: {t}", "plannedHomePosition"),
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


def _plan_areas(doc: dict, origin: Home, source: str
                ) -> tuple[Geofence | None, tuple[RallyPoint, ...]]:
    """The ``geoFence`` and ``rallyPoints`` sections of a parsed .plan, in metres about
    ``origin`` (None / () where absent or empty)."""

    def fail(where: str, text: str, key: str) -> MissionFileError:
        return MissionFileError(f"{source}: {where}: {text}", source=source, key=key)

    def point(where: str, value: Any, key: str, n: int) -> list[float]:
        if not (isinstance(value, list) and len(value) == n and all(map(_is_number, value))):
            shape = "[latitude, longitude]" if n == 2 else "[latitude, longitude, altitude]"
            raise fail(where, f"must be {shape}, got {value!r}", key)
        _check_latlon(lambda t: fail(where, t, key), float(value[0]), float(value[1]))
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
    _items, file_home, doc = _parse_plan_doc(_read_text(Path(path)), str(path))
    return _plan_areas(doc, home or file_home, str(path))


def read_plan(path: str | Path) -> tuple[list[MavItem], Home]:
    """Read a QGroundControl .plan: (items with the home item at seq 0, planned home)."""
    return _parse_plan(_read_text(Path(path)), str(path))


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
    rest = _strip_home(items)

    def num(v: float) -> float | None:
        return None if math.isnan(v) else v

    entries = [
        {
            "autoContinue": bool(item.autocontinue),
            "command": item.command,
            "doJumpId": k + 1,
            "frame": item.frame,
            "params": [num(item.param1), num(item.param2), num(item.param3), num(item.param4),
                       num(_xy_to_file(item.frame, item.x)), num(_xy_to_file(item.frame, item.y)),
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


# --------------------------------------------------------------------------- QGC WPL


_WPL_INT_FIELDS = {0: "seq", 1: "current", 2: "frame", 3: "command", 11: "autocontinue"}
_WPL_FIELDS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "x/latitude", "y/longitude", "z/altitude", "autocontinue")


def _parse_wpl(text: str, source: str) -> tuple[list[MavItem], Home, dict[int, int]]:
    """(items with home at seq 0, home, seq -> line number) of QGC WPL text."""
    lines = text.splitlines()

    def fail(line_no: int | None, message: str) -> MissionFileError:
        where = f"{source}: line {line_no}: " if line_no else f"{source}: "
        return MissionFileError(where + message, source=source, item=line_no)

    header = lines[0].split() if lines else []
    if len(header) != 3 or header[:2] != ["QGC", "WPL"]:
        raise fail(1, f"not a QGC WPL file: the first line must be '{WPL_HEADER}'")
    if header[2] not in ("110", "120"):
        raise fail(1, f"WPL version {header[2]} is not supported (110, or 120 without home)")
    has_home_row = header[2] == "110"
    rows: list[MavItem] = []
    line_of: dict[int, int] = {}
    for line_no, raw in enumerate(lines[1:], start=2):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        if len(fields) != 12:
            raise fail(line_no, f"expected 12 tab-separated fields ({', '.join(_WPL_FIELDS)}), "
                                f"got {len(fields)}")
        values: list[float] = []
        for index, token in enumerate(fields):
            name = _WPL_FIELDS[index]
            try:
                if index in _WPL_INT_FIELDS:
                    values.append(int(token))
                else:
                    number = float(token)
                    values.append(math.nan if math.isnan(number) else number)
            except ValueError:
                kind = "an integer" if index in _WPL_INT_FIELDS else "a number"
                raise fail(line_no, f"field {index + 1} ({name}) must be {kind}, "
                                    f"got {token!r}") from None
        seq, current, frame, command = (int(v) for v in values[:4])
        if seq != len(rows):
            raise fail(line_no, f"seq {seq} out of order (expected {len(rows)})")
        if frame < 0 or command < 0:
            raise fail(line_no, "frame and command must be non-negative")
        x, y = values[8], values[9]
        if frame in GLOBAL_FRAMES and not (math.isnan(x) or math.isnan(y)):
            _check_latlon(lambda t, n=line_no: fail(n, t), x, y)
        if has_home_row and seq == 0 and command == 0:
            command = CMD_NAV_WAYPOINT  # Mission Planner writes its home row with command 0
        rows.append(MavItem(seq=seq, frame=frame, command=command, current=current,
                            autocontinue=int(values[11]), param1=values[4], param2=values[5],
                            param3=values[6], param4=values[7], x=_xy_from_file(frame, x),
                            y=_xy_from_file(frame, y), z=values[10]))
        line_of[seq] = line_no
    if has_home_row:
        if not rows:
            raise fail(None, "no home row (row 0) after the header")
        first, rest = rows[0], rows[1:]
        known = (first.frame in GLOBAL_FRAMES and first.x not in (0, INT32_MAX)
                 and first.y not in (0, INT32_MAX))
        home = (Home(e7_to_deg(first.x), e7_to_deg(first.y), first.z) if known
                else _guess_home(rest))
        current = first.current
    else:
        rest, home, current = rows, _guess_home(rows), 1
        line_of = {seq + 1: n for seq, n in line_of.items()}
    return _with_home(home, rest, current), home, line_of


def _guess_home(items: list[MavItem]) -> Home:
    """Home for a file that gives none: the first located item's lat/lon, altitude 0 AMSL."""
    for item in items:
        if item.frame in GLOBAL_FRAMES and item.x not in (0, INT32_MAX):
            return Home(e7_to_deg(item.x), e7_to_deg(item.y), 0.0)
    return Home()


def read_wpl(path: str | Path) -> tuple[list[MavItem], Home]:
    """Read a ``QGC WPL 110`` file: (items with the home item at seq 0, home from row 0).

    Row 0 is home (as MAVProxy, Mission Planner and QGroundControl write it).  When it is
    0, 0 (MAVProxy without a home) the first located item gives the lat/lon and the
    altitude is taken as 0 m AMSL; pass a home to :func:`load_any_mission` to override.
    """
    items, home, _lines = _parse_wpl(_read_text(Path(path)), str(path))
    return items, home


def _wpl_float(value: float) -> str:
    return "nan" if math.isnan(value) else repr(float(value))


def wpl_text(items: list[MavItem], home: Home) -> str:
    """``QGC WPL 110`` text: row 0 home (from ``home``), then the items from seq 1."""
    rows = [f"{WPL_HEADER}\n",
            "\t".join(["0", "1", "0", str(CMD_NAV_WAYPOINT), "0", "0", "0", "0",
                       repr(float(home.lat_deg)), repr(float(home.lon_deg)),
                       repr(float(home.alt_m)), "1"]) + "\n"]
    for k, item in enumerate(_strip_home(items)):
        x, y = _xy_to_file(item.frame, item.x), _xy_to_file(item.frame, item.y)
        if item.frame in GLOBAL_FRAMES:
            xs = "nan" if math.isnan(x) else f"{x:.7f}"
            ys = "nan" if math.isnan(y) else f"{y:.7f}"
        else:
            xs, ys = _wpl_float(x), _wpl_float(y)
        fields = [str(k + 1), str(item.current), str(item.frame), str(item.command),
                  _wpl_float(item.param1), _wpl_float(item.param2), _wpl_float(item.param3),
                  _wpl_float(item.param4), xs, ys, _wpl_float(item.z), str(item.autocontinue)]
        rows.append("\t".join(fields) + "\n")
    return "".join(rows)


def write_wpl(path: str | Path, items: list[MavItem], home: Home) -> None:
    """Write a ``QGC WPL 110`` file (tab separated, row 0 home)."""
    write_atomic(path, wpl_text(items, home))


# --------------------------------------------------------------------------- any format


def _sniff(path: Path, text: str) -> str:
    suffix = path.suffix.lower()
    if suffix in YAML_SUFFIXES:
        return "yaml"
    if suffix in PLAN_SUFFIXES:
        return "plan"
    if suffix in WPL_SUFFIXES:
        return "wpl"
    stripped = text.lstrip()
    if stripped.startswith("{"):
        return "plan"
    if stripped.startswith("QGC WPL"):
        return "wpl"
    return "yaml"


def load_any_mission(path: str | Path, home: Home | None = None) -> Mission:
    """Load a YAML mission, a QGroundControl .plan or a QGC WPL file as a Mission.

    The format comes from the extension (.yaml/.yml, .plan, .waypoints/.txt/.wpl) or,
    failing that, from the content.  ``home`` overrides the file's home as the origin
    for lat/lon (.plan and WPL only; YAML files are already local).  Raises
    MissionFileError naming the file and the item or line.
    """
    p = Path(path)
    source = str(path)
    text = _read_text(p)
    kind = _sniff(p, text)
    if kind == "yaml":
        return load_mission(p)
    doc: dict = {}
    if kind == "plan":
        items, file_home, doc = _parse_plan_doc(text, source)
        line_of: dict[int, int] = {}
    else:
        items, file_home, line_of = _parse_wpl(text, source)
    origin = home if home is not None else file_home
    try:
        mission = mav_items_to_mission(items, origin, name=p.stem)
    except MissionCodecError as exc:
        seq = exc.seq
        if kind == "plan":
            where = f"item {seq} ({exc.label})"
        else:
            where = f"line {line_of.get(seq, '?')} (seq {seq}, {exc.label})"
        raise MissionFileError(f"{source}: {where}: {exc.detail}", source=source,
                               item=seq) from None
    if not mission.items:
        raise MissionFileError(f"{source}: the mission has no items", source=source)
    label = "QGroundControl plan" if kind == "plan" else "QGC WPL file"
    fence, rally = _plan_areas(doc, origin, source) if kind == "plan" else (None, ())
    return replace(mission, description=f"imported from {label} {p.name}", source=source,
                   fence=fence, rally=rally)
