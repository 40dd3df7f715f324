"""Ground-side mission transfer: scripted vehicle replies, and end to end over a lossy link."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_server import MissionServer
from autopilot.mission.mav_item import MavItem
from autopilot.mission.wire import item_to_message
from gcs.protocol.mission_client import MissionDownload, MissionUpload
from tests.support.lossy_memory_link import LossyLink, run

R = mavlink2


class Vehicle:
    """Scripted vehicle replies, encoded and decoded as a link would deliver them."""

    def __init__(self, sysid: int = 1, compid: int = 1) -> None:
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.parser = mavlink2.MAVLink(None)

    def wire(self, msg):
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return decoded

    def __call__(self, name: str, *args):
        return self.wire(getattr(self.mav, f"{name}_encode")(*args))


def mission(n: int) -> list[MavItem]:
    """Takeoff, waypoints, speed changes, loiters, land; float32-exact values."""
    items = [MavItem(0, 6, 22, z=10.0, x=473_977_420, y=85_455_940)]
    for i in range(1, n - 1):
        if i % 10 == 5:
            items.append(MavItem(i, 2, 178, param1=1.0, param2=0.5 * (i % 9), param3=-1.0))
        elif i % 10 == 7:
            items.append(MavItem(i, 3, 19, param1=2.5, x=473_977_000 + i, y=85_456_000, z=15.0))
        else:
            x, y = 473_977_420 + 37 * i, 85_455_940 - 11 * i
            items.append(MavItem(i, 6, 16, param1=0.25 * (i % 4), x=x, y=y, z=10.0 + i % 13))
    items.append(MavItem(n - 1, 6, 21, x=473_977_420, y=85_455_940))
    return items


def only(msgs: list, kind: str):
    assert [m.get_type() for m in msgs] == [kind], msgs
    return msgs[0]


@pytest.fixture
def vehicle() -> Vehicle:
    return Vehicle()


def test_upload_scripted(vehicle):
    items = mission(3)
    up = MissionUpload(items, 1, 1, now_s=0.0)
    count = only(up.start(0.0), "MISSION_COUNT")
    assert (count.target_system, count.target_component, count.count) == (1, 1, 3)
    for seq in range(3):
        item = only(
            up.handle(vehicle("mission_request_int", 255, 190, seq, 0), 0.1), "MISSION_ITEM_INT"
        )
        assert (item.seq, item.x, item.command) == (seq, items[seq].x, items[seq].command)
        assert up.progress == (seq, 3) and not up.done
    assert up.handle(vehicle("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.2) == []
    assert up.done and up.error is None and up.progress == (3, 3)
    assert (
        up.poll(100.0) == [] and up.handle(vehicle("mission_request_int", 255, 190, 0, 0), 1) == []
    )


def test_upload_answers_legacy_request_with_item_int(vehicle):
    up = MissionUpload(mission(2), 1, 1, now_s=0.0)
    up.start(0.0)
    item = only(up.handle(vehicle("mission_request", 255, 190, 1, 0), 0.1), "MISSION_ITEM_INT")
    assert item.seq == 1


def test_upload_ignores_strangers_and_stale_acks(vehicle):
    up = MissionUpload(mission(2), 1, 1, now_s=0.0)
    up.start(0.0)
    assert up.handle(Vehicle(sysid=2)("mission_request_int", 255, 190, 0, 0), 0.1) == []
    assert up.handle(vehicle("mission_request_int", 254, 190, 0, 0), 0.1) == []  # other GCS
    assert up.handle(vehicle("mission_request_int", 255, 190, 0, 1), 0.1) == []  # fence
    assert up.handle(vehicle("mission_request_int", 255, 190, 9, 0), 0.1) == []  # out of range
    up.handle(vehicle("mission_request_int", 255, 190, 0, 0), 0.1)
    up.handle(vehicle("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.2)
    assert not up.done  # ACCEPTED before the last item was asked for is stale


def test_upload_error_ack(vehicle):
    up = MissionUpload(mission(2000), 1, 1, now_s=0.0)
    up.start(0.0)
    up.handle(vehicle("mission_ack", 255, 190, R.MAV_MISSION_NO_SPACE, 0), 0.1)
    assert up.done and up.error == "vehicle answered MAV_MISSION_NO_SPACE"


def test_upload_timeouts_resend_then_give_up(vehicle):
    up = MissionUpload(mission(2), 1, 1, now_s=0.0, timeout_s=1.5, max_retries=2)
    count = up.start(0.0)[0]
    assert up.poll(1.4) == []
    assert up.poll(1.5) == [count] and up.poll(3.0) == [count]
    cancel = only(up.poll(4.5), "MISSION_ACK")
    assert cancel.type == R.MAV_MISSION_OPERATION_CANCELLED and (cancel.target_system == 1)
    assert up.done and up.error == "timeout"


def test_upload_lost_final_ack_resends_last_item(vehicle):
    up = MissionUpload(mission(2), 1, 1, now_s=0.0)
    up.start(0.0)
    up.handle(vehicle("mission_request_int", 255, 190, 0, 0), 0.1)
    last = up.handle(vehicle("mission_request_int", 255, 190, 1, 0), 0.2)[0]
    assert up.poll(1.8) == [last]  # the vehicle answers a repeated last item with its ACK


def test_empty_upload_clears(vehicle):
    up = MissionUpload([], 1, 1, now_s=0.0)
    assert only(up.start(0.0), "MISSION_COUNT").count == 0
    up.handle(vehicle("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.1)
    assert up.done and up.error is None


def test_download_scripted_with_legacy_duplicate_and_gap(vehicle):
    items = mission(3)
    dl = MissionDownload(1, 1, now_s=0.0)
    assert only(dl.start(0.0), "MISSION_REQUEST_LIST").target_system == 1
    assert (
        only(dl.handle(vehicle("mission_count", 255, 190, 3, 0), 0.1), "MISSION_REQUEST_INT").seq
        == 0
    )
    assert dl.progress == (0, 3)
    item0 = vehicle.wire(item_to_message(vehicle.mav, items[0], (255, 190)))
    assert only(dl.handle(item0, 0.2), "MISSION_REQUEST_INT").seq == 1
    assert dl.handle(item0, 0.2) == []  # duplicate
    item2 = vehicle.wire(item_to_message(vehicle.mav, items[2], (255, 190)))
    assert only(dl.handle(item2, 0.3), "MISSION_REQUEST_INT").seq == 1  # gap: ask again
    legacy1 = vehicle.wire(item_to_message(vehicle.mav, items[1], (255, 190), legacy=True))
    dl.handle(legacy1, 0.4)
    assert dl.handle(vehicle("mission_count", 255, 190, 7, 0), 0.4) == []  # late duplicate COUNT
    done = only(dl.handle(item2, 0.5), "MISSION_ACK")
    assert done.type == R.MAV_MISSION_ACCEPTED and dl.done and dl.error is None
    assert dl.items[0] == items[0] and dl.items[2] == items[2] and dl.progress == (3, 3)
    assert abs(dl.items[1].x - items[1].x) <= 30  # legacy float degrees


def test_download_empty_timeout_and_error(vehicle):
    dl = MissionDownload(1, 1, now_s=0.0)
    dl.start(0.0)
    assert only(dl.handle(vehicle("mission_count", 255, 190, 0, 0), 0.1), "MISSION_ACK").type == 0
    assert dl.done and dl.items == [] and dl.error is None

    dl = MissionDownload(1, 1, now_s=0.0, max_retries=1)
    dl.start(0.0)
    req = dl.handle(vehicle("mission_count", 255, 190, 2, 0), 0.1)
    assert dl.poll(1.6) == req
    assert only(dl.poll(3.1), "MISSION_ACK").type == R.MAV_MISSION_OPERATION_CANCELLED
    assert dl.error == "timeout"

    dl = MissionDownload(1, 1, now_s=0.0)
    dl.start(0.0)
    dl.handle(vehicle("mission_ack", 255, 190, R.MAV_MISSION_INVALID_SEQUENCE, 0), 0.1)
    assert dl.done and dl.error == "vehicle answered MAV_MISSION_INVALID_SEQUENCE"


# --- end to end -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(20))
def test_300_items_survive_a_lossy_duplicating_reordering_link(seed):
    # 30 % loss both ways makes each request/item round trip fail about half the time, so
    # the spec's usual 5 retries would abandon ~1 item in 57; the defaults (32 retries per
    # item, every 0.25 s: see autopilot.mavlink.mission_server) are made for this.
    items = mission(300)
    server = MissionServer()
    link = LossyLink(seed, loss=0.3, dup=0.1)
    up = MissionUpload(items, 1, 1, now_s=0.0)
    now = run(link, server, up, 0.0)
    assert up.error is None and up.progress == (300, 300)
    assert server.items == tuple(items)

    dl = MissionDownload(1, 1, now_s=now)
    run(link, server, dl, now)
    assert dl.error is None and dl.items == items


def test_round_trip_on_a_clean_link_with_spec_defaults():
    items = mission(50)
    server, link = MissionServer(), LossyLink(0, loss=0.0, dup=0.0)
    up = MissionUpload(items, 1, 1, now_s=0.0)
    now = run(link, server, up, 0.0)
    assert up.error is None and server.items == tuple(items) and server.version == 1
    dl = MissionDownload(1, 1, now_s=now)
    run(link, server, dl, now)
    assert dl.items == items
