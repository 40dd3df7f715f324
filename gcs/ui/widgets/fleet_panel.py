"""The vehicle list: every vehicle the link hears (sysid, mode, armed, altitude, link
age), the active one marked ``▶``. Hidden while there is at most one vehicle, so a lone
vehicle's screen is unchanged. Fed with ``FleetPanel.Update`` (a ``FleetEvent``;
replaceable), painted on the app's repaint tick.
"""

from __future__ import annotations

import time
from dataclasses import replace

from rich.text import Text
from textual.widgets import Static

from gcs.link.events import FleetEvent
from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.widgets.base import Replaceable, Throttle

MAX_ROWS = 8
"""Rows shown at most: a window around the active vehicle beyond that."""


def window(count: int, active: int, rows: int = MAX_ROWS) -> range:
    """The indices of the rows shown: ``rows`` of ``count``, holding ``active``."""
    if count <= rows:
        return range(count)
    start = min(max(0, active - rows // 2), count - rows)
    return range(start, start + rows)


def vehicle_row(snap: Snapshot, active: bool) -> Text:
    """One vehicle: marker, sysid, mode, armed, altitude (m), heartbeat age (s)."""
    alt = snap.altitude_m
    age = snap.heartbeat_age_s
    row = Text(no_wrap=True, overflow="ellipsis")
    row.append("▶ " if active else "  ", "bold yellow")
    row.append(f"{snap.sysid or 0:>3} ", "bold" if active else "")
    row.append(f"{snap.mode[:9]:<9} ", "cyan")
    row.append("ARMED " if snap.armed else "disarm", "bold red" if snap.armed else "green")
    row.append(" " + ("    -  " if alt is None else f"{alt + 0.0:5.1f} m"))  # no -0.0
    style = "" if snap.connected else "bold red"
    row.append(" " + ("  -" if age is None else f"{age:4.1f} s"), style)
    return row


class FleetPanel(Static):
    """The vehicle list (see module doc); ``v``/``V`` choose the active vehicle."""

    class Update(Replaceable):
        """The latest picture of the fleet."""

        def __init__(self, fleet: FleetEvent) -> None:
            super().__init__()
            self.fleet = fleet

    def __init__(self, *, id: str | None = None) -> None:  # noqa: A002 - Textual's name
        super().__init__(id=id)
        self.border_title = "Vehicles"
        self.border_subtitle = "v/V vehicle  A T R L: arm, takeoff, RTL, land all"
        self.fleet = FleetEvent((), None)
        self.throttle = Throttle()
        self.repaints = 0
        self._shown: Text | None = None
        self.display = False

    @property
    def sysids(self) -> list[int]:
        return [s.sysid for s in self.fleet.snapshots if s.sysid is not None]

    def on_fleet_panel_update(self, message: FleetPanel.Update) -> None:
        message.stop()
        count_changed = len(message.fleet.snapshots) != len(self.fleet.snapshots)
        self.fleet = message.fleet
        if count_changed or self.throttle.due(time.monotonic()):
            self._show()

    def show_active(self, sysid: int | None) -> None:
        """Mark vehicle ``sysid`` active at once (the user chose it)."""
        self.fleet = replace(self.fleet, active=sysid)
        self._show()

    def repaint(self) -> None:
        """Paint a deferred update (the app's repaint tick)."""
        if self.throttle.flush(time.monotonic()):
            self._show()

    def build(self) -> Text:
        snaps = self.fleet.snapshots
        ids = [s.sysid for s in snaps]
        active = ids.index(self.fleet.active) if self.fleet.active in ids else 0
        shown = window(len(snaps), active)
        text = Text(no_wrap=True, overflow="ellipsis")
        text.append("  sys mode      armed    alt   link", "dim")
        for i in shown:
            text.append("\n")
            text.append_text(vehicle_row(snaps[i], snaps[i].sysid == self.fleet.active))
        hidden = len(snaps) - len(shown)
        if hidden:
            text.append(f"\n  ... {hidden} more (v / V: next / previous)", "dim")
        return text

    def _show(self) -> None:
        many = len(self.fleet.snapshots) > 1
        if self.display != many:
            self.display = many
        if not many:
            return
        text = self.build()
        if self._shown is not None and text == self._shown:
            return
        same_height = (self._shown is not None
                       and self._shown.plain.count("\n") == text.plain.count("\n"))
        self._shown = text
        self.repaints += 1
        self.update(text, layout=not same_height)
