"""Live plot: top-down track over the planned path, and altitude over time (braille).

Fed with ``TrackPlot.Update`` (a Snapshot; replaceable) and ``TrackPlot.SetPlan`` (the
planned path as (north, east, alt) vertices). The top-down canvas is kept between
frames and only new track segments are drawn; it is rebuilt when the widget is resized
or the track leaves the view. It redraws on the app's repaint tick only.
"""

from __future__ import annotations

from collections import deque

from rich.console import Group
from rich.text import Text
from textual.message import Message
from textual.widget import Widget

from gcs.vehicle_state import Snapshot
from gcs.widgets.base import Replaceable
from gcs.widgets.braille import BrailleCanvas, Viewport

PLAN = "grey50"
TRACK = "green"
TARGET = "bold yellow"
VEHICLE = "bold red"
ALT = "cyan"
ALT_WINDOW_S = 120.0


class TrackPlot(Widget):
    """Top-down track (east right, north up, equal scale) and altitude strip."""

    class Update(Replaceable):
        """The latest snapshot (position, target, vehicle time)."""

        def __init__(self, snapshot: Snapshot) -> None:
            super().__init__()
            self.snapshot = snapshot

    class SetPlan(Message):
        """A new planned path: (north_m, east_m, alt_m) vertices."""

        def __init__(self, path: list[tuple[float, float, float]]) -> None:
            super().__init__()
            self.path = path

    def __init__(self, *, id: str | None = None, history: int = 5000) -> None:  # noqa: A002
        super().__init__(id=id)
        self.border_title = "Track (top-down) and altitude"
        self.plan: list[tuple[float, float, float]] = []
        self.track: deque[tuple[float, float, float, float, float]] = deque(maxlen=history)
        self.snapshot = Snapshot()
        self.frames = 0
        self._dirty = True
        self._canvas: BrailleCanvas | None = None
        self._view: Viewport | None = None
        self._drawn = 0  # points appended when the canvas was last drawn
        self._appended = 0
        self._key: tuple | None = None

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

    def on_track_plot_set_plan(self, message: TrackPlot.SetPlan) -> None:
        message.stop()
        self.plan = list(message.path)
        self._canvas = None
        self._dirty = True

    # ---- drawing -------------------------------------------------------------------

    def _fit(self, cols: int, rows: int) -> Viewport:
        xs = [p[1] for p in self.plan] + [p[2] for p in self.track]
        ys = [p[0] for p in self.plan] + [p[1] for p in self.track]
        return Viewport.fit(xs, ys, 2 * cols, 4 * rows, margin=0.12, equal=True, min_span=4.0)

    def _top_down(self, cols: int, rows: int) -> BrailleCanvas:
        key = (cols, rows)
        canvas, view = self._canvas, self._view
        if canvas is not None and self.track and view is not None:
            _t, n, e, _a, _g = self.track[-1]
            if not view.contains(e, n):
                canvas = None
        if canvas is None or self._key != key:
            view = self._fit(cols, rows)
            canvas = BrailleCanvas(cols, rows)
            canvas.polyline(view, ((p[1], p[0]) for p in self.plan), PLAN)
            canvas.layer(TRACK)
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
        snap = self.snapshot
        if snap.target_ned is not None:
            canvas.dot(*view.to_dot(snap.target_ned[1], snap.target_ned[0]), TARGET)
        if snap.pos_ned is not None:
            x, y = view.to_dot(snap.pos_ned[1], snap.pos_ned[0])
            for dx in (0, 1):
                for dy in (0, 1):
                    canvas.dot(x + dx, y + dy, VEHICLE)
        return canvas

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
        head = Text.assemble(("top-down", "bold"), span, "  ", ("plan", PLAN), " ",
                             ("flown", TRACK), " ", ("target", TARGET), " ",
                             ("vehicle", VEHICLE), no_wrap=True, overflow="crop")
        alt_head = Text.assemble(("altitude", "bold"), f" 0..{alt_top:.1f} m, last "
                                 f"{ALT_WINDOW_S:.0f} s  ", ("target", PLAN), " ",
                                 ("flown", ALT), no_wrap=True, overflow="crop")
        return Group(head, *top.lines(), alt_head, *alt.lines())
