"""Fence (mission_type 1) and rally (mission_type 2) transfers against the vehicle's
mission server: scripted pymavlink messages on fake time, as tests/test_mission_server.py."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_server import MissionServer
from autopilot.mavlink.vehicle_identity import CAPABILITIES
from autopilot.mission.areas import FenceCircle, FencePolygon, RallyPoint
from autopilot.mission.geo import local_to_global
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home
from tests.support.mission_server_client import Gcs, ack, mission, only

R = mavlink2
FENCE, RALLY = 1, 2
HOME = Home()


def ll(north: float, east: float) -> tuple[int, int]:
    lat, lon = local_to_global(north, east, HOME)
    return round(lat * 1e7), round(lon * 1e7)


def vertex(seq: int, north: float, east: float, count: float = 4, cmd: int = 5001,
           **kw) -> MavItem:
    x, y = ll(north, east)
    return MavItem(seq=seq, frame=3, command=cmd, param1=count, x=x, y=y, mission_type=FENCE,
                   **kw)


def square_fence() -> list[MavItem]:
    """A 40 m inclusion square around home, a 5 m exclusion circle at (10, 10), a return
    point."""
    corners = [(-20, -20), (-20, 20), (20, 20), (20, -20)]
    items = [MavItem(0, 3, 5000, x=ll(0, 5)[0], y=ll(0, 5)[1], z=10.0, mission_type=FENCE)]
    items += [vertex(i + 1, n, e) for i, (n, e) in enumerate(corners)]
    cx, cy = ll(10, 10)
    items.append(MavItem(5, 3, 5004, param1=5.0, x=cx, y=cy, mission_type=FENCE))
    return items


def rally_points() -> list[MavItem]:
    out = []
    for i, (n, e, alt) in enumerate([(8.0, 0.0, 6.0), (0.0, -30.0, 10.0)]):
        x, y = ll(n, e)
        out.append(MavItem(i, 3, 5100, x=x, y=y, z=alt, mission_type=RALLY))
    return out


def upload(gcs: Gcs, server: MissionServer, items: list[MavItem], mtype: int,
           legacy: bool = False) -> list:
    """Upload answering each request the server sends; returns the final replies."""
    replies = gcs.send(server, "mission_count", 1, 1, len(items), mtype)
    while replies and replies[-1].get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
        req = replies[-1]
        assert req.mission_type == mtype
        replies = gcs.item(server, items[req.seq], legacy=legacy)
    return replies


def download(gcs: Gcs, server: MissionServer, mtype: int) -> list[MavItem]:
    count = only(gcs.send(server, "mission_request_list", 1, 1, mtype), "MISSION_COUNT")
    assert count.mission_type == mtype
    out = []
    for seq in range(count.count):
        m = only(gcs.send(server, "mission_request_int", 1, 1, seq, mtype), "MISSION_ITEM_INT")
        assert (m.seq, m.mission_type) == (seq, mtype)
        out.append(MavItem(m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1,
                           m.param2, m.param3, m.param4, m.x, m.y, m.z, m.mission_type))
    return out


@pytest.fixture
def server() -> MissionServer:
    return MissionServer(home=HOME)


@pytest.fixture
def gcs() -> Gcs:
    return Gcs()


def test_fence_upload_reads_back_exactly_and_is_decoded(server, gcs):
    items = square_fence()
    assert ack(upload(gcs, server, items, FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    assert download(gcs, server, FENCE) == items
    f = server.fence
    assert len(f.polygons) == 1 and f.polygons[0].inclusion
    # the decoded vertices are the local points that were encoded (1 cm)
    for (n, e), want in zip(f.polygons[0].vertices, [(-20, -20), (-20, 20), (20, 20),
                                                      (20, -20)], strict=True):
        assert math.hypot(n - want[0], e - want[1]) < 0.01
    c = f.circles[0]
    assert isinstance(c, FenceCircle) and not c.inclusion and c.radius_m == 5.0
    assert math.hypot(c.north_m - 10, c.east_m - 10) < 0.01
    assert f.return_point is not None and abs(f.return_point.east_m - 5) < 0.01
    assert server.items == () and server.stored[RALLY] == ()  # other stores untouched


def test_rally_upload_reads_back_and_legacy_items_are_accepted(server, gcs):
    items = rally_points()
    assert ack(upload(gcs, server, items, RALLY, legacy=True), RALLY) == R.MAV_MISSION_ACCEPTED
    back = download(gcs, server, RALLY)
    assert [(b.command, b.z, b.mission_type) for b in back] == [(5100, 6.0, 2), (5100, 10.0, 2)]
    for b, it in zip(back, items, strict=True):  # float32 lat/lon: a float32 step, 4e-6 deg
        assert abs(b.x - it.x) <= 40 and abs(b.y - it.y) <= 40
    pts = server.rally
    assert all(isinstance(p, RallyPoint) for p in pts)
    assert math.hypot(pts[0].north_m - 8, pts[0].east_m) < 0.5 and pts[0].alt_m == 6.0


def test_the_three_stores_are_separate_and_clear_all_255_clears_all(server, gcs):
    assert ack(upload(gcs, server, mission(3), 0)) == R.MAV_MISSION_ACCEPTED
    assert ack(upload(gcs, server, square_fence(), FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    assert ack(upload(gcs, server, rally_points(), RALLY), RALLY) == R.MAV_MISSION_ACCEPTED
    assert (len(server.items), len(server.stored[FENCE]), len(server.stored[RALLY])) == (3, 6, 2)
    v = dict(server.versions)
    assert ack(gcs.send(server, "mission_clear_all", 1, 1, FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    assert server.fence is None and server.stored[FENCE] == ()
    assert len(server.items) == 3 and len(server.rally) == 2
    assert server.versions[0] == v[0] and server.versions[FENCE] == v[FENCE] + 1
    assert ack(gcs.send(server, "mission_clear_all", 1, 1, 255), 255) == R.MAV_MISSION_ACCEPTED
    assert server.items == () and server.rally == () and server.stored[RALLY] == ()
    for mtype in (0, FENCE, RALLY):
        count = only(gcs.send(server, "mission_request_list", 1, 1, mtype), "MISSION_COUNT")
        assert count.count == 0


def _two_vertex_polygon() -> list[MavItem]:
    return [vertex(0, 0, 0, count=2), vertex(1, 10, 0, count=2)]


def _count_disagrees() -> list[MavItem]:
    # param1 says 4, but only 3 vertices follow before a circle
    items = [vertex(i, n, e, count=4) for i, (n, e) in enumerate([(0, 0), (10, 0), (0, 10)])]
    x, y = ll(0, 0)
    return items + [MavItem(3, 3, 5003, param1=50.0, x=x, y=y, mission_type=FENCE)]


def _nan_radius() -> list[MavItem]:
    x, y = ll(0, 0)
    return [MavItem(0, 3, 5003, param1=math.nan, x=x, y=y, mission_type=FENCE)]


@pytest.mark.parametrize("bad", [_two_vertex_polygon, _count_disagrees, _nan_radius])
def test_refused_fence_upload_keeps_the_old_fence(server, gcs, bad):
    good = square_fence()
    assert ack(upload(gcs, server, good, FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    before, version = server.fence, server.versions[FENCE]
    result = ack(upload(gcs, server, bad(), FENCE), FENCE)
    assert result == R.MAV_MISSION_INVALID
    assert server.fence == before and server.versions[FENCE] == version
    assert download(gcs, server, FENCE) == good and not server.uploading
    assert "item" in server.last_error


def test_nan_coordinate_in_a_legacy_item_is_refused(server, gcs):
    assert ack(upload(gcs, server, square_fence(), FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    before = server.fence
    gcs.send(server, "mission_count", 1, 1, 3, FENCE)
    msg = gcs.mav.mission_item_encode(1, 1, 0, 3, 5001, 0, 1, 3, 0, 0, 0, math.nan, 8.5, 0,
                                      FENCE)
    assert ack(gcs.deliver(server, msg), FENCE) == R.MAV_MISSION_INVALID_PARAM5_X
    assert server.fence == before and not server.uploading


def test_nan_rally_altitude_and_wrong_commands_are_refused(server, gcs):
    assert ack(upload(gcs, server, rally_points(), RALLY), RALLY) == R.MAV_MISSION_ACCEPTED
    x, y = ll(1, 1)
    bad = [MavItem(0, 3, 5100, x=x, y=y, z=math.nan, mission_type=RALLY)]
    assert ack(upload(gcs, server, bad, RALLY), RALLY) == R.MAV_MISSION_INVALID
    wrong = [MavItem(0, 3, 16, x=x, y=y, z=5.0, mission_type=RALLY)]  # a waypoint
    assert ack(upload(gcs, server, wrong, RALLY), RALLY) == R.MAV_MISSION_UNSUPPORTED
    local = [MavItem(0, 1, 5100, x=1, y=1, z=5.0, mission_type=RALLY)]  # LOCAL_NED
    assert ack(upload(gcs, server, local, RALLY), RALLY) == R.MAV_MISSION_UNSUPPORTED_FRAME
    assert len(server.rally) == 2 and server.rally[0].alt_m == 6.0


def test_fence_decoding_matches_the_model():
    server, gcs = MissionServer(home=HOME), Gcs()
    tri = [vertex(i, n, e, count=3, cmd=5002) for i, (n, e) in enumerate([(0, 0), (5, 0),
                                                                         (0, 5)])]
    assert ack(upload(gcs, server, tri, FENCE), FENCE) == R.MAV_MISSION_ACCEPTED
    (poly,) = server.fence.polygons
    assert isinstance(poly, FencePolygon) and not poly.inclusion and len(poly.vertices) == 3


def test_autopilot_version_advertises_fence_and_rally():
    assert CAPABILITIES & R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert CAPABILITIES & R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    assert CAPABILITIES & R.MAV_PROTOCOL_CAPABILITY_MISSION_INT


# --------------------------------------------------------------------------- through the vehicle


def test_uploads_reach_the_vehicle_and_arming_outside_is_refused_over_mavlink():
    from autopilot.mavlink.commands import RETRY_WINDOW_S
    from autopilot.mission.areas import Geofence as Fence
    from autopilot.mission.fence import fence_to_mav_items, rally_to_mav_items
    from autopilot.mission.wire import item_to_message
    from tests.support.vehicle_protocol_gcs import PEER
    from tests.support.vehicle_protocol_gcs import Gcs as ProtoGcs

    g = ProtoGcs()

    def upload(items, mtype):
        replies = g.send("mission_count", 1, 1, len(items), mtype)
        for it in items:
            msg = g._wire(item_to_message(g.mav, it, (1, 1)))
            replies = [m for _, m in g.proto.handle(msg, g.now, PEER)]
        (a,) = [m for m in replies if m.get_type() == "MISSION_ACK"]
        return a.type

    keep_out = Fence(circles=(FenceCircle(0.0, 0.0, 3.0, inclusion=False),))
    assert upload(fence_to_mav_items(keep_out, HOME), FENCE) == R.MAV_MISSION_ACCEPTED
    assert upload(rally_to_mav_items((RallyPoint(8.0, 0.0, 5.0),), HOME), RALLY) == 0
    v = g.vehicle
    assert v.fence.circles[0].radius_m == 3.0 and not v.fence.circles[0].inclusion
    assert math.hypot(v.rally[0].north_m - 8.0, v.rally[0].east_m) < 0.02
    assert not [m for m in g.run(2.0) if m.get_type() == "FENCE_STATUS"]  # FENCE_ENABLE 0
    g.send("param_set", 1, 1, b"FENCE_ENABLE", 1, R.MAV_PARAM_TYPE_INT8)
    assert v.fence_settings.enable == 1
    statuses = [m for m in g.run(2.0) if m.get_type() == "FENCE_STATUS"]
    assert statuses and statuses[-1].breach_status == 1  # home is in the keep-out circle
    replies = g.cmd(400, 1)  # arm
    assert [m.result for m in replies if m.get_type() == "COMMAND_ACK"] != [0]
    texts = [m.text for m in replies + g.run(0.1) if m.get_type() == "STATUSTEXT"]
    assert "PreArm: vehicle outside fence" in texts and not v.armed
    # clearing the fence lets it arm
    g.send("mission_clear_all", 1, 1, FENCE)
    assert v.fence is None
    g.run(RETRY_WINDOW_S + 0.5)  # a new attempt, not a retransmission
    assert [m.result for m in g.cmd(400, 1) if m.get_type() == "COMMAND_ACK"] == [0]
