"""Vehicle-side mission protocol: scripted exchanges with fake time."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_server import MissionServer
from autopilot.mission.mav_item import MavItem
from autopilot.mission.wire import decode_item
from tests.support.mission_server_client import Gcs, ack, mission, only, wp

R = mavlink2  # MAV_MISSION_* result codes


@pytest.fixture
def server() -> MissionServer:
    return MissionServer()


@pytest.fixture
def gcs() -> Gcs:
    return Gcs()


def test_upload_then_download_round_trip(server, gcs):
    items = mission(3)
    req = only(gcs.send(server, "mission_count", 1, 1, 3, 0), "MISSION_REQUEST_INT")
    assert (req.target_system, req.target_component, req.seq) == (255, 190, 0)
    for i, it in enumerate(items[:-1]):
        assert only(gcs.item(server, it), "MISSION_REQUEST_INT").seq == i + 1
        assert server.items == () and server.uploading  # nothing visible before completion
    assert ack(gcs.item(server, items[-1])) == R.MAV_MISSION_ACCEPTED
    assert server.items == tuple(items) and server.version == 1 and not server.uploading

    assert only(gcs.send(server, "mission_request_list", 1, 1, 0), "MISSION_COUNT").count == 3
    for i, it in enumerate(items):
        reply = only(gcs.send(server, "mission_request_int", 1, 1, i, 0), "MISSION_ITEM_INT")
        assert (reply.target_system, reply.target_component) == (255, 190)
        assert decode_item(reply) == it
    reply = gcs.send(server, "mission_request_int", 1, 1, 3, 0)
    assert ack(reply) == R.MAV_MISSION_INVALID_SEQUENCE
    assert gcs.send(server, "mission_ack", 1, 1, R.MAV_MISSION_ACCEPTED, 0) == []


def test_legacy_upload_and_download(server, gcs):
    items = mission(2)
    assert only(gcs.send(server, "mission_count", 1, 1, 2, 0), "MISSION_REQUEST_INT").seq == 0
    # A legacy client answers with MISSION_ITEM (float degrees); we mirror with MISSION_REQUEST.
    assert only(gcs.item(server, items[0], legacy=True), "MISSION_REQUEST").seq == 1
    assert ack(gcs.item(server, items[1], legacy=True)) == R.MAV_MISSION_ACCEPTED
    for got, sent in zip(server.items, items, strict=True):
        assert abs(got.x - sent.x) <= 30 and abs(got.y - sent.y) <= 30  # float32 degrees
        assert (got.z, got.param1, got.frame, got.command) == (sent.z, sent.param1, 6, 16)

    reply = only(gcs.send(server, "mission_request", 1, 1, 1, 0), "MISSION_ITEM")
    assert reply.x == pytest.approx(server.items[1].x / 1e7, abs=1e-6) and reply.seq == 1
    local = MavItem(seq=0, frame=1, command=16, x=123_400, y=-50_000, z=-3.0)
    gcs.upload(server, [local])
    reply = only(gcs.send(server, "mission_request", 1, 1, 0, 0), "MISSION_ITEM")
    assert (reply.x, reply.y, reply.z) == pytest.approx((12.34, -5.0, -3.0))


def test_repeated_last_item_gets_the_ack_again(server, gcs):
    items = mission(3)
    assert ack(gcs.upload(server, items)) == R.MAV_MISSION_ACCEPTED
    assert ack(gcs.item(server, items[-1])) == R.MAV_MISSION_ACCEPTED
    assert gcs.item(server, items[0]) == []  # only the last one means "ACK lost"
    assert Gcs(sysid=42).item(server, items[-1]) == []  # and only from the uploader
    assert server.version == 1


def test_out_of_sequence_and_duplicate_items(server, gcs):
    items = mission(3)
    gcs.send(server, "mission_count", 1, 1, 3, 0)
    gcs.item(server, items[0])
    assert gcs.item(server, items[0]) == []  # duplicate: ignored, no request storm
    assert only(gcs.item(server, items[2]), "MISSION_REQUEST_INT").seq == 1  # gap: re-request
    gcs.item(server, items[1])
    assert ack(gcs.item(server, items[2])) == R.MAV_MISSION_ACCEPTED
    assert server.items == tuple(items)


def test_timeout_re_requests_then_abandons_keeping_previous_mission(gcs):
    server = MissionServer(item_timeout_s=1.5, max_retries=3)
    old = mission(2)
    gcs.upload(server, old)
    gcs.send(server, "mission_count", 1, 1, 4, 0, now=10.0)
    gcs.item(server, mission(4)[0], now=10.2)  # seq 1 now expected, requested at 10.2
    assert server.poll(11.6) == []
    kinds = []
    for k in range(3):
        ((peer, req),) = server.poll(11.7 + 1.5 * k)
        assert peer == gcs.peer and req.seq == 1
        kinds.append(req.get_type())
    # Retries alternate the request kind so clients that only read one of them still answer.
    assert kinds == ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_REQUEST"]
    ((peer, cancel),) = server.poll(11.7 + 4.5)
    assert cancel.get_type() == "MISSION_ACK" and cancel.type == R.MAV_MISSION_OPERATION_CANCELLED
    assert not server.uploading and server.items == tuple(old) and server.version == 1
    assert server.poll(30.0) == []
    assert gcs.item(server, mission(4)[1], now=30.0) == []  # late items change nothing


def test_silent_client_is_dropped_without_ack(gcs):
    server = MissionServer(max_retries=1)
    gcs.send(server, "mission_count", 1, 1, 4, 0)
    assert len(server.poll(1.5)) == 1
    assert server.poll(3.0) == [] and not server.uploading


def test_client_cancel_and_mavsdk_nack_of_legacy_request(server, gcs):
    gcs.upload(server, mission(1))
    gcs.send(server, "mission_count", 1, 1, 3, 0)
    ((_, legacy_req),) = server.poll(1.5)
    assert legacy_req.get_type() == "MISSION_REQUEST"
    # MAVSDK (non-ArduPilot mode) NACKs MISSION_REQUEST with UNSUPPORTED: switch, don't abort.
    reply = gcs.send(server, "mission_ack", 1, 1, R.MAV_MISSION_UNSUPPORTED, 0, now=1.6)
    assert only(reply, "MISSION_REQUEST_INT").seq == 0 and server.uploading
    assert gcs.send(server, "mission_ack", 1, 1, R.MAV_MISSION_OPERATION_CANCELLED, 0) == []
    assert not server.uploading and server.items == tuple(mission(1))


def test_same_client_restart_replaces_the_partial_upload(server, gcs):
    gcs.send(server, "mission_count", 1, 1, 3, 0)
    gcs.item(server, mission(3)[0])
    assert only(gcs.send(server, "mission_count", 1, 1, 2, 0), "MISSION_REQUEST_INT").seq == 0
    new = [wp(0, alt=50.0), wp(1, alt=60.0)]
    gcs.item(server, new[0])
    assert ack(gcs.item(server, new[1])) == R.MAV_MISSION_ACCEPTED
    assert server.items == tuple(new)


def test_second_peer_is_refused_without_corrupting_the_first(server, gcs):
    other_link, other_sys = Gcs(peer="udp:b"), Gcs(sysid=254)
    items = mission(3)
    gcs.send(server, "mission_count", 1, 1, 3, 0)
    gcs.item(server, items[0])
    for intruder in (other_link, other_sys):
        to = intruder.mav.srcSystem
        reply = intruder.send(server, "mission_count", 1, 1, 1, 0)
        assert ack(reply, to=to) == R.MAV_MISSION_DENIED
        assert intruder.item(server, wp(1, alt=99.0)) == []
        reply = intruder.send(server, "mission_clear_all", 1, 1, 0)
        assert ack(reply, to=to) == R.MAV_MISSION_DENIED
    # Downloads meanwhile see the committed (empty) mission.
    reply = other_link.send(server, "mission_request_list", 1, 1, 0)
    assert only(reply, "MISSION_COUNT").count == 0
    gcs.item(server, items[1])
    assert ack(gcs.item(server, items[2])) == R.MAV_MISSION_ACCEPTED
    assert server.items == tuple(items)
    assert ack(other_link.send(server, "mission_count", 1, 1, 0, 0)) == R.MAV_MISSION_ACCEPTED


def test_clear_and_count_zero(server, gcs):
    gcs.upload(server, mission(2))
    assert ack(gcs.send(server, "mission_clear_all", 1, 1, 0)) == R.MAV_MISSION_ACCEPTED
    assert server.items == () and server.version == 2
    gcs.upload(server, mission(2))
    assert ack(gcs.send(server, "mission_count", 1, 1, 0, 0)) == R.MAV_MISSION_ACCEPTED
    assert server.items == () and server.version == 4
    assert ack(gcs.send(server, "mission_clear_all", 1, 1, 255), 255) == R.MAV_MISSION_ACCEPTED
    assert server.version == 5


def test_capacity():
    server, gcs = MissionServer(capacity=5), Gcs()
    assert ack(gcs.send(server, "mission_count", 1, 1, 6, 0)) == R.MAV_MISSION_NO_SPACE
    assert not server.uploading
    assert ack(gcs.upload(server, mission(5))) == R.MAV_MISSION_ACCEPTED


@pytest.mark.parametrize(
    ("item", "legacy", "result"),
    [
        (wp(1, frame=10), False, R.MAV_MISSION_UNSUPPORTED_FRAME),  # terrain alt
        (wp(1, frame=11), False, R.MAV_MISSION_UNSUPPORTED_FRAME),
        (wp(1, frame=42), False, R.MAV_MISSION_UNSUPPORTED_FRAME),
        (wp(1, frame=2), False, R.MAV_MISSION_UNSUPPORTED_FRAME),  # waypoint needs a position
        (wp(1, command=31), False, R.MAV_MISSION_UNSUPPORTED),  # NAV_LOITER_TO_ALT
        (wp(1, param1=math.nan), False, R.MAV_MISSION_INVALID_PARAM1),  # hold time
        (wp(1, param2=math.inf), False, R.MAV_MISSION_INVALID_PARAM2),
        (wp(1, param4=-math.inf), False, R.MAV_MISSION_INVALID_PARAM4),
        (wp(1, z=math.nan), False, R.MAV_MISSION_INVALID_PARAM7),
        (wp(1, lat=90.5), False, R.MAV_MISSION_INVALID_PARAM5_X),
        (wp(1, lon=-181.0), False, R.MAV_MISSION_INVALID_PARAM6_Y),
        (MavItem(1, 6, 178, param2=math.nan), False, R.MAV_MISSION_INVALID_PARAM2),  # speed
        (MavItem(1, 1, 16, x=1, y=2, z=math.inf), True, R.MAV_MISSION_INVALID_PARAM7),
    ],
)
def test_bad_items_end_the_upload_and_keep_the_mission(server, gcs, item, legacy, result):
    old = mission(1)
    gcs.upload(server, old)
    gcs.send(server, "mission_count", 1, 1, 3, 0)
    gcs.item(server, wp(0))
    assert ack(gcs.item(server, item, legacy=legacy)) == result
    assert not server.uploading and server.items == tuple(old)
    assert gcs.item(server, wp(2)) == []


def test_legacy_non_finite_or_huge_xy_rejected(server, gcs):
    gcs.send(server, "mission_count", 1, 1, 1, 0)
    msg = gcs.mav.mission_item_encode(1, 1, 0, 1, 16, 0, 1, 0, 0, 0, 0, math.nan, 0, -5, 0)
    assert ack(gcs.deliver(server, msg)) == R.MAV_MISSION_INVALID_PARAM5_X
    gcs.send(server, "mission_count", 1, 1, 1, 0)
    msg = gcs.mav.mission_item_encode(1, 1, 0, 1, 16, 0, 1, 0, 0, 0, 0, 1, 3e6, -5, 0)  # 3000 km
    assert ack(gcs.deliver(server, msg)) == R.MAV_MISSION_INVALID_PARAM6_Y


def test_nan_where_mavlink_allows_it_is_accepted(server, gcs):
    items = [
        MavItem(0, 6, 22, param4=math.nan, z=10.0),  # takeoff, yaw NaN = keep heading
        wp(1, param4=math.nan),  # QGC and MAVSDK send NaN yaw by default
        MavItem(2, 2, 178, param1=1, param2=3.0, param3=math.nan),  # DO_CHANGE_SPEED
        MavItem(3, 2, 93, param1=2.0, param2=math.nan, param3=math.nan, param4=math.nan),
        MavItem(4, 0, 19, param1=5.0, param3=math.nan, x=473_977_000, y=85_456_000, z=500.0),
        MavItem(5, 3, 21, param4=math.nan),
        MavItem(6, 2, 20, 0, 1, *[math.nan] * 4, z=math.nan),
    ]
    assert ack(gcs.upload(server, items)) == R.MAV_MISSION_ACCEPTED
    assert math.isnan(server.items[1].param4) and server.items[2].param2 == 3.0
    legacy_rtl = gcs.mav.mission_item_encode(1, 1, 0, 2, 20, 0, 1, 0, 0, 0, 0, math.nan, 0, 0, 0)
    gcs.send(server, "mission_count", 1, 1, 1, 0)
    assert ack(gcs.deliver(server, legacy_rtl)) == R.MAV_MISSION_ACCEPTED
    assert (server.items[0].x, server.items[0].command) == (0, 20)


@pytest.mark.parametrize(("sysid", "compid"), [(7, 1), (1, 5), (7, 0)])
def test_wrong_target_ignored(server, gcs, sysid, compid):
    assert gcs.send(server, "mission_count", sysid, compid, 2, 0) == []
    assert gcs.send(server, "mission_request_list", sysid, compid, 0) == []
    assert gcs.send(server, "mission_clear_all", sysid, compid, 0) == []
    assert not server.uploading and server.version == 0


def test_broadcast_target_accepted(server, gcs):
    assert only(gcs.send(server, "mission_request_list", 0, 0, 0), "MISSION_COUNT").count == 0
    assert only(gcs.send(server, "mission_count", 0, 0, 1, 0), "MISSION_REQUEST_INT").seq == 0


def test_fence_and_rally_stores_start_empty_and_unknown_types_are_unsupported(server, gcs):
    # fence (1) and rally (2) have stores of their own (tests/test_fence_protocol.py)
    gcs.upload(server, mission(2))
    for mtype in (1, 2):
        count = only(gcs.send(server, "mission_request_list", 1, 1, mtype), "MISSION_COUNT")
        assert (count.count, count.mission_type) == (0, mtype)
        reply = gcs.send(server, "mission_request_int", 1, 1, 0, mtype)
        assert ack(reply, mtype) == R.MAV_MISSION_INVALID_SEQUENCE
        reply = gcs.send(server, "mission_clear_all", 1, 1, mtype)
        assert ack(reply, mtype) == R.MAV_MISSION_ACCEPTED
    for name, args in (("mission_count", (3, 3)), ("mission_request_int", (0, 3)),
                       ("mission_request_list", (3,)), ("mission_clear_all", (3,))):
        assert ack(gcs.send(server, name, 1, 1, *args), 3) == R.MAV_MISSION_UNSUPPORTED
    assert server.items == tuple(mission(2)) and not server.uploading


def test_navigator_messages_are_not_ours(server, gcs):
    assert gcs.send(server, "mission_set_current", 1, 1, 0) == []
    assert gcs.send(server, "mission_current", 0, 0, 0, 0) == []
