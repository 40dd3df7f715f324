"""``VehicleCore``: what the parts of a ``gcs.link.vehicle_link.VehicleLink`` (its commands,
``gcs.link.vehicle_commands``, and its mission transfers, ``gcs.link.vehicle_transfers``)
use of the link they are part of. Each part is a class that inherits this protocol, so
what it needs is declared here, once (its own state it declares itself);
``VehicleLink`` supplies the state and the sending, logging and events, the commands
part ``_command`` and ``request_home`` for the transfers.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.files.mission_plan import UploadPlan
from gcs.link.events import LinkEvent
from gcs.protocol.command_client import CommandHandle, Commands
from gcs.protocol.guided_leg import GuidedLegRunner
from gcs.protocol.param_client import ParamClient
from gcs.protocol.vehicle_state import Snapshot, VehicleState

Message = mavlink2.MAVLink_message


class VehicleCore(Protocol):
    """The link's state, clients and lock, and how its parts send, log and emit."""

    sysid: int
    compid: int
    frame: str
    state: VehicleState
    commands: Commands
    params: ParamClient
    plan: UploadPlan | None
    runner: GuidedLegRunner | None
    _lock: threading.RLock
    _clock: Callable[[], float]
    _legs_done: set[int]  # the guided legs started in this mission run (hold seqs)
    _texts_heard: int  # the vehicle's STATUSTEXTs so far

    def _send(self, msg: Message) -> bool:
        """Send to the vehicle (or every peer before it is known); True if it went out."""
        ...

    def _target(self) -> tuple[int, int]:
        """The vehicle's (sysid, compid), (1, 1) before it is heard."""
        ...

    def _log(self, level: str, text: str) -> None:
        """A log line ('info', 'warning', 'error') for the listeners."""
        ...

    def _emit(self, event: LinkEvent) -> None:
        """An event for the listeners (delivered after the round)."""
        ...

    def _make_snapshot(self, now: float) -> Snapshot:
        """The Snapshot at ``now``."""
        ...

    def _warning_since(self, first: int) -> str | None:
        """The first warning among the vehicle's texts numbered ``first`` on."""
        ...

    def _command(self, label: str, command: int, params: tuple[float, ...],
                 on_done: Callable[[CommandHandle], None] | None = None) -> CommandHandle:
        """Send COMMAND_LONG ``command`` (``gcs.link.vehicle_commands``)."""
        ...

    def request_home(self) -> CommandHandle:
        """MAV_CMD_GET_HOME_POSITION (``gcs.link.vehicle_commands``)."""
        ...
