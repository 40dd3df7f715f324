"""Link, vehicle and telemetry panels: each renders the latest Snapshot it was sent."""

from __future__ import annotations

import time
from pathlib import Path

from rich.text import Text
from textual.widgets import Static

from gcs.protocol.nav_health import LEVEL_BAD, LEVEL_NONE, LEVEL_OK, LEVEL_WARNING, EkfStatus
from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.widgets.base import Replaceable, Throttle, fmt

LEVEL_STYLES = {LEVEL_OK: "green", LEVEL_WARNING: "bold yellow", LEVEL_BAD: "bold red",
                LEVEL_NONE: "dim"}
"""Rich style of a GPS / EKF line by its level (gcs.protocol.nav_health)."""
NO_REPORT = "\u2014"
"""What the GPS and EKF lines show before the vehicle has sent any report (an em dash)."""
VALUE_WIDTH = 27
"""Columns for a value in the left column's panels (42 wide, less border, padding and
label), used until the panel knows its size."""


def wrap_parts(head: str, parts: list[str], width: int) -> list[str]:
    """``head`` then ``parts`` joined by ', ', broken into lines of at most ``width``
    columns between parts (a part longer than a line gets a line of its own)."""
    lines = [head]
    for i, part in enumerate(parts):
        sep = " " if i == 0 and head.endswith(":") else ", "
        if len(lines[-1]) + len(sep) + len(part) <= width:
            lines[-1] += sep + part
        else:
            lines[-1] += "," if i > 0 else ""
            lines.append(part)
    return lines


class _Lines:
    """Label/value rows as one Rich Text (much cheaper to render than a Table)."""

    def __init__(self, width: int = 11) -> None:
        self.width = width
        self.text = Text(no_wrap=True, overflow="ellipsis")

    def add_row(self, label: str, value: str | Text) -> None:
        if self.text:
            self.text.append("\n")
        self.text.append(f"{label:<{self.width}}", "dim")
        self.text.append(value if isinstance(value, Text) else Text(value))


class SnapshotPanel(Static):
    """A panel that shows one Snapshot; subclasses build the text. An update that would
    show the same text is skipped, and a stream of updates is painted on the app's repaint
    tick (``Throttle``)."""

    class Update(Replaceable):
        """The latest snapshot for this panel."""

        def __init__(self, snapshot: Snapshot) -> None:
            super().__init__()
            self.snapshot = snapshot

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self.snapshot = Snapshot()
        self.updates = 0
        self.repaints = 0
        self._shown: Text | None = None
        self.throttle = Throttle()

    def on_mount(self) -> None:
        self._show(self.build(self.snapshot))

    def on_snapshot_panel_update(self, message: SnapshotPanel.Update) -> None:
        message.stop()
        self.snapshot = message.snapshot
        self.updates += 1
        if self.throttle.due(time.monotonic()):
            self._show(self.build(message.snapshot))

    def repaint(self) -> None:
        """Paint a deferred update (the app's repaint tick)."""
        if self.throttle.flush(time.monotonic()):
            self._show(self.build(self.snapshot))

    def _show(self, text: Text) -> None:
        old = self._shown
        if old is not None and text == old:
            return
        self._shown = text
        self.repaints += 1
        # Same number of lines: same size, so no layout pass (it would touch every widget).
        same_height = old is not None and old.plain.count("\n") == text.plain.count("\n")
        self.update(text, layout=not same_height)

    def build(self, snap: Snapshot) -> Text:
        raise NotImplementedError


class LinkPanel(SnapshotPanel):
    """Connected or lost, heartbeat age, vehicle id, loss and message rate."""

    def __init__(self, url: str = "", tlog: str | None = None, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.url, self.tlog = url, tlog
        self.border_title = "Link"

    def build(self, snap: Snapshot) -> Text:
        self.set_class(snap.ever_connected and not snap.connected, "lost")
        t = _Lines()
        if snap.connected:
            state = Text("CONNECTED", style="bold green")
        elif snap.ever_connected:
            state = Text("LOST", style="bold white on red")
        else:
            state = Text("WAITING", style="bold yellow")
        t.add_row("link", state)
        age = snap.heartbeat_age_s
        t.add_row("heartbeat", "-" if age is None else f"{age:.1f} s ago")
        ident = "-" if snap.sysid is None else f"{snap.sysid}/{snap.compid}"
        t.add_row("vehicle", ident)
        t.add_row("loss", f"{snap.loss_pct:.1f} %")
        t.add_row("rate", f"{snap.msg_rate_hz:.0f} msg/s")
        t.add_row("endpoint", self.url or "-")
        if self.tlog:
            t.add_row("tlog", Path(self.tlog).name)
        return t.text


class VehiclePanel(SnapshotPanel):
    """Mode, armed, landed state, controller, battery, GPS fix, EKF health, guided
    streaming. The classes ``gps-warning``/``gps-bad`` and ``ekf-warning``/``ekf-bad``
    mark a GPS or EKF line that is not ok."""

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.border_title = "Vehicle"

    def build(self, snap: Snapshot) -> Text:
        t = _Lines()
        t.add_row("mode", Text(snap.mode, style="bold cyan"))
        armed = Text("ARMED", style="bold red") if snap.armed else Text("disarmed", style="green")
        t.add_row("armed", armed)
        t.add_row("landed", snap.landed_state.replace("_", " ").lower())
        t.add_row("status", Text("initialising", style="bold yellow") if snap.initialising
                  else snap.system_status.lower())
        t.add_row("controller", Text(snap.controller, style="bold magenta"))
        battery = fmt(snap.battery_v, ".1f", " V")
        if snap.battery_pct is not None:
            battery += f"  {snap.battery_pct} %"
        t.add_row("battery", battery)
        self._nav_rows(t, snap)
        if snap.streaming:
            t.add_row("guided", Text("GCS streaming curve", style="bold yellow"))
        return t.text


    def _nav_rows(self, t: _Lines, snap: Snapshot) -> None:
        """The GPS and EKF rows, and the panel's classes for them."""
        gps, ekf = snap.gps, snap.ekf
        gps_level = gps.level if gps is not None else LEVEL_NONE
        ekf_level = ekf.level if ekf is not None else LEVEL_NONE
        for name, level in (("gps", gps_level), ("ekf", ekf_level)):
            self.set_class(level == LEVEL_WARNING, f"{name}-warning")
            self.set_class(level == LEVEL_BAD, f"{name}-bad")
        t.add_row("GPS", Text(gps.summary if gps is not None else NO_REPORT,
                              style=LEVEL_STYLES[gps_level]))
        for i, line in enumerate(self._ekf_lines(ekf)):
            t.add_row("EKF" if i == 0 else "", Text(line, style=LEVEL_STYLES[ekf_level]))

    def _ekf_lines(self, ekf: EkfStatus | None) -> list[str]:
        """The EKF summary, over as many lines as the panel's width needs."""
        if ekf is None:
            return [NO_REPORT]
        problems = ekf.problems()
        if ekf.level in (LEVEL_NONE, LEVEL_OK) or not problems:
            return [ekf.summary]
        width = self.content_size.width - _Lines().width
        return wrap_parts(f"{ekf.level}:", [text for _, text in problems],
                          width if width > 0 else VALUE_WIDTH)


class TelemetryPanel(SnapshotPanel):
    """Position, velocity, attitude, target and error, motor and tail servo outputs."""

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.border_title = "Telemetry"

    def build(self, snap: Snapshot) -> Text:
        t = _Lines()
        if snap.pos_ned is not None:
            n, e, d = snap.pos_ned
            t.add_row("N/E/alt", f"{n:7.2f} {e:7.2f} {-d:6.2f} m")
        else:
            t.add_row("N/E/alt", "-")
        if snap.vel_ned is not None:
            vn, ve, vd = snap.vel_ned
            t.add_row("vel NED", f"{vn:7.2f} {ve:7.2f} {vd:6.2f} m/s")
        else:
            t.add_row("vel NED", "-")
        if snap.attitude_deg is not None:
            r, p, y = snap.attitude_deg
            t.add_row("r/p/y", f"{r:6.1f} {p:6.1f} {y:6.1f} deg")
        else:
            t.add_row("r/p/y", "-")
        if snap.target_ned is not None:
            n, e, d = snap.target_ned
            t.add_row("target", f"{n:7.2f} {e:7.2f} {-d:6.2f} m")
        else:
            t.add_row("target", "-")
        err = snap.tracking_error_m
        style = "green" if err is not None and err < 0.3 else "yellow"
        t.add_row("error", Text(fmt(err, ".3f", " m"), style=style))
        if snap.servo_us is not None:
            m1, m2, m3, tail = snap.servo_us
            t.add_row("motors", f"{m1} {m2} {m3} us")
            t.add_row("tail servo", f"{tail} us")
        else:
            t.add_row("motors", "-")
            t.add_row("tail servo", "-")
        t.add_row("vehicle t", fmt(snap.vehicle_time_s, ".1f", " s"))
        return t.text
