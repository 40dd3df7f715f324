"""The main screen: link, vehicle and telemetry panels, the live plot, the mission panel,
the log and the keys (Textual's Footer: each binding once, with its description; a click
on one presses it).

Start (``s``) on a disarmed vehicle asks first, as QGroundControl's slide-to-start does:
"Arm and start the mission? y/n"; yes arms and starts it (``arm_and_start_mission``), no
sends nothing. Without a vehicle or a mission it says why and asks nothing. On an armed
vehicle it sends MISSION_START at once.

Several vehicles (a ``gcs.link.fleet_link.FleetLink`` hearing more than one): the vehicle list
appears above the plot; ``v`` / ``V`` make the next / previous vehicle active, and every
key above acts on the active vehicle only. ``A``, ``T``, ``R``, ``L`` arm, take off,
return and land every vehicle, one after the other (each with its own target_system);
they work only while there are several vehicles, and the vehicle list names them (the
key bar is full).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Header

from gcs.link.interface import FleetControl, GroundLink
from gcs.link.vehicle_commands import mission_start_problem
from gcs.ui.screens.confirm import ConfirmScreen
from gcs.ui.widgets.fleet_panel import FleetPanel
from gcs.ui.widgets.log_panel import LogPanel
from gcs.ui.widgets.mission_panel import MissionPanel
from gcs.ui.widgets.status_panels import LinkPanel, TelemetryPanel, VehiclePanel
from gcs.ui.widgets.track_plot import TrackPlot


class FlightScreen(Screen):
    """Everything needed to fly (see module doc). ``link`` is the app's link."""

    BINDINGS = [
        Binding("a", "arm", "Arm"),
        Binding("d", "disarm", "Disarm"),
        Binding("t", "takeoff", "Takeoff"),
        Binding("s", "start", "Start"),
        Binding("h", "hold", "Hold"),
        Binding("l", "land", "Land"),
        Binding("r", "rtl", "RTL"),
        Binding("c", "controller", "Next controller"),
        Binding("u", "upload", "Upload"),
        Binding("g", "download", "Download"),
        Binding("x", "clear", "Clear", show=False),
        Binding("p", "params", "Params"),
        # The fleet keys: listed under the vehicle list (the key bar is full).
        Binding("v", "next_vehicle", "Next vehicle", show=False),
        Binding("V", "previous_vehicle", "Previous vehicle", show=False),
        Binding("A", "all('arm')", "Arm all", show=False),
        Binding("T", "all('takeoff')", "Takeoff all", show=False),
        Binding("R", "all('rtl')", "RTL all", show=False),
        Binding("L", "all('land')", "Land all", show=False),
    ]
    FLEET_ACTIONS = ("next_vehicle", "previous_vehicle", "all")
    """Actions shown and enabled only while the link hears several vehicles."""

    def __init__(self, link: GroundLink, missions_dir: Path, takeoff_alt_m: float = 3.0
                 ) -> None:
        super().__init__(id="flight")
        self.link = link
        self.takeoff_alt_m = takeoff_alt_m
        tlog = link.tlog_path
        self.link_panel = LinkPanel(link.url, str(tlog) if tlog else None, id="link-panel")
        self.vehicle_panel = VehiclePanel(id="vehicle-panel")
        self.telemetry_panel = TelemetryPanel(id="telemetry-panel")
        self.plot = TrackPlot(id="plot")
        self.fleet_panel = FleetPanel(id="fleet-panel")
        self.mission_panel = MissionPanel(Path(missions_dir), id="mission-panel")
        self.log_panel = LogPanel(id="log")

    def compose(self) -> ComposeResult:
        yield Header()
        with Horizontal(id="main"):
            with Vertical(id="left"):
                yield self.link_panel
                yield self.vehicle_panel
                yield self.telemetry_panel
            with Vertical(id="middle"):
                yield self.fleet_panel
                yield self.plot
            yield self.mission_panel
        yield self.log_panel
        yield Footer()

    # ---- helpers -------------------------------------------------------------------

    def note(self, text: str, level: str = "info") -> None:
        self.log_panel.add(level, text)

    def _send(self, label: str, call: Any, *args: Any) -> None:
        try:
            call(*args)
        except ValueError as exc:
            self.note(f"{label}: {exc}", "error")
            return
        self.note(f"> {label}")

    def fleet(self) -> FleetControl | None:
        """The link's fleet control (None for a link to one vehicle)."""
        return self.link if isinstance(self.link, FleetControl) else None

    def vehicle_count(self) -> int:
        """How many vehicles the link hears (1 for a lone VehicleLink)."""
        fleet = self.fleet()
        return (len(fleet.vehicles) if fleet is not None else 0) or 1

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        """Fleet keys only with several vehicles (hidden from the key bar otherwise)."""
        if action in self.FLEET_ACTIONS:
            return self.vehicle_count() > 1
        return True

    # ---- actions -------------------------------------------------------------------

    def action_arm(self) -> None:
        self._send("arm", self.link.arm)

    def action_disarm(self) -> None:
        self._send("disarm", self.link.disarm)

    def action_takeoff(self) -> None:
        self._send(f"takeoff to {self.takeoff_alt_m:g} m", self.link.takeoff, self.takeoff_alt_m)

    def action_start(self) -> None:
        """Armed: MISSION_START. Disarmed: ask, then arm and start (see module doc)."""
        if self._started_or_refused():
            return
        plan = self.mission_panel.plan
        what = (f"{plan.mission.name} ({len(plan.mission.items)} items)" if plan is not None
                else "the vehicle's mission")
        detail = (f"{what}. The vehicle switches to GUIDED, arms, and takes off into the "
                  "mission (MISSION_START) at once.")
        self.app.push_screen(ConfirmScreen("Arm and start the mission? y/n", detail,
                                           id="confirm-start"), self._start_answered)

    def _started_or_refused(self) -> bool:
        """True if Start needs no question: armed (MISSION_START sent now) or unable to
        start (the reason logged)."""
        if self.link.snapshot().armed:
            self._start_armed()
            return True
        why = mission_start_problem(self.link.snapshot(), self.mission_panel.plan)
        if why:
            self.note(f"start mission: {why}", "error")
            return True
        return False

    def _start_armed(self) -> None:
        self.plot.clear_track()
        self._send("start mission", self.link.start_mission)

    def _start_answered(self, yes: bool | None) -> None:
        """The answer to "Arm and start the mission?" (the vehicle may have changed)."""
        if not yes:
            self.note("start mission: cancelled (nothing sent)")
            return
        if self._started_or_refused():
            return
        self.plot.clear_track()
        self._send("arm and start mission", self.link.arm_and_start_mission)

    def action_hold(self) -> None:
        self._send("hold (LOITER)", self.link.hold)

    def action_land(self) -> None:
        self._send("land", self.link.land)

    def action_rtl(self) -> None:
        self._send("RTL", self.link.rtl)

    def action_controller(self) -> None:
        """CTRL_TYPE to the next value (back to 0 past the vehicle's last controller)."""
        current = self.link.snapshot().ctrl_type
        self._send(f"controller: CTRL_TYPE {(current or 0) + 1} (or back to 0)",
                   self.link.cycle_controller)

    def action_upload(self) -> None:
        panel = self.mission_panel
        if panel.selected_mission is None:
            why = panel.selected_error or "no mission file selected"
            self.note(f"not uploaded: {why}", "error")
            return
        mission = panel.selected_mission
        self._send(f"upload {mission.name}", self.link.upload_mission, mission)

    def action_download(self) -> None:
        self._send("download mission", self.link.download)

    def action_clear(self) -> None:
        self._send("clear mission", self.link.clear_mission)

    def action_params(self) -> None:
        self.app.push_screen("params")

    # ---- several vehicles ----------------------------------------------------------

    def action_next_vehicle(self, step: int = 1) -> None:
        """Make the next vehicle (sysid order) active."""
        fleet = self.fleet()
        if fleet is None or self.vehicle_count() < 2:
            return
        sysid = fleet.select_next(step)
        self.plot.clear_track()
        self.fleet_panel.show_active(sysid)

    def action_previous_vehicle(self) -> None:
        self.action_next_vehicle(-1)

    def action_all(self, what: str) -> None:
        """``what`` ('arm', 'takeoff', 'rtl', 'land') on every vehicle in turn."""
        fleet = self.fleet()
        if fleet is None:
            return
        calls = {"arm": lambda k: k.arm(), "rtl": lambda k: k.rtl(), "land": lambda k: k.land(),
                 "takeoff": lambda k: k.takeoff(self.takeoff_alt_m)}
        results = fleet.for_all(calls[what])
        label = f"takeoff to {self.takeoff_alt_m:g} m" if what == "takeoff" else what
        self.note(f"> {label} all: vehicles {', '.join(str(k) for k in results)}")
        for sysid, result in results.items():
            if isinstance(result, ValueError):
                self.note(f"[{sysid}] {label}: {result}", "error")

    # ---- messages ------------------------------------------------------------------

    def on_mission_panel_selected(self, message: MissionPanel.Selected) -> None:
        if message.mission is not None:
            self.plot.post_message(TrackPlot.SetPlan.of(message.mission))
        else:
            self.note(f"cannot use {message.path.name}: {message.error}", "error")
