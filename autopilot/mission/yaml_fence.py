"""The ``fence:`` and ``rally:`` sections of YAML mission files (read and written).

Positions are the file's axes: ``x`` north, ``y`` east (m from home), ``z`` altitude
above home (m); documented in ``missions/README.md``::

    fence:
      polygons:
        - {inclusion: true, vertices: [[-20, -20], [-20, 20], [20, 20], [20, -20]]}
      circles:
        - {x: 10, y: 10, radius_m: 5, inclusion: false}
      return_point: {x: 0, y: 5, z: 10}
    rally:
      - {x: 8, y: 0, z: 6}

``inclusion`` defaults to true; a polygon needs 3 or more vertices
(``autopilot.mission.areas.check_fence`` judges the whole fence, as for a MAVLink upload
or a .plan).  Errors are ``MissionFileError`` naming the file, the section entry and the
key, e.g. ``m.yaml: fence polygon 2: key 'vertex' is not allowed (...)``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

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
from autopilot.mission.model import Mission
from autopilot.mission.yaml_check import (
    Place,
    check_keys,
    describe,
    read_bool,
    read_number,
    read_positive,
    read_whole,
)
from autopilot.mission.yaml_text import FlowMap, FlowSeq

FENCE_KEYS = ("polygons", "circles", "return_point")
POLYGON_KEYS = ("vertices", "inclusion", "group")
CIRCLE_KEYS = ("x", "y", "radius_m", "inclusion")
POINT_KEYS = ("x", "y", "z")


def _mapping(ctx: Place, value: Any, example: str) -> Mapping:
    if not isinstance(value, dict):
        raise ctx.fail(f"must be a mapping, e.g. '{example}', got {describe(value)}")
    return value


def _list(ctx: Place, value: Any, key: str) -> list:
    if not isinstance(value, list):
        raise ctx.fail(f"key '{key}' must be a list, got {describe(value)}", key=key)
    return value


def _vertex(ctx: Place, k: int, value: Any) -> tuple[float, float]:
    ok = (isinstance(value, list) and len(value) == 2
          and all(not isinstance(v, bool) and isinstance(v, (int, float)) for v in value))
    if not ok:
        raise ctx.fail(f"key 'vertices': vertex {k} must be [x, y] (metres north, east), "
                       f"got {describe(value)}", key="vertices")
    return float(value[0]), float(value[1])


def parse_fence(source: str, value: Any) -> Geofence | None:
    """The ``fence:`` section (None when it holds nothing)."""
    ctx = Place(source, section="fence")
    data = _mapping(ctx, {} if value is None else value, "{polygons: [...], circles: [...]}")
    check_keys(ctx, data, FENCE_KEYS)
    polygons = []
    for i, entry in enumerate(_list(ctx, data.get("polygons", []), "polygons")):
        pctx = Place(source, section=f"fence polygon {i + 1}")
        p = _mapping(pctx, entry, "{vertices: [[0, 0], [10, 0], [0, 10]]}")
        check_keys(pctx, p, POLYGON_KEYS)
        if "vertices" not in p:
            raise pctx.fail("key 'vertices' is missing (it is required)", key="vertices")
        verts = tuple(_vertex(pctx, k + 1, v)
                      for k, v in enumerate(_list(pctx, p["vertices"], "vertices")))
        polygons.append(FencePolygon(verts, read_bool(pctx, p, "inclusion", True),
                                     read_whole(pctx, p, "group", minimum=0)))
    circles = []
    for i, entry in enumerate(_list(ctx, data.get("circles", []), "circles")):
        cctx = Place(source, section=f"fence circle {i + 1}")
        c = _mapping(cctx, entry, "{x: 0, y: 0, radius_m: 50}")
        check_keys(cctx, c, CIRCLE_KEYS)
        circles.append(FenceCircle(read_number(cctx, c, "x", required=True),
                                   read_number(cctx, c, "y", required=True),
                                   read_positive(cctx, c, "radius_m", "m", required=True),
                                   read_bool(cctx, c, "inclusion", True)))
    ret = None
    if data.get("return_point") is not None:
        rctx = Place(source, section="fence return_point")
        r = _mapping(rctx, data["return_point"], "{x: 0, y: 0, z: 10}")
        check_keys(rctx, r, POINT_KEYS)
        ret = FenceReturnPoint(read_number(rctx, r, "x", required=True),
                               read_number(rctx, r, "y", required=True),
                               read_number(rctx, r, "z", default=0.0))
    fence = Geofence(tuple(polygons), tuple(circles), ret)
    try:
        check_fence(fence)
    except FenceError as exc:
        raise ctx.fail(str(exc)) from None
    return None if fence.empty and ret is None else fence


def parse_rally(source: str, value: Any) -> tuple[RallyPoint, ...]:
    """The ``rally:`` section: a list of points {x, y, z}."""
    ctx = Place(source, section="rally")
    points = []
    for i, entry in enumerate(_list(ctx, [] if value is None else value, "rally")):
        pctx = Place(source, section=f"rally point {i + 1}")
        p = _mapping(pctx, entry, "{x: 8, y: 0, z: 6}")
        check_keys(pctx, p, POINT_KEYS)
        points.append(RallyPoint(read_number(pctx, p, "x", required=True),
                                 read_number(pctx, p, "y", required=True),
                                 read_number(pctx, p, "z", required=True)))
    check_rally(points)  # finite already; kept as the one rule set
    return tuple(points)


def parse_areas(data: Mapping, source: str) -> dict[str, Any]:
    """Mission fields (``fence``, ``rally``) of a mission file's top-level mapping."""
    out: dict[str, Any] = {}
    if "fence" in data:
        out["fence"] = parse_fence(source, data["fence"])
    if "rally" in data:
        out["rally"] = parse_rally(source, data["rally"])
    return out


# --------------------------------------------------------------------------- writing


def dump_areas(mission: Mission) -> list[tuple[str, Any]]:
    """The top-level ``fence`` / ``rally`` entries to write for ``mission`` (none if it
    has neither)."""
    out: list[tuple[str, Any]] = []
    f = mission.fence
    if f is not None:
        sec: dict[str, Any] = {}
        if f.polygons:
            sec["polygons"] = [
                FlowMap([("inclusion", p.inclusion),
                         ("vertices", FlowSeq([FlowSeq([float(n), float(e)])
                                               for n, e in p.vertices]))]
                        + ([("group", float(p.group))] if p.group else []))
                for p in f.polygons]
        if f.circles:
            sec["circles"] = [
                FlowMap([("x", float(c.north_m)), ("y", float(c.east_m)),
                         ("radius_m", float(c.radius_m)), ("inclusion", c.inclusion)])
                for c in f.circles]
        if f.return_point is not None:
            r = f.return_point
            sec["return_point"] = FlowMap([("x", float(r.north_m)), ("y", float(r.east_m)),
                                           ("z", float(r.alt_m))])
        out.append(("fence", sec))
    if mission.rally:
        out.append(("rally", [FlowMap([("x", float(p.north_m)), ("y", float(p.east_m)),
                                       ("z", float(p.alt_m))])
                              for p in mission.rally]))
    return out
