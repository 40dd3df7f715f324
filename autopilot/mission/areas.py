"""Geofence and rally points as the vehicle, the flyer and the files hold them: the
model, the geometry, the breach checks and the RTL destination (no MAVLink here: the
vehicle layer may use all of it; ``autopilot.mission.fence`` adds the MAVLink items, and
``autopilot.mission.items.rtl`` the RTL item that flies to a rally point).

Local frame as the mission model: metres north/east of home, altitude above home (up).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

MAX_VERTICES = 100


class FenceError(ValueError):
    """A fence or rally upload (or file section) the vehicle will not store.

    ``seq`` is the offending item's index in the upload (None for the whole upload).
    """

    def __init__(self, message: str, seq: int | None = None) -> None:
        super().__init__(message)
        self.seq = seq


@dataclass(frozen=True)
class FencePolygon:
    """A polygon fence: vertices (north_m, east_m) in order; inside allowed or forbidden."""

    vertices: tuple[tuple[float, float], ...]
    inclusion: bool = True
    group: int = 0  # inclusion group (param2 of 5001), kept for round trips


@dataclass(frozen=True)
class FenceCircle:
    """A circular fence of ``radius_m`` around (north_m, east_m)."""

    north_m: float
    east_m: float
    radius_m: float
    inclusion: bool = True


@dataclass(frozen=True)
class FenceReturnPoint:
    """Where a fence breach may send the vehicle (Copter ignores it; kept for round trips)."""

    north_m: float
    east_m: float
    alt_m: float = 0.0


@dataclass(frozen=True)
class Geofence:
    """The stored fence: its polygons, circles and optional return point."""

    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    return_point: FenceReturnPoint | None = None

    @property
    def empty(self) -> bool:
        """True when there is no polygon and no circle."""
        return not self.polygons and not self.circles


@dataclass(frozen=True)
class RallyPoint:
    """A rally point: metres north/east of home, altitude above home (m)."""

    north_m: float
    east_m: float
    alt_m: float


# --------------------------------------------------------------------------- geometry


def inside_polygon(north_m: float, east_m: float, vertices: Sequence[tuple[float, float]]
                   ) -> bool:
    """True when (north_m, east_m) is inside the polygon (even-odd rule)."""
    inside = False
    n = len(vertices)
    for i in range(n):
        (n1, e1), (n2, e2) = vertices[i], vertices[(i + 1) % n]
        if (e1 > east_m) != (e2 > east_m):
            cross_n = n1 + (east_m - e1) * (n2 - n1) / (e2 - e1)
            if north_m < cross_n:
                inside = not inside
    return inside


def distance_to_polygon_edge_m(north_m: float, east_m: float,
                               vertices: Sequence[tuple[float, float]]) -> float:
    """Shortest horizontal distance (m) from the point to the polygon's boundary."""
    best = math.inf
    n = len(vertices)
    for i in range(n):
        (n1, e1), (n2, e2) = vertices[i], vertices[(i + 1) % n]
        dn, de = n2 - n1, e2 - e1
        length2 = dn * dn + de * de
        t = 0.0 if length2 == 0.0 else max(0.0, min(1.0, ((north_m - n1) * dn
                                                           + (east_m - e1) * de) / length2))
        best = min(best, math.hypot(north_m - (n1 + t * dn), east_m - (e1 + t * de)))
    return best


# --------------------------------------------------------------------------- breaches

# FENCE_TYPE bits (ArduPilot's AC_FENCE_TYPE_*): the altitude ceiling, the FENCE_RADIUS
# circle around home, and the uploaded polygons and circles (ArduPilot's "polygon" fence
# covers every stored inclusion/exclusion area).
BREACH_ALT_MAX, BREACH_CIRCLE, BREACH_POLYGON = 1, 2, 4
FENCE_NAMES = {BREACH_ALT_MAX: "Max Alt", BREACH_CIRCLE: "Circle", BREACH_POLYGON: "Polygon"}
# FENCE_ACTION (ArduCopter): 0 report only, 1 RTL or land, 2 always land, 3 SmartRTL or
# RTL or land, 4 brake or land, 5 SmartRTL or land.  There is no SmartRTL or BRAKE
# recovery here, so 3 takes its RTL fallback and 4 and 5 their LAND fallback.
ACTION_REPORT, ACTION_RTL, ACTION_LAND = 0, 1, 2
_ACTION_FALLBACK = {0: ACTION_REPORT, 1: ACTION_RTL, 2: ACTION_LAND, 3: ACTION_RTL,
                    4: ACTION_LAND, 5: ACTION_LAND}


@dataclass(frozen=True)
class FenceSettings:
    """The FENCE_* parameters (ArduCopter's names and defaults; metres).

    ``enable`` FENCE_ENABLE (0/1); ``types`` FENCE_TYPE bits (1 altitude max, 2 circle
    of ``radius_m`` around home, 4 polygons and uploaded circles); ``action``
    FENCE_ACTION; ``alt_max_m`` FENCE_ALT_MAX (above home); ``radius_m`` FENCE_RADIUS;
    ``margin_m`` FENCE_MARGIN (RTL stays this far below the altitude ceiling).
    """

    enable: int = 0
    types: int = BREACH_ALT_MAX | BREACH_CIRCLE | BREACH_POLYGON
    action: int = ACTION_RTL
    alt_max_m: float = 100.0
    radius_m: float = 300.0
    margin_m: float = 2.0

    @property
    def recovery(self) -> int:
        """What a breach does: ACTION_REPORT, ACTION_RTL or ACTION_LAND."""
        return _ACTION_FALLBACK.get(int(self.action), ACTION_RTL)

    @property
    def rtl_ceiling_m(self) -> float | None:
        """Highest altitude (m above home) an RTL climbs to with the ceiling on."""
        if not self.enable or not self.types & BREACH_ALT_MAX:
            return None
        return max(self.alt_max_m - self.margin_m, 0.0)


@dataclass(frozen=True)
class RallySettings:
    """RALLY_LIMIT_KM (km; 0 no limit) and RALLY_INCL_HOME (ArduCopter's defaults)."""

    limit_km: float = 0.3
    include_home: bool = True


def breaches(north_m: float, east_m: float, alt_m: float, fence: Geofence | None,
             settings: FenceSettings, held: int = 0) -> int:
    """The fences breached at a position (FENCE_TYPE bits; 0 inside or fence disabled).

    Altitude above ``alt_max_m``; horizontal distance from home above ``radius_m``;
    outside any inclusion polygon or circle, or inside any exclusion one (all inclusion
    areas must hold, as ArduPilot's default FENCE_OPTIONS).  ``held`` are the fences
    breached at the previous check: they stay breached until the vehicle is back inside
    them by ``margin_m`` (hysteresis, so that hovering on a boundary is one breach).
    """
    if not settings.enable:
        return 0
    out = 0
    t = settings.types
    m = settings.margin_m

    def slack(bit: int) -> float:
        return m if held & bit else 0.0

    if t & BREACH_ALT_MAX and alt_m > settings.alt_max_m - slack(BREACH_ALT_MAX):
        out |= BREACH_ALT_MAX
    if t & BREACH_CIRCLE and math.hypot(north_m, east_m) > settings.radius_m - slack(
            BREACH_CIRCLE):
        out |= BREACH_CIRCLE
    if (t & BREACH_POLYGON and fence is not None
            and _outside_areas(north_m, east_m, fence, slack(BREACH_POLYGON))):
        out |= BREACH_POLYGON
    return out


def _outside_areas(north_m: float, east_m: float, fence: Geofence, margin_m: float) -> bool:
    """True if outside an inclusion area or inside an exclusion one, or within
    ``margin_m`` of such a boundary on the allowed side."""
    for p in fence.polygons:
        inside = inside_polygon(north_m, east_m, p.vertices)
        if inside != p.inclusion:
            return True
        if margin_m > 0 and distance_to_polygon_edge_m(north_m, east_m, p.vertices) < margin_m:
            return True
    for c in fence.circles:
        d = math.hypot(north_m - c.north_m, east_m - c.east_m)
        if (d <= c.radius_m) != c.inclusion:
            return True
        if margin_m > 0 and abs(d - c.radius_m) < margin_m:
            return True
    return False


class BreachWatch:
    """The fences breached at the last check, kept between checks so that ``breaches``'
    hysteresis applies and a breach counts once, when it begins (the vehicle's fence
    monitor and the offline flyer both watch with it)."""

    def __init__(self) -> None:
        self.breached = 0

    def check(self, north_m: float, east_m: float, alt_m: float, fence: Geofence | None,
              settings: FenceSettings) -> int:
        """The fences (FENCE_TYPE bits) newly breached at this position; 0 if none."""
        now = breaches(north_m, east_m, alt_m, fence, settings, self.breached)
        new = now & ~self.breached
        self.breached = now
        return new


def breach_message(mask: int) -> str:
    """ArduPilot's STATUSTEXT for new breaches: 'Max Alt fence breached'."""
    return f"{breach_text(mask)} breached"


def breach_text(mask: int) -> str:
    """ArduPilot's wording for breached fences: 'Max Alt fence', 'Circle and Polygon
    fences'."""
    names = [name for bit, name in FENCE_NAMES.items() if mask & bit]
    if not names:
        return ""
    joined = names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]
    return f"{joined} fence{'s' if len(names) > 1 else ''}"


def rtl_destination(north_m: float, east_m: float, rally: Sequence[RallyPoint],
                    settings: RallySettings) -> RallyPoint | None:
    """Where an RTL from (north_m, east_m) goes: a rally point, or None for home.

    AP_Rally's rule: take the nearest rally point (horizontal distance); home instead
    if that point is further than ``limit_km`` (> 0) and home is nearer, or if
    ``include_home`` is set and home is nearer.
    """
    if not rally:
        return None
    best = min(rally, key=lambda p: math.hypot(p.north_m - north_m, p.east_m - east_m))
    d_rally = math.hypot(best.north_m - north_m, best.east_m - east_m)
    d_home = math.hypot(north_m, east_m)
    if settings.limit_km > 0 and d_rally > settings.limit_km * 1000.0 and d_home < d_rally:
        return None
    if settings.include_home and d_home < d_rally:
        return None
    return best


# --------------------------------------------------------------------------- file checks


def check_fence(fence: Geofence) -> None:
    """Raise FenceError for a fence the vehicle would not store (what the file readers
    check): a polygon of fewer than 3 or more than MAX_VERTICES vertices, a non-finite
    coordinate, a circle radius that is not finite and > 0.  ``seq`` is the polygon's
    index, then the circle's (after the polygons)."""
    for i, p in enumerate(fence.polygons):
        if not 3 <= len(p.vertices) <= MAX_VERTICES:
            raise FenceError(f"polygon {i + 1}: needs 3 to {MAX_VERTICES} vertices, "
                             f"has {len(p.vertices)}", i)
        for k, (n, e) in enumerate(p.vertices):
            if not (math.isfinite(n) and math.isfinite(e)):
                raise FenceError(f"polygon {i + 1}: vertex {k + 1} is not finite", i)
    for j, c in enumerate(fence.circles):
        seq = len(fence.polygons) + j
        if not (math.isfinite(c.north_m) and math.isfinite(c.east_m)):
            raise FenceError(f"circle {j + 1}: centre is not finite", seq)
        if not (math.isfinite(c.radius_m) and c.radius_m > 0.0):
            raise FenceError(f"circle {j + 1}: radius must be > 0 m, got {c.radius_m:g}", seq)
    r = fence.return_point
    if r is not None and not all(math.isfinite(v) for v in (r.north_m, r.east_m, r.alt_m)):
        raise FenceError("return point is not finite")


def check_rally(points: Sequence[RallyPoint]) -> None:
    """Raise FenceError (``seq`` the point's index) for a non-finite rally point."""
    for i, p in enumerate(points):
        if not all(math.isfinite(v) for v in (p.north_m, p.east_m, p.alt_m)):
            raise FenceError(f"rally point {i + 1} is not finite", i)
