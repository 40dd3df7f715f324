"""The ground station's geofence and rally point transfers (mission_type 1 and 2): the
upload and download state machines against scripted replies (fake time), and against
the vehicle's own mission server over a lossy link. The link, headless `gcs
upload`/`download`, and what the app shows: tests/test_gcs_fence_link.py,
test_gcs_fence_headless.py, test_gcs_fence_display.py."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.fence import (
    fence_to_mav_items,
    rally_to_mav_items,
)
from autopilot.mission.mav_item import MavItem
from gcs.protocol.mission_client import MissionDownload, MissionUpload
from tests.support.gcs_fenced_mission import FENCE, HOME, RALLY_POINTS, key

R = mavlink2


class Vehicle:
    """Scripted vehicle replies, packed and parsed as the wire would deliver them."""

    def __init__(self) -> None:
        self.mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = R.MAVLink(None)

    def wire(self, msg):
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return decoded

    def __call__(self, name: str, *args):
        return self.wire(getattr(self.mav, f"{name}_encode")(*args))

    def item(self, item: MavItem, mission_type: int):
        msg = self.mav.mission_item_int_encode(
            255, 190, item.seq, item.frame, item.command, 0, 1, item.param1, item.param2,
            item.param3, item.param4, item.x, item.y, item.z, mission_type)
        return self.wire(msg)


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
    assert up.handle(v("mission_request_int", 255, 190, 0, 0), 0.1) == []
    for seq in range(len(items)):
        sent = only(up.handle(v("mission_request_int", 255, 190, seq, mission_type), 0.1),
                    "MISSION_ITEM_INT")
        assert (sent.seq, sent.mission_type, sent.command, sent.x, sent.y) == (
            seq, mission_type, items[seq].command, items[seq].x, items[seq].y)
    # an ACK about the mission (type 0) does not end a fence upload
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.2)
    assert not up.done
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, mission_type), 0.2)
    assert up.done and up.error is None and up.progress == (len(items), len(items))


def test_fence_upload_refused_and_timed_out():
    v = Vehicle()
    up = MissionUpload(fence_to_mav_items(FENCE, HOME), 1, 1, now_s=0.0, mission_type=1)
    up.start(0.0)
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_INVALID, 1), 0.1)
    assert up.done and up.error == "vehicle answered MAV_MISSION_INVALID"

    up = MissionUpload(rally_to_mav_items(RALLY_POINTS, HOME), 1, 1, now_s=0.0,
                       timeout_s=1.0, max_retries=1, mission_type=2)
    count = up.start(0.0)[0]
    assert up.poll(1.0) == [count]
    cancel = only(up.poll(2.0), "MISSION_ACK")
    assert (cancel.type, cancel.mission_type) == (R.MAV_MISSION_OPERATION_CANCELLED, 2)
    assert up.error == "timeout"


def test_download_of_rally_points_and_an_empty_fence():
    v = Vehicle()
    items = rally_to_mav_items(RALLY_POINTS, HOME)
    dl = MissionDownload(1, 1, now_s=0.0, mission_type=2)
    assert only(dl.start(0.0), "MISSION_REQUEST_LIST").mission_type == 2
    assert dl.handle(v("mission_count", 255, 190, 5, 0), 0.1) == []  # the mission's count
    req = only(dl.handle(v("mission_count", 255, 190, 2, 2), 0.1), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (0, 2)
    assert dl.handle(v.item(items[0], 0), 0.2) == []  # a mission item: not ours
    req = only(dl.handle(v.item(items[0], 2), 0.2), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (1, 2)
    ack = only(dl.handle(v.item(items[1], 2), 0.3), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 2)
    assert dl.done and dl.error is None and dl.items == items

    dl = MissionDownload(1, 1, now_s=0.0, mission_type=1)
    dl.start(0.0)
    ack = only(dl.handle(v("mission_count", 255, 190, 0, 1), 0.1), "MISSION_ACK")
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
