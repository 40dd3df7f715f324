"""The ground station's link interfaces: ``GroundLink``, what the app and the headless
commands use of a link to a vehicle (``gcs.link.vehicle_link.VehicleLink`` implements
it for one vehicle, ``gcs.link.fleet_link.FleetLink`` for the active one of several);
``FleetControl``, what a link to several vehicles adds (the vehicles heard, the choice of
the active one, an action on each); and ``Transport``, what a link needs of its
transport (``autopilot.link.transport.UdpLinks``, or a fake in tests).

Times are seconds on the GCS's monotonic clock unless a name says otherwise. Every
method is thread-safe; the handles they return end on the vehicle's answer.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.model import Mission
from gcs.files.mission_plan import UploadPlan
from gcs.link.events import LinkEvent
from gcs.link.transfer_stages import PlanTransferHandle
from gcs.protocol.command_client import CommandHandle, Commands
from gcs.protocol.controller_select import ControllerHandle
from gcs.protocol.guided_leg import ClockEstimate, GuidedLegRunner
from gcs.protocol.param_client import ParamClient, ParamEntry, ParamSetHandle
from gcs.protocol.vehicle_state import Snapshot, VehicleState

Message = mavlink2.MAVLink_message


class Transport(Protocol):
    """What a link needs of a transport (UdpLinks has it)."""

    @property
    def peers(self) -> tuple[Any, ...]: ...
    def receive(self) -> list[tuple[Any, Message]]: ...
    def send(self, peer: Any, msg: Message) -> bool: ...
    def broadcast(self, msg: Message) -> int: ...
    def close(self) -> None: ...


class GroundLink(Protocol):
    """A link to a vehicle as the app and the headless commands use it (module doc).

    The attributes are the vehicle's, read-only for the link's users: ``state`` (what
    it reports), ``plan`` (the mission the GCS knows it holds), ``runner`` (the guided
    leg being streamed), ``clock_estimate`` (its clock against the GCS's), ``params``
    and ``commands`` (the parameter and command clients), ``capabilities`` (its
    AUTOPILOT_VERSION bits, None until heard).
    """

    url: str
    state: VehicleState
    plan: UploadPlan | None
    runner: GuidedLegRunner | None
    clock_estimate: ClockEstimate
    params: ParamClient
    commands: Commands
    capabilities: int | None
    unsigned_dropped: int
    listener_errors: int

    # ---- lifetime and events -------------------------------------------------------

    @property
    def tlog_path(self) -> Path | None:
        """The .tlog the link records (None: none)."""
        ...

    @property
    def link_stats(self) -> Any:
        """The transport's traffic counters (``LinkStats``), None for a fake transport."""
        ...

    @property
    def running(self) -> bool:
        """True while the link's thread runs."""
        ...

    def start(self) -> None:
        """Run the link on a daemon thread until ``stop``."""
        ...

    def stop(self) -> None:
        """Stop the thread, close the transport and the tlog."""
        ...

    def close(self) -> None:
        """The same as ``stop``."""
        ...

    def step(self, now_s: float | None = None) -> None:
        """One round: receive and handle everything pending, then run the timers."""
        ...

    def subscribe(self, listener: Callable[[LinkEvent], None]) -> Callable[[], None]:
        """Call ``listener(event)`` for every event; returns an unsubscribe function."""
        ...

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float,
                   poll_s: float = 0.005) -> bool:
        """Wait (stepping the link if no thread runs it) until ``predicate()``."""
        ...

    def wait_connected(self, timeout_s: float) -> bool:
        """Wait until the vehicle is connected; True if it is."""
        ...

    # ---- queries -------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        """The latest Snapshot of link and vehicle."""
        ...

    def fresh_snapshot(self) -> Snapshot:
        """A Snapshot computed now."""
        ...

    def param_table(self) -> dict[str, ParamEntry]:
        """A copy of the parameters known so far, by name."""
        ...

    def recent_texts(self, within_s: float = 1.0) -> list[str]:
        """The vehicle's STATUSTEXTs of the last ``within_s`` seconds."""
        ...

    # ---- commands ------------------------------------------------------------------

    def command(self, label: str, command: int, *params: float,
                on_done: Callable[[CommandHandle], None] | None = None) -> CommandHandle:
        """COMMAND_LONG ``command`` with ``params`` (param1..7), tracking its ACK."""
        ...

    def arm(self) -> CommandHandle: ...
    def disarm(self, force: bool = False) -> CommandHandle: ...

    def set_mode(self, name: str) -> CommandHandle:
        """DO_SET_MODE with an ArduCopter mode name; ValueError for unknown names."""
        ...

    def hold(self) -> CommandHandle: ...
    def takeoff(self, alt_m: float = 3.0) -> CommandHandle: ...
    def start_mission(self) -> CommandHandle: ...
    def fly_mission(self) -> CommandHandle: ...
    def arm_and_start_mission(self) -> CommandHandle: ...
    def land(self) -> CommandHandle: ...
    def rtl(self) -> CommandHandle: ...
    def request_home(self) -> CommandHandle: ...

    # ---- parameters and the controller ---------------------------------------------

    def fetch_params(self) -> None: ...

    def set_param(self, name: str, value: float,
                  on_done: Callable[[ParamSetHandle], None] | None = None
                  ) -> ParamSetHandle: ...

    def set_controller(self, choice: str) -> ControllerHandle: ...
    def cycle_controller(self) -> ParamSetHandle: ...

    # ---- mission transfers ---------------------------------------------------------

    def upload(self, plan: UploadPlan) -> PlanTransferHandle: ...

    def upload_mission(self, mission: Mission) -> PlanTransferHandle:
        """The mission, then its fence and rally points (when the vehicle takes them);
        ValueError, with nothing sent, for a fence or rally point it would refuse."""
        ...

    def download(self) -> PlanTransferHandle: ...
    def clear_mission(self) -> PlanTransferHandle: ...


@runtime_checkable
class FleetControl(Protocol):
    """What a link to several vehicles adds to ``GroundLink`` (``FleetLink`` has it)."""

    @property
    def vehicles(self) -> tuple[int, ...]:
        """The sysids heard, ascending."""
        ...

    @property
    def active_sysid(self) -> int | None:
        """The active vehicle's sysid (None before one is heard)."""
        ...

    def vehicle(self, sysid: int) -> GroundLink | None:
        """The link of vehicle ``sysid``, None if not heard."""
        ...

    def select(self, sysid: int) -> GroundLink:
        """Make vehicle ``sysid`` the active one (KeyError if not heard)."""
        ...

    def select_next(self, step: int = 1) -> int | None:
        """Activate the next (``step`` 1) or previous (-1) sysid; the new active one."""
        ...

    def for_all(self, action: Callable[[GroundLink], Any]) -> dict[int, Any]:
        """``action(link)`` for every vehicle in turn: its result (or ValueError), by sysid."""
        ...

    def snapshots(self) -> dict[int, Snapshot]:
        """Every vehicle's latest Snapshot, by sysid."""
        ...

    def wait_vehicles(self, sysids: set[int], timeout_s: float) -> bool:
        """Wait until every sysid in ``sysids`` is heard and connected."""
        ...
