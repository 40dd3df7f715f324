"""Live plot: top-down track over the planned path, and altitude over time (braille).

Fed with ``TrackPlot.Update`` (the active vehicle's Snapshot; replaceable),
``TrackPlot.Fleet`` (every vehicle's, a ``FleetEvent``; replaceable) and ``TrackPlot.SetPlan`` (the
planned path as (north, east, alt) vertices, and the mission's geofence and rally points:
``TrackPlot.SetPlan.of(mission)``). Inclusion fences (polygons, circles) are drawn solid
in ``FENCE_IN``, exclusion fences dashed in ``FENCE_OUT``, rally points as a ``+`` in
``RALLY``; the view holds them all. The top-down canvas is kept between
frames and only new track segments are drawn; it is rebuilt when the widget is resized
or the track leaves the view. It redraws on the app's repaint tick only.

With several vehicles, the active one is drawn as before (its track, target and a red
marker; its track starts over when the active vehicle changes), and every other one as a
white marker with its recent trail (``OTHER``), placed by its home relative to the active
vehicle's home (each vehicle's local frame is its own home's).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterable, Sequence

from rich.console import Group
from rich.text import Text
from textual.message import Message
from textual.widget import Widget

from autopilot.mission.areas import Geofence, RallyPoint
from autopilot.mission.geo import global_to_local
from autopilot.mission.model import Home, Mission
from gcs.files.mission_plan import planned_path
from gcs.link.events import FleetEvent
from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.widgets.base import Replaceable
from gcs.ui.widgets.braille import BrailleCanvas, Viewport

PLAN = "grey50"
TRACK = "green"
TARGET = "bold yellow"
VEHICLE = "bold red"
ALT = "cyan"
FENCE_IN = "magenta"
FENCE_OUT = "dark_orange"
RALLY = "bold bright_blue"
OTHER = "bold bright_white"
OTHER_TRAIL = 60
"""Recent positions kept of each other vehicle."""
ALT_WINDOW_S = 120.0
CIRCLE_SIDES = 48
"""Sides of the polygon a fence circle is drawn as."""
DASH = (4, 3)
"""An exclusion fence's dash: dots drawn, dots skipped."""


def fence_outlines(fence: Geofence | None) -> list[tuple[bool, list[tuple[float, float]]]]:
    """(inclusion, closed outline as (east_m, north_m) points) of every polygon and circle."""
    if fence is None:
        return []
    out = []
    for p in fence.polygons:
        ring = [(e, n) for n, e in p.vertices]
        out.append((p.inclusion, ring + ring[:1]))
    for c in fence.circles:
        ring = [(c.east_m + c.radius_m * math.sin(2 * math.pi * k / CIRCLE_SIDES),
                 c.north_m + c.radius_m * math.cos(2 * math.pi * k / CIRCLE_SIDES))
                for k in range(CIRCLE_SIDES + 1)]
        out.append((c.inclusion, ring))
    return out


def dashed(canvas: BrailleCanvas, view: Viewport, points: Iterable[tuple[float, float]],
           style: str, dash: tuple[int, int] = DASH) -> None:
    """World points joined by a dashed line (the dash pattern runs on across vertices)."""
    on, period = dash[0], dash[0] + dash[1]
    last: tuple[int, int] | None = None
    k = 0
    for x, y in points:
        p = view.to_dot(x, y)
        if last is not None:
            steps = max(abs(p[0] - last[0]), abs(p[1] - last[1]), 1)
            for i in range(steps):
                if k % period < on:
                    canvas.dot(round(last[0] + (p[0] - last[0]) * i / steps),
                               round(last[1] + (p[1] - last[1]) * i / steps), style)
                k += 1
        last = p


def plus(canvas: BrailleCanvas, x: int, y: int, style: str, arm: int = 2) -> None:
    """A ``+`` of dots centred on dot (x, y): a rally point's glyph."""
    for d in range(-arm, arm + 1):
        canvas.dot(x + d, y, style)
        canvas.dot(x, y + d, style)


class TrackPlot(Widget):
    """Top-down track (east right, north up, equal scale) and altitude strip."""

    class Update(Replaceable):
        """The latest snapshot (position, target, vehicle time)."""

        def __init__(self, snapshot: Snapshot) -> None:
            super().__init__()
            self.snapshot = snapshot

    class Fleet(Replaceable):
        """Every vehicle's latest snapshot and the active sysid."""

        def __init__(self, fleet: FleetEvent) -> None:
            super().__init__()
            self.fleet = fleet

    class SetPlan(Message):
        """A new planned path: (north_m, east_m, alt_m) vertices, with the mission's fence
        and rally points (none by default)."""

        def __init__(self, path: list[tuple[float, float, float]],
                     fence: Geofence | None = None, rally: Sequence[RallyPoint] = ()) -> None:
            super().__init__()
            self.path = path
            self.fence = fence
            self.rally = tuple(rally)

        @classmethod
        def of(cls, mission: Mission) -> TrackPlot.SetPlan:
            """The planned path, fence and rally points of ``mission``."""
            return cls(planned_path(mission), mission.fence, mission.rally)

    def __init__(self, *, id: str | None = None, history: int = 5000) -> None:  # noqa: A002
        super().__init__(id=id)
        self.border_title = "Track (top-down) and altitude"
        self.plan: list[tuple[float, float, float]] = []
        self.fence: Geofence | None = None
        self.rally: tuple[RallyPoint, ...] = ()
        self.track: deque[tuple[float, float, float, float, float]] = deque(maxlen=history)
        self.snapshot = Snapshot()
        self.frames = 0
        self._dirty = True
        self._canvas: BrailleCanvas | None = None
        self._view: Viewport | None = None
        self._drawn = 0  # points appended when the canvas was last drawn
        self._appended = 0
        self._key: tuple | None = None
        self.others: dict[int, deque[tuple[float, float]]] = {}  # sysid -> (east, north)
        self.active_sysid: int | None = None

    def repaint(self) -> None:
        """Redraw if anything changed (called by the app's repaint tick)."""
        if self._dirty:
            self._dirty = False
            self.refresh()

    def clear_track(self) -> None:
        self.track.clear()
        self._canvas = None
        self._dirty = True

    def on_track_plot_update(self, message: TrackPlot.Update) -> None:
        message.stop()
        snap = message.snapshot
        if snap.sysid is not None and self.snapshot.sysid not in (None, snap.sysid):
            self.clear_track()  # another vehicle is active: its own track
        self.snapshot = snap
        if snap.pos_ned is not None and snap.vehicle_time_s is not None:
            n, e, d = snap.pos_ned
            t = snap.vehicle_time_s
            tgt = -snap.target_ned[2] if snap.target_ned is not None else float("nan")
            last = self.track[-1] if self.track else None
            if last is not None and t < last[0] - 1.0:
                self.clear_track()  # the vehicle restarted
                last = None
            if last is None or abs(n - last[1]) + abs(e - last[2]) + abs(-d - last[3]) > 0.02 \
                    or t - last[0] > 0.5:
                self.track.append((t, n, e, -d, tgt))
                self._appended += 1
        self._dirty = True

    def on_track_plot_fleet(self, message: TrackPlot.Fleet) -> None:
        message.stop()
        fleet = message.fleet
        self.active_sysid = fleet.active
        base = next((s.home for s in fleet.snapshots if s.sysid == fleet.active), None)
        origin = Home(*base) if base is not None else None
        seen = set()
        for snap in fleet.snapshots:
            if snap.sysid is None or snap.sysid == fleet.active or snap.pos_ned is None:
                continue
            seen.add(snap.sysid)
            north, east = snap.pos_ned[0], snap.pos_ned[1]
            if origin is not None and snap.home is not None and snap.home != base:
                dn, de = global_to_local(snap.home[0], snap.home[1], origin)
                north, east = north + dn, east + de
            trail = self.others.setdefault(snap.sysid, deque(maxlen=OTHER_TRAIL))
            if not trail or abs(trail[-1][0] - east) + abs(trail[-1][1] - north) > 0.05:
                trail.append((east, north))
        for sysid in list(self.others):
            if sysid not in seen:
                del self.others[sysid]
        self._dirty = True

    def on_track_plot_set_plan(self, message: TrackPlot.SetPlan) -> None:
        message.stop()
        self.plan = list(message.path)
        self.fence, self.rally = message.fence, message.rally
        self._canvas = None
        self._dirty = True

    # ---- drawing -------------------------------------------------------------------

    def _fit(self, cols: int, rows: int) -> Viewport:
        outline = [pt for _inc, ring in fence_outlines(self.fence) for pt in ring]
        xs = ([p[1] for p in self.plan] + [p[2] for p in self.track] + [e for e, _n in outline]
              + [r.east_m for r in self.rally])
        ys = ([p[0] for p in self.plan] + [p[1] for p in self.track] + [n for _e, n in outline]
              + [r.north_m for r in self.rally])
        for trail in self.others.values():
            xs += [e for e, _n in trail]
            ys += [n for _e, n in trail]
        return Viewport.fit(xs, ys, 2 * cols, 4 * rows, margin=0.12, equal=True, min_span=4.0)

    def _top_down(self, cols: int, rows: int) -> BrailleCanvas:
        key = (cols, rows)
        canvas, view = self._canvas, self._view
        if canvas is not None and self.track and view is not None:
            _t, n, e, _a, _g = self.track[-1]
            if not view.contains(e, n):
                canvas = None
        if canvas is not None and view is not None and any(
                not view.contains(*trail[-1]) for trail in self.others.values() if trail):
            canvas = None
        if canvas is None or self._key != key:
            view = self._fit(cols, rows)
            canvas = BrailleCanvas(cols, rows)
            canvas.polyline(view, ((p[1], p[0]) for p in self.plan), PLAN)
            self._draw_fence(canvas, view)
            canvas.layer(TRACK)
            canvas.layer(OTHER)
            canvas.layer(TARGET)
            canvas.layer(VEHICLE)
            self._canvas, self._view, self._key = canvas, view, key
            self._drawn = self._appended - len(self.track)
        assert view is not None
        new = min(self._appended - self._drawn, len(self.track))
        if new > 0:
            points = list(self.track)[-(new + 1):]
            canvas.polyline(view, ((p[2], p[1]) for p in points), TRACK, max_jump=40)
        self._drawn = self._appended
        canvas.clear(TARGET)
        canvas.clear(VEHICLE)
        canvas.clear(OTHER)
        for trail in self.others.values():
            canvas.polyline(view, trail, OTHER, max_jump=40)
            if trail:
                x, y = view.to_dot(*trail[-1])
                for dx in (0, 1):
                    for dy in (0, 1):
                        canvas.dot(x + dx, y + dy, OTHER)
        snap = self.snapshot
        if snap.target_ned is not None:
            canvas.dot(*view.to_dot(snap.target_ned[1], snap.target_ned[0]), TARGET)
        if snap.pos_ned is not None:
            x, y = view.to_dot(snap.pos_ned[1], snap.pos_ned[0])
            for dx in (0, 1):
                for dy in (0, 1):
                    canvas.dot(x + dx, y + dy, VEHICLE)
        return canvas

    def _draw_fence(self, canvas: BrailleCanvas, view: Viewport) -> None:
        """Fence outlines (inclusion solid, exclusion dashed) and rally points (``+``)."""
        for inclusion, ring in fence_outlines(self.fence):
            if inclusion:
                canvas.polyline(view, ring, FENCE_IN)
            else:
                dashed(canvas, view, ring, FENCE_OUT)
        for r in self.rally:
            plus(canvas, *view.to_dot(r.east_m, r.north_m), RALLY)

    def _altitude(self, cols: int, rows: int) -> tuple[BrailleCanvas, float]:
        canvas = BrailleCanvas(cols, rows)
        canvas.layer(PLAN)
        canvas.layer(ALT)
        points = list(self.track)
        top = max([p[2] for p in self.plan] + [p[3] for p in points] + [1.0]) + 0.5
        if not points:
            return canvas, top
        t1 = points[-1][0]
        t0 = max(t1 - ALT_WINDOW_S, points[0][0])
        recent = [p for p in points if p[0] >= t0]
        stride = max(1, len(recent) // (4 * cols))
        recent = recent[::stride] + [points[-1]]
        view = Viewport(t0, max(t1, t0 + 1.0), 0.0, top, canvas.width, canvas.height)
        canvas.polyline(view, ((p[0], p[4]) for p in recent), PLAN)
        canvas.polyline(view, ((p[0], p[3]) for p in recent), ALT)
        return canvas, top

    def render(self) -> Group:
        self.frames += 1
        width, height = max(self.size.width, 10), max(self.size.height, 6)
        alt_rows = max(3, height // 4)
        top_rows = max(2, height - alt_rows - 2)
        top = self._top_down(width, top_rows)
        alt, alt_top = self._altitude(width, alt_rows)
        view = self._view
        span = ""
        if view is not None:
            span = (f" east {view.x0:.0f}..{view.x1:.0f} m, north {view.y0:.0f}..{view.y1:.0f}"
                    " m")
        legend: list[str | tuple[str, str]] = []
        shapes = fence_outlines(self.fence)
        if any(inc for inc, _ring in shapes):
            legend += [" ", ("fence", FENCE_IN)]
        if any(not inc for inc, _ring in shapes):
            legend += [" ", ("no-fly", FENCE_OUT)]
        if self.rally:
            legend += [" ", ("+ rally", RALLY)]
        if self.others:
            legend += [" ", (f"others ({len(self.others)})", OTHER)]
        head = Text.assemble(("top-down", "bold"), span, "  ", ("plan", PLAN), " ",
                             ("flown", TRACK), " ", ("target", TARGET), " ",
                             ("vehicle", VEHICLE), *legend, no_wrap=True, overflow="crop")
        alt_head = Text.assemble(("altitude", "bold"), f" 0..{alt_top:.1f} m, last "
                                 f"{ALT_WINDOW_S:.0f} s  ", ("target", PLAN), " ",
                                 ("flown", ALT), no_wrap=True, overflow="crop")
        return Group(head, *top.lines(), alt_head, *alt.lines())
