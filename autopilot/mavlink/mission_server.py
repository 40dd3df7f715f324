"""Vehicle side of the MAVLink mission protocol, I/O-free: missions (mission_type 0),
the geofence (1) and rally points (2).

Follows https://mavlink.io/en/services/mission.html: upload (COUNT, REQUEST_INT/ITEM_INT, ACK)
with re-requests on timeout and atomic commit, stateless download from the committed items,
CLEAR_ALL (255 clears all three).  Each type has its own store and version; one upload runs
at a time.  A finished fence or rally upload is validated whole (``autopilot.mission.fence``:
polygons of 3 or more vertices whose count agrees with param1, finite coordinates and
radii) before it is committed; a refused one is answered MISSION_ACK INVALID (or the
offending param's error) and the stored fence stays.  Fence and rally items are checked
item by item only for their command, frame and finite x/y.  Legacy messages as ArduPilot
does: MISSION_ITEM is accepted on upload, and MISSION_REQUEST is answered with MISSION_ITEM.
MISSION_SET_CURRENT / MISSION_CURRENT belong to the vehicle's plan and are ignored here
(``mission_bridge`` decodes a committed mission for the vehicle and numbers its progress).

Message encoding, validation and the retry policy are ``autopilot.mission.wire``, which
the ground station's side (``gcs.protocol.mission_client``) shares.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Sequence
from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.areas import FenceError, Geofence, RallyPoint
from autopilot.mission.fence import (
    CMD_RALLY_POINT,
    FENCE_COMMANDS,
    fence_from_mav_items,
    rally_from_mav_items,
)
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from autopilot.mission.wire import (
    ACCEPTED,
    ALL_TYPES,
    FENCE,
    GLOBAL_FRAMES,
    MAX_RETRIES,
    MISSION,
    RALLY,
    RETRY_INTERVAL_S,
    check_message,
    decode_item,
    item_to_message,
)

Message = mavlink2.MAVLink_message
Outgoing = list[tuple[Hashable, Message]]
Client = tuple[int, int]  # (sysid, compid) of the sender
STORED_TYPES = (MISSION, FENCE, RALLY)
TYPE_COMMANDS = {FENCE: FENCE_COMMANDS, RALLY: frozenset({CMD_RALLY_POINT})}


@dataclass
class _Upload:
    """An upload in progress from one client (link + sysid/compid)."""

    peer: Hashable
    client: Client
    count: int
    sent_s: float
    mission_type: int = MISSION
    items: list[MavItem] = field(default_factory=list)
    legacy: bool = False  # request with MISSION_REQUEST instead of MISSION_REQUEST_INT
    retries: int = 0


def check_area_message(msg: Message) -> int:
    """MAV_MISSION_RESULT for one fence or rally item: its command, a global frame, and
    finite x/y (a legacy MISSION_ITEM's float lat/lon).  The whole upload is validated
    by ``autopilot.mission.fence`` when it is complete."""
    if msg.command not in TYPE_COMMANDS[msg.mission_type]:
        return mavlink2.MAV_MISSION_UNSUPPORTED
    if msg.frame not in GLOBAL_FRAMES:
        return mavlink2.MAV_MISSION_UNSUPPORTED_FRAME
    if not math.isfinite(msg.x):
        return mavlink2.MAV_MISSION_INVALID_PARAM5_X
    if not math.isfinite(msg.y):
        return mavlink2.MAV_MISSION_INVALID_PARAM6_Y
    return ACCEPTED


class MissionServer:
    """Vehicle store of missions, fence and rally points, and the transfer state machine
    (one upload at a time).

    ``items`` / ``version`` are the committed mission and its version (it increments on
    every commit or clear); ``stored[t]`` / ``versions[t]`` the same for each type.
    ``fence`` and ``rally`` are the committed fence and rally points decoded about
    ``home`` (the vehicle's; set it before the first upload).
    """

    def __init__(
        self,
        capacity: int = 1000,
        sysid: int = 1,
        compid: int = 1,
        item_timeout_s: float = RETRY_INTERVAL_S,
        max_retries: int = MAX_RETRIES,
        home: Home | None = None,
    ) -> None:
        self.capacity = capacity
        self.sysid, self.compid = sysid, compid
        self.item_timeout_s = item_timeout_s
        self.max_retries = max_retries
        self.home = home or Home()
        self.stored: dict[int, tuple[MavItem, ...]] = {t: () for t in STORED_TYPES}
        self.versions: dict[int, int] = {t: 0 for t in STORED_TYPES}
        self.fence: Geofence | None = None
        self.rally: tuple[RallyPoint, ...] = ()
        self.last_error = ""
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._upload: _Upload | None = None
        self._finished: tuple[Hashable, Client, int, int] | None = None  # last upload's end

    @property
    def items(self) -> tuple[MavItem, ...]:
        """The committed mission (mission_type 0)."""
        return self.stored[MISSION]

    @property
    def version(self) -> int:
        """Version of the committed mission (mission_type 0)."""
        return self.versions[MISSION]

    @property
    def uploading(self) -> bool:
        """True while an upload is in progress."""
        return self._upload is not None

    def handle(self, msg: Message, now_s: float, peer: Hashable) -> Outgoing:
        """Process one decoded message from ``peer``; return (peer, reply) pairs."""
        handler = self._HANDLERS.get(msg.get_type())
        if handler is None or msg.target_system not in (0, self.sysid):
            return []
        if msg.target_component not in (0, self.compid):
            return []
        client = (msg.get_srcSystem(), msg.get_srcComponent())
        return [(peer, reply) for reply in handler(self, msg, now_s, peer, client)]

    def poll(self, now_s: float) -> Outgoing:
        """Re-request the missing item on timeout; abandon after ``max_retries``."""
        up = self._upload
        if up is None or now_s - up.sent_s < self.item_timeout_s:
            return []
        if up.retries >= self.max_retries:
            self._upload = None  # committed items untouched
            # Cancel only a client that took part; one that never sent an item is gone or
            # was a stale duplicate COUNT, and an ACK could abort its next transfer.
            if not up.items:
                return []
            return [(up.peer, self._ack(up.client, mavlink2.MAV_MISSION_OPERATION_CANCELLED,
                                        up.mission_type))]
        up.retries += 1
        # Alternate the request kind on retries: PX4-style clients wait for REQUEST_INT,
        # ArduPilot-era scripts for REQUEST; the kind that gets an answer is kept.
        up.legacy = not up.legacy
        return [(up.peer, self._request(now_s))]

    # --- handlers: (msg, now_s, peer, client) -> replies to the same peer -----------------

    def _on_count(
        self, msg: Message, now_s: float, peer: Hashable, client: Client
    ) -> list[Message]:
        mtype = msg.mission_type
        if mtype not in STORED_TYPES:
            return [self._ack(client, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)]
        if self._busy_for(peer, client):
            return [self._ack(client, mavlink2.MAV_MISSION_DENIED, mtype)]
        self._upload = None  # the same client may restart its upload at any time
        if msg.count > self.capacity:
            return [self._ack(client, mavlink2.MAV_MISSION_NO_SPACE, mtype)]
        if msg.count == 0:
            self._commit(mtype, ())
            return [self._ack(client, ACCEPTED, mtype)]
        self._finished = None
        self._upload = _Upload(peer, client, msg.count, now_s, mtype)
        return [self._request(now_s)]

    def _on_item(self, msg: Message, now_s: float, peer: Hashable, client: Client) -> list[Message]:
        up = self._upload
        mtype = msg.mission_type
        if up is None or (up.peer, up.client) != (peer, client) or mtype != up.mission_type:
            # A repeated last item means our ACK was lost: send it again.
            if self._finished == (peer, client, mtype, msg.seq):
                return [self._ack(client, ACCEPTED, mtype)]
            return []
        expected = len(up.items)
        if msg.seq < expected:
            return []  # duplicate of an item we hold; re-requesting would feed a storm
        if msg.seq > expected:
            return [self._request(now_s)]  # out of sequence: drop it, ask for ours
        result = check_message(msg) if mtype == MISSION else check_area_message(msg)
        if result != ACCEPTED:
            self._upload = None  # errors are unrecoverable; the stored items stay
            return [self._ack(client, result, mtype)]
        up.items.append(replace(decode_item(msg), seq=expected, mission_type=mtype))
        up.retries = 0
        up.legacy = up.legacy or msg.get_type() == "MISSION_ITEM"
        if len(up.items) < up.count:
            return [self._request(now_s)]
        self._upload = None
        result = self._validate(mtype, up.items)
        if result != ACCEPTED:
            return [self._ack(client, result, mtype)]
        self._commit(mtype, tuple(up.items))
        self._finished = (peer, client, mtype, up.count - 1)
        return [self._ack(client, ACCEPTED, mtype)]

    def _on_request_list(
        self, msg: Message, now_s: float, peer: Hashable, client: Client
    ) -> list[Message]:
        mtype = msg.mission_type
        if mtype not in STORED_TYPES:
            return [self._ack(client, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)]
        return [self._mav.mission_count_encode(*client, len(self.stored[mtype]), mtype)]

    def _on_request(
        self, msg: Message, now_s: float, peer: Hashable, client: Client
    ) -> list[Message]:
        mtype = msg.mission_type
        if mtype not in STORED_TYPES:
            return [self._ack(client, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)]
        items = self.stored[mtype]
        if msg.seq >= len(items):
            return [self._ack(client, mavlink2.MAV_MISSION_INVALID_SEQUENCE, mtype)]
        legacy = msg.get_type() == "MISSION_REQUEST"
        return [item_to_message(self._mav, items[msg.seq], client, legacy)]

    def _on_ack(self, msg: Message, now_s: float, peer: Hashable, client: Client) -> list[Message]:
        up = self._upload
        if (up is None or (up.peer, up.client) != (peer, client)
                or msg.mission_type != up.mission_type):
            return []  # e.g. the optional ACK that ends a download
        if msg.type == mavlink2.MAV_MISSION_UNSUPPORTED and up.legacy:
            up.legacy = False  # MAVSDK's way to say "use MISSION_REQUEST_INT"
            return [self._request(now_s)]
        if msg.type != ACCEPTED:
            self._upload = None  # the client cancelled; the stored items stay
        return []

    def _on_clear(
        self, msg: Message, now_s: float, peer: Hashable, client: Client
    ) -> list[Message]:
        mtype = msg.mission_type
        if mtype not in (*STORED_TYPES, ALL_TYPES):
            return [self._ack(client, mavlink2.MAV_MISSION_UNSUPPORTED, mtype)]
        if self._busy_for(peer, client):
            return [self._ack(client, mavlink2.MAV_MISSION_DENIED, mtype)]
        for t in STORED_TYPES if mtype == ALL_TYPES else (mtype,):
            self._commit(t, ())
        return [self._ack(client, ACCEPTED, mtype)]

    _HANDLERS = {
        "MISSION_COUNT": _on_count,
        "MISSION_ITEM_INT": _on_item,
        "MISSION_ITEM": _on_item,
        "MISSION_REQUEST_LIST": _on_request_list,
        "MISSION_REQUEST_INT": _on_request,
        "MISSION_REQUEST": _on_request,
        "MISSION_ACK": _on_ack,
        "MISSION_CLEAR_ALL": _on_clear,
    }

    # --- helpers ------------------------------------------------------------------------

    def _busy_for(self, peer: Hashable, client: Client) -> bool:
        up = self._upload
        return up is not None and (up.peer, up.client) != (peer, client)

    def _validate(self, mtype: int, items: Sequence[MavItem]) -> int:
        """ACCEPTED, or the MAV_MISSION_RESULT refusing a whole fence or rally upload
        (``last_error`` says why)."""
        if mtype == MISSION:
            return ACCEPTED
        try:
            if mtype == FENCE:
                fence_from_mav_items(items, self.home)
            else:
                rally_from_mav_items(items, self.home)
        except FenceError as exc:
            self.last_error = str(exc)
            return mavlink2.MAV_MISSION_INVALID
        return ACCEPTED

    def _commit(self, mtype: int, items: tuple[MavItem, ...]) -> None:
        self.stored[mtype] = items
        if mtype == FENCE:
            fence = fence_from_mav_items(items, self.home)
            self.fence = None if fence.empty and fence.return_point is None else fence
        elif mtype == RALLY:
            self.rally = rally_from_mav_items(items, self.home)
        self.versions[mtype] += 1
        self._upload = None
        self._finished = None

    def _request(self, now_s: float) -> Message:
        up = self._upload
        up.sent_s = now_s
        if up.legacy:
            return self._mav.mission_request_encode(*up.client, len(up.items), up.mission_type)
        return self._mav.mission_request_int_encode(*up.client, len(up.items),
                                                    up.mission_type)

    def _ack(self, client: Client, result: int, mission_type: int = MISSION) -> Message:
        return self._mav.mission_ack_encode(*client, result, mission_type)
