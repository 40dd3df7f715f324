"""Fence and rally points on the real `autopilot` process over UDP loopback: QGC's
sequence (capabilities, parameters, mission + fence + rally upload and read-back), and
an altitude-fence breach in flight over MAVLink."""

from __future__ import annotations

import math

from autopilot.mission.areas import FenceCircle, FencePolygon, Geofence, RallyPoint
from autopilot.mission.codec import mission_to_mav_items
from autopilot.mission.fence import fence_to_mav_items, rally_to_mav_items
from autopilot.mission.mav_item import MavItem
from tests.support.autopilot_process import HOME, ROOT, Vehicle
from tests.support.autopilot_process import mavutil as _mavutil

MAV = _mavutil.mavlink
REQUEST_MESSAGE = 512
FENCE, RALLY = 1, 2

FENCE_AREAS = Geofence(
    polygons=(FencePolygon(((-50.0, -50.0), (-50.0, 50.0), (50.0, 50.0), (50.0, -50.0))),),
    circles=(FenceCircle(20.0, 20.0, 5.0, inclusion=False),))
RALLY_POINTS = (RallyPoint(10.0, 0.0, 6.0), RallyPoint(-10.0, 5.0, 8.0))


def upload(v: Vehicle, items: list[MavItem], mtype: int) -> int:
    mav = v.conn.mav
    mav.mission_count_send(1, 1, len(items), mtype)
    while True:
        msg = v.wait(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), 5.0,
                     lambda m: m.mission_type == mtype)
        if msg.get_type() == "MISSION_ACK":
            return msg.type
        it = items[msg.seq]
        mav.mission_item_int_send(1, 1, it.seq, it.frame, it.command, it.current,
                                  it.autocontinue, it.param1, it.param2, it.param3,
                                  it.param4, it.x, it.y, it.z, mtype)


def download(v: Vehicle, mtype: int) -> list[MavItem]:
    mav = v.conn.mav
    mav.mission_request_list_send(1, 1, mtype)
    count = v.wait("MISSION_COUNT", 5.0, lambda m: m.mission_type == mtype).count
    out = []
    for seq in range(count):
        mav.mission_request_int_send(1, 1, seq, mtype)
        m = v.wait("MISSION_ITEM_INT", 5.0,
                   lambda m, s=seq: m.seq == s and m.mission_type == mtype)
        out.append(MavItem(m.seq, m.frame, m.command, m.current, m.autocontinue, m.param1,
                           m.param2, m.param3, m.param4, m.x, m.y, m.z, m.mission_type))
    mav.mission_ack_send(1, 1, 0, mtype)
    return out


def param(v: Vehicle, name: str) -> float:
    v.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return v.wait("PARAM_VALUE", 5.0, lambda m: m.param_id == name).param_value


def test_qgc_sequence_capabilities_upload_and_read_back(vehicle):
    v = vehicle
    assert v.command(REQUEST_MESSAGE, MAV.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    caps = v.wait("AUTOPILOT_VERSION", 5.0).capabilities
    assert caps & MAV.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert caps & MAV.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    # ArduCopter's names and defaults
    want = {"FENCE_ENABLE": 0, "FENCE_TYPE": 7, "FENCE_ACTION": 1, "FENCE_ALT_MAX": 100,
            "FENCE_RADIUS": 300, "FENCE_MARGIN": 2, "RALLY_LIMIT_KM": 0.3,
            "RALLY_INCL_HOME": 1}
    for name, value in want.items():
        assert math.isclose(param(v, name), value, rel_tol=1e-6), name
    # QGC reads all three stores before it plans: empty ones are a count of 0
    for mtype in (0, FENCE, RALLY):
        assert download(v, mtype) == []
    from autopilot.mission.yaml_file import load_mission

    mission = mission_to_mav_items(load_mission(ROOT / "missions" / "square.yaml"), HOME)
    fence = fence_to_mav_items(FENCE_AREAS, HOME)
    rally = rally_to_mav_items(RALLY_POINTS, HOME)
    assert upload(v, mission, 0) == MAV.MAV_MISSION_ACCEPTED
    assert upload(v, fence, FENCE) == MAV.MAV_MISSION_ACCEPTED
    assert upload(v, rally, RALLY) == MAV.MAV_MISSION_ACCEPTED
    assert download(v, FENCE) == fence
    assert download(v, RALLY) == rally
    assert [m.command for m in download(v, 0)] == [m.command for m in mission]
    # a refused fence (a 2-vertex polygon) keeps the stored one
    bad = [MavItem(i, 3, 5001, param1=2.0, x=f.x, y=f.y, mission_type=FENCE)
           for i, f in enumerate(fence[:2])]
    assert upload(v, bad, FENCE) == MAV.MAV_MISSION_INVALID
    assert download(v, FENCE) == fence
    v.conn.mav.mission_clear_all_send(1, 1, FENCE)
    assert v.wait("MISSION_ACK", 5.0, lambda m: m.mission_type == FENCE).type == 0
    assert download(v, FENCE) == [] and download(v, RALLY) == rally


def test_altitude_fence_breach_over_mavlink_turns_to_rtl(vehicle):
    v = vehicle
    assert v.param_set("FENCE_ALT_MAX", 3.0) == 3.0
    assert v.param_set("FENCE_ENABLE", 1) == 1
    status = v.wait("FENCE_STATUS", 10.0)  # streamed once the fence is on
    assert (status.breach_status, status.breach_count) == (0, 0)
    v.takeoff(2.0)
    # guided climb to 6 m: a position target, as QGC's "change altitude" would send
    v.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, MAV.MAV_FRAME_LOCAL_NED, 0b110111111000, 0.0, 0.0, -6.0, 0, 0, 0, 0, 0, 0,
        0, 0)
    v.wait("STATUSTEXT", 60.0, lambda m: m.text == "Max Alt fence breached")
    v.wait("HEARTBEAT", 10.0, lambda m: m.custom_mode == 6)  # RTL
    st = v.wait("FENCE_STATUS", 10.0, lambda m: m.breach_count >= 1)
    assert st.breach_type == MAV.FENCE_BREACH_MAXALT and st.breach_time > 0
