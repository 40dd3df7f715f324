"""What a mission transfer job of the link is made of: its stages (one transfer per
mission_type: mission 0, fence 1, rally 2), the capability bits a vehicle needs for
each, the handle behind which they all run, and reading what a download brought back.
``gcs.link.vehicle_transfers`` runs the jobs.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.areas import FenceError, Geofence, RallyPoint
from autopilot.mission.codec import mav_items_to_mission
from autopilot.mission.fence import fence_from_mav_items, rally_from_mav_items
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.wire import FENCE, MISSION, RALLY
from gcs.link.events import TransferHandle
from gcs.protocol.mission_client import MissionDownload, MissionUpload

Transfer = MissionUpload | MissionDownload
HOME_WAIT_S = 3.0
"""How long (GCS s) a finished download waits for the vehicle's HOME_POSITION."""
NO_HOME = ("the vehicle's home position is unknown (no HOME_POSITION received, "
           "MAV_CMD_GET_HOME_POSITION unanswered): cannot place its mission")
CAPABILITY = {FENCE: mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
              RALLY: mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY}
"""The AUTOPILOT_VERSION capability bit a vehicle needs for each mission_type."""
CAPABILITY_NAME = {FENCE: "MAV_PROTOCOL_CAPABILITY_MISSION_FENCE",
                   RALLY: "MAV_PROTOCOL_CAPABILITY_MISSION_RALLY"}
WHAT = {MISSION: "mission", FENCE: "fence", RALLY: "rally points"}


@dataclass
class PlanTransferHandle(TransferHandle):
    """A transfer of a mission and (when there are and the vehicle takes them) its fence
    and rally points. ``progress`` is the mission's; ``counts`` the items per type sent or
    received ('mission', 'fence', 'rally'); ``notes`` what was left out and why."""

    fence_items: list[MavItem] = field(default_factory=list)
    rally_items: list[MavItem] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Stage:
    """One mission_type's transfer of a job: a download, or an upload of ``fence``/``rally``
    (encoded when it starts, around the home known then) or of ``items``."""

    mission_type: int
    download: bool
    items: tuple[MavItem, ...] = ()
    fence: Geofence | None = None
    rally: tuple[RallyPoint, ...] = ()
    origin: Home | None = None  # None: the vehicle's home

    @property
    def clears(self) -> bool:
        """True for an upload with nothing in it (it clears what the vehicle holds)."""
        return (not self.download and self.mission_type != MISSION
                and (self.fence is None or self.fence.empty and self.fence.return_point is None)
                and not self.rally)


def has_fence(mission: Mission) -> bool:
    """True when ``mission`` has a fence to upload (a polygon, circle or return point)."""
    f = mission.fence
    return f is not None and (not f.empty or f.return_point is not None)


def stage_label(kind: str, mission_type: int) -> str:
    """'upload', 'fence upload', 'rally download': what TransferEvents call a stage."""
    return kind if mission_type == MISSION else f"{WHAT[mission_type].split()[0]} {kind}"


def downloaded_mission(handle: TransferHandle, home: Home) -> Mission | str:
    """The mission a finished download brought (with its fence and rally points for a
    ``PlanTransferHandle``), placed around ``home``; why not if it cannot be read."""
    try:
        mission = mav_items_to_mission(handle.items, home, name="vehicle")
    except MissionCodecError as exc:
        return f"cannot read the vehicle's mission: {exc}"
    if isinstance(handle, PlanTransferHandle):
        try:
            fence = fence_from_mav_items(handle.fence_items, home)
        except FenceError as exc:
            return f"cannot read the vehicle's fence: {exc}"
        try:
            rally = rally_from_mav_items(handle.rally_items, home)
        except FenceError as exc:
            return f"cannot read the vehicle's rally points: {exc}"
        keep = not fence.empty or fence.return_point is not None
        mission = replace(mission, fence=fence if keep else None, rally=rally)
    return mission


def counts_text(handle: TransferHandle, total: int) -> str:
    """'7 items', or '7 items; fence 5 items; rally 2 points'."""
    text = f"{total} items"
    counts = handle.counts if isinstance(handle, PlanTransferHandle) else {}
    if "fence" in counts:
        text += f"; fence {counts['fence']} items"
    if "rally" in counts:
        text += f"; rally {counts['rally']} points"
    return text


def same_items(a: tuple[MavItem, ...], b: list[MavItem]) -> bool:
    """True when ``b`` has ``a``'s items (command, frame, x, y): the same mission."""
    keys = ("command", "frame", "x", "y")
    return len(a) == len(b) and all(
        all(getattr(p, k) == getattr(q, k) for k in keys) for p, q in zip(a, b, strict=True))


def same_commands(a: tuple[MavItem, ...], b: list[MavItem]) -> bool:
    """True when ``a`` and ``b`` hold the same commands in the same order."""
    return [i.command for i in a] == [i.command for i in b]
