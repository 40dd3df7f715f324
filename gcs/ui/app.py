"""The Textual ground station: ``GcsApp(link, missions_dir)``.

The app talks to the vehicle only through ``link`` (a ``gcs.link.interface.GroundLink``:
a ``gcs.link.vehicle_link.VehicleLink``, or a fake with the same members in tests). It
subscribes to the link's events, which arrive on the link's thread, and turns each into
a message posted to the widget that owns it: snapshots become replaceable ``Update``
messages (a 50 Hz stream never backs up the UI; the widgets paint at most about 12
times a second, together on the app's repaint tick), log lines, transfer progress and
plan changes go to the log and mission panel, and parameter values to the parameters
screen. With several vehicles (a
``gcs.link.fleet_link.FleetLink``), its replaceable ``FleetEvent`` feeds the vehicle list
and the plot's other vehicles; everything else is the active vehicle's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.app import App
from textual.binding import Binding
from textual.types import NoActiveAppError

from gcs.link.events import (
    FleetEvent,
    LinkEvent,
    LogEvent,
    ParamEvent,
    PlanEvent,
    SnapshotEvent,
    TransferEvent,
)
from gcs.link.interface import GroundLink
from gcs.ui.screens.flight import FlightScreen
from gcs.ui.screens.params import ParamsScreen
from gcs.ui.widgets.fleet_panel import FleetPanel
from gcs.ui.widgets.log_panel import LogPanel
from gcs.ui.widgets.mission_panel import MissionPanel
from gcs.ui.widgets.status_panels import SnapshotPanel
from gcs.ui.widgets.track_plot import TrackPlot


class GcsApp(App):
    """Terminal ground station for the simulated tri-copter."""

    CSS_PATH = "app.tcss"
    TITLE = "Tri-copter GCS"
    BINDINGS = [Binding("q", "quit", "Quit"), Binding("ctrl+c", "quit", "Quit", show=False)]
    REPAINT_HZ = 12.0
    """The tick that paints throttled telemetry widgets (they paint at once when idle)."""

    def __init__(self, link: GroundLink, missions_dir: str | Path = "missions",
                 takeoff_alt_m: float = 3.0) -> None:
        super().__init__()
        self.link = link
        self.missions_dir = Path(missions_dir)
        self.flight = FlightScreen(link, self.missions_dir, takeoff_alt_m)
        self.params_screen = ParamsScreen(link)
        self._unsubscribe: Any = None
        self.sub_title = link.url

    async def on_mount(self) -> None:
        self.install_screen(self.params_screen, "params")
        await self.push_screen(self.flight)  # its widgets attached before events come
        self._unsubscribe = self.link.subscribe(self.on_link_event)
        self.set_interval(1.0 / self.REPAINT_HZ, self._repaint)

    def _repaint(self) -> None:
        """Paint the throttled widgets' deferred updates together, in one frame."""
        f = self.flight
        if not self.screen_stack or self.screen is not f:  # shutting down, or another screen
            return
        with self.batch_update():
            for widget in (f.link_panel, f.vehicle_panel, f.telemetry_panel, f.fleet_panel,
                           f.plot, f.mission_panel):
                widget.repaint()


    def on_unmount(self) -> None:
        if self._unsubscribe is not None:
            self._unsubscribe()
            self._unsubscribe = None

    def on_link_event(self, event: LinkEvent) -> None:
        """Fan a link event out to its widgets (called on the link's thread); dropped
        while the app shuts down (its widgets detached: nothing to show it on)."""
        try:
            self._fan_out(event)
        except NoActiveAppError:
            pass

    def _fan_out(self, event: LinkEvent) -> None:
        f = self.flight
        if isinstance(event, SnapshotEvent):
            snap = event.snapshot
            for panel in (f.link_panel, f.vehicle_panel, f.telemetry_panel):
                panel.post_message(SnapshotPanel.Update(snap))
            f.plot.post_message(TrackPlot.Update(snap))
            f.mission_panel.post_message(MissionPanel.Update(snap))
        elif isinstance(event, LogEvent):
            f.log_panel.post_message(LogPanel.Line(event.level, event.text, event.wall_s))
        elif isinstance(event, TransferEvent):
            f.mission_panel.post_message(MissionPanel.Progress(event))
        elif isinstance(event, PlanEvent):
            f.mission_panel.post_message(MissionPanel.PlanChanged(event.plan))
            if event.mission is not None:
                f.plot.post_message(TrackPlot.SetPlan.of(event.mission))
        elif isinstance(event, FleetEvent):
            f.fleet_panel.post_message(FleetPanel.Update(event))
            f.plot.post_message(TrackPlot.Fleet(event))
        elif isinstance(event, ParamEvent):
            self.params_screen.post_message(ParamsScreen.ParamUpdate(event))
