"""A scripted client of the vehicle's ``MissionServer`` (``Gcs``: messages packed and
parsed as a link delivers them), a mission of ``n`` waypoints, and helpers to read the
one reply expected and a MISSION_ACK."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_server import MissionServer
from autopilot.mission.mav_item import MavItem
from autopilot.mission.wire import item_to_message


class Gcs:
    """A scripted client: encodes messages as a real link would deliver them to the server."""

    def __init__(self, sysid: int = 255, compid: int = 190, peer: str = "udp:a") -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink2.MAVLink(None)
        self.peer = peer

    def send(self, server: MissionServer, name: str, *args, now: float = 0.0) -> list:
        msg = getattr(self.mav, f"{name}_encode")(*args)
        return self.deliver(server, msg, now)

    def deliver(self, server: MissionServer, msg, now: float = 0.0) -> list:
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        replies = server.handle(decoded, now, self.peer)
        assert all(peer == self.peer for peer, _ in replies)
        return [m for _, m in replies]

    def item(self, server: MissionServer, item: MavItem, now: float = 0.0, legacy=False) -> list:
        return self.deliver(server, item_to_message(self.mav, item, (1, 1), legacy), now)

    def upload(self, server: MissionServer, items: list[MavItem]) -> list:
        replies = self.send(server, "mission_count", 1, 1, len(items), 0)
        for it in items:
            replies = self.item(server, it)
        return replies


def wp(seq: int, lat: float = 47.3977, lon: float = 8.5456, alt: float = 10.0, **kw) -> MavItem:
    """NAV_WAYPOINT in GLOBAL_RELATIVE_ALT_INT."""
    fields = dict(frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=alt)
    return MavItem(seq=seq, **(fields | kw))


def mission(n: int) -> list[MavItem]:
    return [wp(i, lat=47.0 + i * 1e-4, alt=5.0 + i, param1=0.5 * i) for i in range(n)]


def only(replies: list, kind: str):
    assert [m.get_type() for m in replies] == [kind], replies
    return replies[0]


def ack(replies: list, mission_type: int = 0, to: int = 255) -> int:
    m = only(replies, "MISSION_ACK")
    assert (m.target_system, m.target_component, m.mission_type) == (to, 190, mission_type)
    return m.type
