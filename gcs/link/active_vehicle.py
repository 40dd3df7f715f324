"""``ActiveVehicleLink``: the vehicle's side of ``gcs.link.interface.GroundLink`` for a
link to several vehicles, each member the active vehicle's (``active``, a
``gcs.link.vehicle_link.VehicleLink``): its state, plan and clients, its commands,
parameters and mission transfers. ``gcs.link.fleet_link.FleetLink`` is one; the
lifetime, the events and the waiting are its own.
"""

from __future__ import annotations

from collections.abc import Callable

from autopilot.mission.model import Mission
from gcs.files.mission_plan import UploadPlan
from gcs.link.transfer_stages import PlanTransferHandle
from gcs.link.vehicle_link import VehicleLink
from gcs.protocol.command_client import CommandHandle, Commands
from gcs.protocol.controller_select import ControllerHandle
from gcs.protocol.guided_leg import ClockEstimate, GuidedLegRunner
from gcs.protocol.param_client import ParamClient, ParamEntry, ParamSetHandle
from gcs.protocol.vehicle_state import Snapshot, VehicleState


class ActiveVehicleLink:
    """Every vehicle member of ``GroundLink``, the active vehicle's (module doc)."""

    @property
    def active(self) -> VehicleLink:
        """The active vehicle's link (the class using this one defines it)."""
        raise NotImplementedError

    # ---- the vehicle's state and clients -------------------------------------------

    @property
    def state(self) -> VehicleState:
        return self.active.state

    @property
    def plan(self) -> UploadPlan | None:
        return self.active.plan

    @property
    def runner(self) -> GuidedLegRunner | None:
        return self.active.runner

    @property
    def clock_estimate(self) -> ClockEstimate:
        return self.active.clock_estimate

    @property
    def params(self) -> ParamClient:
        return self.active.params

    @property
    def commands(self) -> Commands:
        return self.active.commands

    @property
    def capabilities(self) -> int | None:
        return self.active.capabilities

    # ---- queries -------------------------------------------------------------------

    def snapshot(self) -> Snapshot:
        return self.active.snapshot()

    def fresh_snapshot(self) -> Snapshot:
        return self.active.fresh_snapshot()

    def param_table(self) -> dict[str, ParamEntry]:
        return self.active.param_table()

    def recent_texts(self, within_s: float = 1.0) -> list[str]:
        return self.active.recent_texts(within_s)

    # ---- commands ------------------------------------------------------------------

    def command(self, label: str, command: int, *params: float,
                on_done: Callable[[CommandHandle], None] | None = None) -> CommandHandle:
        return self.active.command(label, command, *params, on_done=on_done)

    def arm(self) -> CommandHandle:
        return self.active.arm()

    def disarm(self, force: bool = False) -> CommandHandle:
        return self.active.disarm(force)

    def set_mode(self, name: str) -> CommandHandle:
        return self.active.set_mode(name)

    def hold(self) -> CommandHandle:
        return self.active.hold()

    def takeoff(self, alt_m: float = 3.0) -> CommandHandle:
        return self.active.takeoff(alt_m)

    def start_mission(self) -> CommandHandle:
        return self.active.start_mission()

    def fly_mission(self) -> CommandHandle:
        return self.active.fly_mission()

    def arm_and_start_mission(self) -> CommandHandle:
        return self.active.arm_and_start_mission()

    def land(self) -> CommandHandle:
        return self.active.land()

    def rtl(self) -> CommandHandle:
        return self.active.rtl()

    def request_home(self) -> CommandHandle:
        return self.active.request_home()

    # ---- parameters and the controller ---------------------------------------------

    def fetch_params(self) -> None:
        self.active.fetch_params()

    def set_param(self, name: str, value: float,
                  on_done: Callable[[ParamSetHandle], None] | None = None) -> ParamSetHandle:
        return self.active.set_param(name, value, on_done)

    def set_controller(self, choice: str) -> ControllerHandle:
        return self.active.set_controller(choice)

    def cycle_controller(self) -> ParamSetHandle:
        return self.active.cycle_controller()

    # ---- mission transfers ---------------------------------------------------------

    def upload(self, plan: UploadPlan) -> PlanTransferHandle:
        return self.active.upload(plan)

    def upload_mission(self, mission: Mission) -> PlanTransferHandle:
        return self.active.upload_mission(mission)

    def download(self) -> PlanTransferHandle:
        return self.active.download()

    def clear_mission(self) -> PlanTransferHandle:
        return self.active.clear_mission()
