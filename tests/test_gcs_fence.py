"""The ground station's geofence and rally point transfers (mission_type 1 and 2): the
upload and download state machines against the real vehicle (its VehicleProtocol and
mission server, in-process, fake time), with messages of another mission_type slipped
in between its replies, and against the vehicle's own mission server over a lossy link.
The link, headless `gcs upload`/`download`, and what the app shows:
tests/test_gcs_fence_link.py, test_gcs_fence_headless.py, test_gcs_fence_display.py."""

from __future__ import annotations

from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.fence import (
    fence_to_mav_items,
    rally_to_mav_items,
)
from autopilot.mission.mav_item import MavItem
from gcs.protocol.mission_client import MissionDownload, MissionUpload
from tests.support.gcs_fenced_mission import FENCE, HOME, RALLY_POINTS, key
from tests.support.gcs_real_vehicle import LinkVehicle

R = mavlink2
TRANSFER = frozenset({"MISSION_COUNT", "MISSION_REQUEST", "MISSION_REQUEST_INT",
                      "MISSION_ITEM", "MISSION_ITEM_INT", "MISSION_ACK"})
"""The mission transfer's messages (a vehicle also sends MISSION_CURRENT, texts...)."""


class Vehicle:
    """The real vehicle (a LinkVehicle) as a ground station's transfer meets it: the
    GCS's messages delivered as packed, its transfer replies as parsed. ``stray`` and
    ``stray_item`` build what it never sends mid-transfer (a message of another
    mission_type, from its sysid), to show the state machines ignore it."""

    def __init__(self) -> None:
        self.real = LinkVehicle()
        self.gcs = R.MAVLink(None, srcSystem=255, srcComponent=190)
        self.mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = R.MAVLink(None)

    def send(self, msgs: list, now: float) -> list:
        """Deliver the GCS's ``msgs`` at ``now`` (s); the vehicle's transfer replies."""
        for msg in msgs:
            buf = msg.pack(self.gcs)
            self.gcs.seq = (self.gcs.seq + 1) % 256
            self.real.deliver(buf, now)
        out, self.real.outbox = self.real.outbox, []
        return [m for m in out if m.get_type() in TRANSFER]

    def transfer(self, transfer, now: float) -> None:
        """Run ``transfer`` to its end against the vehicle (nothing lost)."""
        replies = self.send(transfer.start(now), now)
        while not transfer.done:
            assert replies, "the transfer stalled"
            replies = self.send([m for r in replies for m in transfer.handle(r, now)], now)

    def _wire(self, msg):
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return decoded

    def stray(self, name: str, *args):
        return self._wire(getattr(self.mav, f"{name}_encode")(*args))

    def stray_item(self, item: MavItem, mission_type: int):
        return self._wire(self.mav.mission_item_int_encode(
            255, 190, item.seq, item.frame, item.command, 0, 1, item.param1, item.param2,
            item.param3, item.param4, item.x, item.y, item.z, mission_type))


def only(msgs: list, kind: str):
    assert [m.get_type() for m in msgs] == [kind], msgs
    return msgs[0]


@pytest.mark.parametrize("mission_type, items", [
    (1, fence_to_mav_items(FENCE, HOME)), (2, rally_to_mav_items(RALLY_POINTS, HOME))])
def test_upload_of_fence_and_rally_carries_the_mission_type(mission_type, items):
    v = Vehicle()
    up = MissionUpload(items, 1, 1, now_s=0.0, mission_type=mission_type)
    count = only(up.start(0.0), "MISSION_COUNT")
    assert (count.count, count.mission_type) == (len(items), mission_type)
    # a request for the flight plan (type 0) is not ours
    assert up.handle(v.stray("mission_request_int", 255, 190, 0, 0), 0.1) == []
    replies = v.send([count], 0.1)
    for seq in range(len(items)):
        req = only(replies, "MISSION_REQUEST_INT")
        assert (req.seq, req.mission_type) == (seq, mission_type)
        sent = only(up.handle(req, 0.1), "MISSION_ITEM_INT")
        assert (sent.seq, sent.mission_type, sent.command, sent.x, sent.y) == (
            seq, mission_type, items[seq].command, items[seq].x, items[seq].y)
        replies = v.send([sent], 0.1)
    ack = only(replies, "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, mission_type)
    # an ACK about the mission (type 0) does not end a fence upload
    up.handle(v.stray("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.2)
    assert not up.done
    up.handle(ack, 0.2)
    assert up.done and up.error is None and up.progress == (len(items), len(items))
    assert list(map(key, v.real.stored(mission_type))) == list(map(key, items))
    assert v.real.stored(0) == ()


def test_fence_upload_refused_and_timed_out():
    v = Vehicle()
    fence = fence_to_mav_items(FENCE, HOME)  # the exclusion triangle loses a vertex,
    cut = [it.command for it in fence].index(R.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION)
    short = [replace(it, seq=i) for i, it in enumerate(fence[:cut] + fence[cut + 1:])]
    assert [it.param1 for it in short[cut:cut + 2]] == [3.0, 3.0]  # still "of 3"
    up = MissionUpload(short, 1, 1, now_s=0.0, mission_type=1)
    v.transfer(up, 0.0)  # the vehicle refuses the whole fence when it has it all
    assert up.done and up.error == "vehicle answered MAV_MISSION_INVALID"
    assert v.real.stored(1) == () and v.real.vehicle.fence is None

    up = MissionUpload(rally_to_mav_items(RALLY_POINTS, HOME), 1, 1, now_s=0.0,
                       timeout_s=1.0, max_retries=1, mission_type=2)
    count = up.start(0.0)[0]  # and nobody answers
    assert up.poll(1.0) == [count]
    cancel = only(up.poll(2.0), "MISSION_ACK")
    assert (cancel.type, cancel.mission_type) == (R.MAV_MISSION_OPERATION_CANCELLED, 2)
    assert up.error == "timeout"


def test_download_of_rally_points_and_an_empty_fence():
    v = Vehicle()
    items = rally_to_mav_items(RALLY_POINTS, HOME)
    stored = MissionUpload(items, 1, 1, now_s=0.0, mission_type=2)
    v.transfer(stored, 0.0)
    assert stored.error is None
    dl = MissionDownload(1, 1, now_s=0.0, mission_type=2)
    ask = only(dl.start(0.0), "MISSION_REQUEST_LIST")
    assert ask.mission_type == 2
    assert dl.handle(v.stray("mission_count", 255, 190, 5, 0), 0.1) == []  # the mission's
    count = only(v.send([ask], 0.1), "MISSION_COUNT")
    req = only(dl.handle(count, 0.1), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (0, 2)
    first = only(v.send([req], 0.2), "MISSION_ITEM_INT")
    assert dl.handle(v.stray_item(items[0], 0), 0.2) == []  # a mission item: not ours
    req = only(dl.handle(first, 0.2), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (1, 2)
    ack = only(dl.handle(only(v.send([req], 0.3), "MISSION_ITEM_INT"), 0.3), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 2)
    assert v.send([ack], 0.3) == []  # the vehicle takes the closing ACK without a word
    assert dl.done and dl.error is None and dl.items == items

    dl = MissionDownload(1, 1, now_s=0.0, mission_type=1)
    count = only(v.send(dl.start(0.4), 0.4), "MISSION_COUNT")  # no fence stored
    ack = only(dl.handle(count, 0.4), "MISSION_ACK")
    assert ack.mission_type == 1 and dl.done and dl.items == []


def test_unknown_mission_type_is_refused():
    with pytest.raises(ValueError, match="mission_type must be 0 .* got 3"):
        MissionUpload([], 1, 1, now_s=0.0, mission_type=3)
    with pytest.raises(ValueError, match="mission_type"):
        MissionDownload(1, 1, now_s=0.0, mission_type=255)


# ---- against the vehicle's own mission server, over a lossy link ----------------------


@pytest.mark.parametrize("seed", range(3))
def test_fence_and_rally_round_trip_with_the_vehicles_server_over_loss(seed):
    """GCS state machines against ``autopilot.mavlink.mission_server`` (mission_type 1
    and 2 stored per type): 30 % loss, duplicates, reordering."""
    from autopilot.mavlink.mission_server import MissionServer
    from tests.support.lossy_memory_link import LossyLink, run

    server = MissionServer(home=HOME)
    link = LossyLink(seed, loss=0.3, dup=0.1)
    fence_items = fence_to_mav_items(FENCE, HOME)
    rally_items = rally_to_mav_items(RALLY_POINTS, HOME)
    now = 0.0
    for mtype, items in ((1, fence_items), (2, rally_items)):
        up = MissionUpload(items, 1, 1, now_s=now, mission_type=mtype)
        now = run(link, server, up, now)
        assert up.error is None and up.progress == (len(items), len(items))
        assert list(map(key, server.stored[mtype])) == list(map(key, items))
    assert len(server.rally) == 2 and server.rally[0].north_m == pytest.approx(10.0, abs=0.02)
    assert server.fence is not None and len(server.fence.polygons) == 2
    for mtype, items in ((1, fence_items), (2, rally_items)):
        dl = MissionDownload(1, 1, now_s=now, mission_type=mtype)
        now = run(link, server, dl, now)
        assert dl.error is None and list(map(key, dl.items)) == list(map(key, items))
        assert {it.mission_type for it in dl.items} == {mtype}
    assert server.items == ()  # the flight plan untouched
