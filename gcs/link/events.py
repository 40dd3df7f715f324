"""What a VehicleLink tells its listeners. Listeners run on the link's thread: they must
be quick and thread-safe (the Textual app only posts messages)."""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Mission
from gcs.files.mission_plan import UploadPlan
from gcs.protocol.param_client import ParamEntry
from gcs.protocol.vehicle_state import Snapshot


@dataclass(frozen=True)
class SnapshotEvent:
    """The latest picture of link and vehicle (sent at most ``snapshot_hz`` times a s)."""

    snapshot: Snapshot


@dataclass(frozen=True)
class LogEvent:
    """A line for the log: STATUSTEXT, a command result, an error. ``level`` is
    'info', 'warning' or 'error'; ``wall_s`` Unix time."""

    level: str
    text: str
    wall_s: float


@dataclass(frozen=True)
class TransferEvent:
    """Mission upload/download/clear progress; ``finished`` with ``error`` None is success."""

    kind: str
    done: int
    total: int
    finished: bool = False
    error: str | None = None


@dataclass(frozen=True)
class ParamEvent:
    """A PARAM_VALUE arrived (``echo`` True when it answers our PARAM_SET)."""

    entry: ParamEntry
    count: int | None
    echo: bool = False


@dataclass(frozen=True)
class PlanEvent:
    """The mission the GCS knows the vehicle holds changed (uploaded, downloaded, cleared)."""

    plan: UploadPlan | None
    mission: Mission | None


@dataclass(frozen=True)
class FleetEvent:
    """Every vehicle's latest Snapshot (ascending sysid) and the active vehicle's sysid
    (None before one is heard); sent by ``gcs.link.fleet_link.FleetLink`` a few times a second."""

    snapshots: tuple[Snapshot, ...]
    active: int | None


LinkEvent = SnapshotEvent | LogEvent | TransferEvent | ParamEvent | PlanEvent | FleetEvent


@dataclass
class TransferHandle:
    """A mission transfer's fate; ``items`` holds a download's items once done."""

    kind: str
    done: bool = False
    error: str | None = None
    progress: tuple[int, int] = (0, 0)
    items: list[MavItem] = field(default_factory=list)
    mission: Mission | None = None
    _event: threading.Event = field(default_factory=threading.Event, repr=False)

    @property
    def ok(self) -> bool:
        return self.done and self.error is None

    def wait(self, timeout_s: float | None = None) -> bool:
        return self._event.wait(timeout_s)

    def finish(self, error: str | None) -> None:
        self.done, self.error = True, error
        self._event.set()
