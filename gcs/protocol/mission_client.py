"""Ground side of the MAVLink mission protocol, I/O-free: the flight plan (mission_type 0),
the geofence (1) and the rally points (2), one transfer per type, as QGroundControl does.

``MissionUpload`` and ``MissionDownload`` are state machines: ``start(now_s)`` gives the first
message, ``handle(msg, now_s)`` reacts to one decoded vehicle message, ``poll(now_s)`` resends
on timeout.  Each returns the messages to send to the vehicle.  ``done`` is True once the
transfer has ended, successfully (``error`` None) or not (``error`` says why).  Times in s.
Retries: every ``RETRY_INTERVAL_S``, at most ``MAX_RETRIES`` per item, the vehicle's policy
(see ``autopilot.mission.wire``: it survives 30 % loss each way).

``mission_type`` goes into every message the GCS sends (COUNT, REQUEST_LIST, REQUEST_INT,
ITEM_INT, ACK), and messages of another type are ignored, so a fence transfer and a
stale mission reply cannot be confused.
"""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.mav_item import MavItem
from autopilot.mission.wire import (
    FENCE,
    MAX_RETRIES,
    MISSION,
    RALLY,
    RETRY_INTERVAL_S,
    decode_item,
    item_to_message,
)

Message = mavlink2.MAVLink_message
ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
TYPE_NAMES = {MISSION: "mission", FENCE: "fence", RALLY: "rally"}
"""The mission_types a transfer can carry, by name."""


def result_name(result: int) -> str:
    """MAV_MISSION_RESULT name, e.g. 'MAV_MISSION_DENIED'."""
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry else f"MAV_MISSION_RESULT {result}"


class _Transfer:
    """Addressing, timeout and retry bookkeeping shared by upload and download."""

    def __init__(
        self,
        target_sysid: int,
        target_compid: int,
        now_s: float,
        timeout_s: float,
        max_retries: int,
        sysid: int,
        compid: int,
        mission_type: int,
    ) -> None:
        if mission_type not in TYPE_NAMES:
            raise ValueError(f"mission_type must be 0 (mission), 1 (fence) or 2 (rally), "
                             f"got {mission_type}")
        self.mission_type = mission_type
        self.target = (target_sysid, target_compid)
        self.timeout_s = timeout_s
        self.max_retries = max_retries
        self.done = False
        self.error: str | None = None
        self._own = (sysid, compid)
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._sent_s = now_s
        self._retries = 0
        self._last: Message | None = None  # what poll() resends

    def poll(self, now_s: float) -> list[Message]:
        """Resend the last message after ``timeout_s``; give up after ``max_retries``."""
        if self.done or self._last is None or now_s - self._sent_s < self.timeout_s:
            return []
        if self._retries >= self.max_retries:
            self._finish("timeout")
            cancel = mavlink2.MAV_MISSION_OPERATION_CANCELLED
            return [self._mav.mission_ack_encode(*self.target, cancel, self.mission_type)]
        self._retries += 1
        self._sent_s = now_s
        return [self._last]

    def _accepts(self, msg: Message) -> bool:
        """From our vehicle, to us (or broadcast), about this transfer's mission_type."""
        if self.done or (msg.get_srcSystem(), msg.get_srcComponent()) != self.target:
            return False
        to = (getattr(msg, "target_system", 0), getattr(msg, "target_component", 0))
        mine = to[0] in (0, self._own[0]) and to[1] in (0, self._own[1])
        return mine and getattr(msg, "mission_type", MISSION) == self.mission_type

    def _send(self, msg: Message, now_s: float) -> list[Message]:
        self._last, self._sent_s = msg, now_s
        return [msg]

    def _finish(self, error: str | None = None) -> None:
        self.done, self.error = True, error


class MissionUpload(_Transfer):
    """Upload ``items`` (renumbered 0..n-1, given ``mission_type``) to the vehicle; an empty
    list clears that type (its mission, fence or rally points)."""

    def __init__(
        self,
        items: list[MavItem],
        target_sysid: int,
        target_compid: int,
        now_s: float,
        timeout_s: float = RETRY_INTERVAL_S,
        max_retries: int = MAX_RETRIES,
        sysid: int = 255,
        compid: int = 190,
        mission_type: int = MISSION,
    ) -> None:
        super().__init__(target_sysid, target_compid, now_s, timeout_s, max_retries, sysid, compid,
                         mission_type)
        self._items = [replace(it, seq=i, mission_type=mission_type)
                       for i, it in enumerate(items)]
        self._held = 0  # items the vehicle has confirmed by asking for a later one
        self._sent_last = False

    @property
    def progress(self) -> tuple[int, int]:
        """(items confirmed by the vehicle, total)."""
        return self._held, len(self._items)

    def start(self, now_s: float) -> list[Message]:
        """MISSION_COUNT opens the upload."""
        count = self._mav.mission_count_encode(*self.target, len(self._items),
                                               self.mission_type)
        return self._send(count, now_s)

    def handle(self, msg: Message, now_s: float) -> list[Message]:
        """Answer item requests (REQUEST_INT or legacy REQUEST) and the final ACK."""
        if not self._accepts(msg):
            return []
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.seq < len(self._items):
            self._retries = 0
            self._held = max(self._held, msg.seq)
            self._sent_last |= msg.seq == len(self._items) - 1
            item = item_to_message(self._mav, self._items[msg.seq], self.target)
            item.mission_type = self.mission_type  # whatever wire.py puts there
            return self._send(item, now_s)
        if kind == "MISSION_ACK":
            if msg.type != ACCEPTED:
                self._finish(f"vehicle answered {result_name(msg.type)}")
            elif self._sent_last or not self._items:  # else a stale ACK: ignore it
                self._held = len(self._items)
                self._finish()
        return []


class MissionDownload(_Transfer):
    """Download the vehicle's items of ``mission_type`` (mission, fence or rally points);
    ``items`` holds what has arrived so far."""

    def __init__(
        self,
        target_sysid: int,
        target_compid: int,
        now_s: float,
        timeout_s: float = RETRY_INTERVAL_S,
        max_retries: int = MAX_RETRIES,
        sysid: int = 255,
        compid: int = 190,
        mission_type: int = MISSION,
    ) -> None:
        super().__init__(target_sysid, target_compid, now_s, timeout_s, max_retries, sysid, compid,
                         mission_type)
        self._count: int | None = None
        self._items: list[MavItem] = []

    @property
    def items(self) -> list[MavItem]:
        """Items received, in order (the whole mission once done without error)."""
        return list(self._items)

    @property
    def progress(self) -> tuple[int, int]:
        """(items received, total; 0 until MISSION_COUNT arrives)."""
        return len(self._items), self._count or 0

    def start(self, now_s: float) -> list[Message]:
        """MISSION_REQUEST_LIST opens the download."""
        request = self._mav.mission_request_list_encode(*self.target, self.mission_type)
        return self._send(request, now_s)

    def handle(self, msg: Message, now_s: float) -> list[Message]:
        """Take MISSION_COUNT, then items in order (INT or legacy); error ACKs end it."""
        if not self._accepts(msg):
            return []
        kind = msg.get_type()
        if kind == "MISSION_COUNT" and self._count is None:
            self._count, self._retries = msg.count, 0
            return self._next(now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._count is not None:
            if msg.seq < len(self._items):
                return []  # duplicate
            if msg.seq > len(self._items):
                return self._next(now_s)  # out of sequence: drop it, ask for ours again
            self._items.append(replace(decode_item(msg), seq=msg.seq,
                                       mission_type=self.mission_type))
            self._retries = 0
            return self._next(now_s)
        if kind == "MISSION_ACK" and msg.type != ACCEPTED:
            self._finish(f"vehicle answered {result_name(msg.type)}")
        return []

    def _next(self, now_s: float) -> list[Message]:
        seq = len(self._items)
        if seq < self._count:
            request = self._mav.mission_request_int_encode(*self.target, seq, self.mission_type)
            return self._send(request, now_s)
        self._finish()
        return [self._mav.mission_ack_encode(*self.target, ACCEPTED, self.mission_type)]
