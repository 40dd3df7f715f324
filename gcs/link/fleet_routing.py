"""How ``gcs.link.fleet_link.FleetLink`` shares one transport and one .tlog between its
vehicles' links: which heartbeat makes a vehicle (``is_vehicle_heartbeat``), each
vehicle's routed view of the transport (``VehicleRoute``) and the shared .tlog
(``SharedTlog``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.link.peers import PeerPolicy
from gcs.files.tlog import TlogWriter

Message = mavlink2.MAVLink_message
FLEET_PEERS = PeerPolicy(max_peers=255, max_contacts=300)
"""A GCS's peer table: room for a vehicle per sysid (the vehicle's default is 16)."""
AUTOPILOT_COMPID = mavlink2.MAV_COMP_ID_AUTOPILOT1


def is_vehicle_heartbeat(msg: Message) -> bool:
    """A vehicle's autopilot heartbeat (compid 1, not a GCS, a real autopilot type)."""
    return (msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == AUTOPILOT_COMPID
            and msg.type != mavlink2.MAV_TYPE_GCS
            and msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID)


class SharedTlog:
    """The fleet's TlogWriter as each vehicle's: writes under a lock, close does nothing
    (the fleet closes the file)."""

    def __init__(self, writer: TlogWriter) -> None:
        self._writer = writer
        self._lock = threading.Lock()
        self.path = writer.path

    def write_message(self, msg: Message, wall_s: float) -> None:
        with self._lock:
            self._writer.write_message(msg, wall_s)

    def close(self) -> None:
        pass

    def close_file(self) -> None:
        with self._lock:
            self._writer.close()


class VehicleRoute:
    """One vehicle's view of the shared transport (``gcs.link.interface.Transport``):
    what the fleet routed to it, and sends to the peer its vehicle sends from.

    ``lock`` is the fleet's (held while it routes); ``transport`` the shared one (its
    ``stats`` and ``trusted`` are the route's); ``all_peers()`` its peers,
    ``unclaimed_peers()`` those no vehicle sends from, ``send(peer, msg)`` sends on it.
    """

    def __init__(self, lock: Any, transport: Any, all_peers: Callable[[], tuple[Any, ...]],
                 unclaimed_peers: Callable[[], tuple[Any, ...]],
                 send: Callable[[Any, Message], bool]) -> None:
        self._lock = lock
        self._all_peers, self._unclaimed_peers, self._send = all_peers, unclaimed_peers, send
        self.sysid: int | None = None  # None: not bound to a vehicle yet
        self.peer: Any = None
        self._inbox: list[tuple[Any, Message]] = []
        self.stats = getattr(transport, "stats", None)
        trusted = getattr(transport, "trusted", None)
        if trusted is not None:
            self.trusted = trusted

    def put(self, peer: Any, msg: Message) -> None:
        """Queue a routed message (the fleet's lock is held)."""
        self._inbox.append((peer, msg))

    @property
    def pending(self) -> bool:
        return bool(self._inbox)

    @property
    def peers(self) -> tuple[Any, ...]:
        with self._lock:
            if self.sysid is None:
                return self._unclaimed_peers()
            return (self.peer,) if self.peer in self._all_peers() else ()

    def receive(self) -> list[tuple[Any, Message]]:
        with self._lock:
            out, self._inbox = self._inbox, []
        return out

    def send(self, peer: Any, msg: Message) -> bool:
        return self._send(peer, msg)

    def broadcast(self, msg: Message) -> int:
        return sum(self._send(p, msg) for p in self.peers)

    def close(self) -> None:
        pass
