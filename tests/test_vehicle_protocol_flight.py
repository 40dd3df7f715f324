"""The vehicle's MAVLink glue flying: missions and guided targets from a scripted ground
station (``tests.support.vehicle_protocol_gcs.Gcs``) on fake (simulated) time, no sockets."""

from __future__ import annotations

import math

from autopilot.mission.geo import deg_to_e7, local_to_global
from autopilot.vehicle.modes import Mode
from tests.support.vehicle_protocol_gcs import HOME, Gcs, M, ack_result, hover, of, square_items

# --------------------------------------------------------------------------- missions


def test_mission_upload_flight_and_mission_messages():
    g = Gcs()
    items = square_items()
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    assert g.vehicle.plan is not None and g.proto.mission.seqs.count == len(items)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack_result(g.cmd(M.MAV_CMD_MISSION_START, 0, 0), M.MAV_CMD_MISSION_START) \
        == M.MAV_RESULT_ACCEPTED
    out = g.run(70.0, step_s=0.1)
    reached = [m.seq for m in of(g.heard, "MISSION_ITEM_REACHED")]
    assert reached == list(range(len(items)))
    currents = of(out, "MISSION_CURRENT")
    assert currents[-1].mission_state == M.MISSION_STATE_COMPLETE
    assert currents[-1].total == len(items)
    assert not g.vehicle.armed


def test_mission_set_current_message_answers_mission_current():
    g = Gcs()
    g.upload(square_items())
    g.run(0.1)
    replies = g.send("mission_set_current", 1, 1, 3)
    (cur,) = of(replies, "MISSION_CURRENT")
    step = g.proto.mission.seqs.step_of(3)
    assert cur.seq == 3 and g.vehicle.mission_index == g.vehicle.plan.index_of(step)
    replies = g.send("mission_set_current", 1, 1, 42)
    (cur,) = of(replies, "MISSION_CURRENT")
    assert cur.seq == 3 and of(replies, "STATUSTEXT")


def test_guided_mission_item_current_2_goes_to_the_point():
    g = Gcs()
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0)
    g.run(5.0)
    lat, lon = local_to_global(-2.0, 1.0, HOME)
    replies = g.send("mission_item_int", 1, 1, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     M.MAV_CMD_NAV_WAYPOINT, 2, 1, 0, 0, 0, 0, deg_to_e7(lat),
                     deg_to_e7(lon), 3.0, 0)
    (ack,) = of(replies, "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_ACCEPTED
    g.run(10.0)
    n, e, d = g.vehicle.flight.pos_ned
    assert math.dist((n, e, -d), (-2.0, 1.0, 3.0)) < 0.2
    assert g.vehicle.plan is None  # not taken as an upload


# --------------------------------------------------------------------------- targets


VEL_ONLY = 0b110111000111  # ignore position, acceleration, yaw, yaw rate


def test_local_target_type_mask_velocity_only():
    g = Gcs()
    hover(g)
    for _ in range(20):  # 1 s of 0.4 m/s east at 20 Hz
        g.send("set_position_target_local_ned", 0, 1, 1, M.MAV_FRAME_LOCAL_NED, VEL_ONLY,
               math.nan, math.nan, math.nan, 0.0, 0.4, 0.0, 0, 0, 0, 0, 0)
        g.run(0.05)
    assert g.vehicle.flight.vel_ned[1] > 0.25
    g.run(5.0)
    east = g.vehicle.flight.pos_ned[1]
    assert 0.3 < east < 1.2 and abs(g.vehicle.flight.vel_ned[1]) < 0.05  # held after 1 s


def test_nan_in_a_used_field_is_ignored_with_a_warning():
    g = Gcs()
    hover(g)
    before = g.vehicle.flight.pos_ned
    replies = g.send("set_position_target_local_ned", 0, 1, 1, M.MAV_FRAME_LOCAL_NED,
                     0b110111111000, math.nan, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0)
    assert any("non-finite" in m.text for m in of(replies, "STATUSTEXT"))
    g.run(2.0)
    assert math.dist(g.vehicle.flight.pos_ned, before) < 0.05


def test_global_target_goes_to_the_point():
    g = Gcs()
    hover(g)
    lat, lon = local_to_global(1.5, 1.0, HOME)
    for _ in range(100):
        g.send("set_position_target_global_int", 0, 1, 1,
               M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b110111111000, deg_to_e7(lat),
               deg_to_e7(lon), 2.5, 0, 0, 0, 0, 0, 0, 0, 0)
        g.run(0.1)
    n, e, d = g.vehicle.flight.pos_ned
    assert math.dist((n, e, -d), (1.5, 1.0, 2.5)) < 0.15


def test_gcs_heartbeats_feed_the_failsafe():
    g = Gcs()
    hover(g)
    g.send("heartbeat", M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    g.run(4.0)
    g.send("heartbeat", M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    g.run(4.0)
    assert g.vehicle.mode == Mode.GUIDED
    g.run(2.0)
    assert g.vehicle.mode == Mode.RTL
    assert any("Failsafe" in m.text for m in of(g.heard, "STATUSTEXT"))


def test_link_timeouts_scale_with_the_link_clock():
    g = Gcs(link_time_scale=10.0)  # as at --speedup 10: peers heartbeat on the wall clock
    hover(g)
    g.send("heartbeat", M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    g.run(45.0, step_s=0.5)  # 4.5 s of the link's clock
    assert g.vehicle.mode == Mode.GUIDED
    g.run(10.0, step_s=0.5)
    assert g.vehicle.mode == Mode.RTL


def test_mavsdk_hold_is_brake_and_holds_position():
    g = Gcs()
    hover(g)
    here = g.vehicle.flight.pos_ned
    replies = g.cmd(M.MAV_CMD_DO_SET_MODE, 129, Mode.BRAKE)
    assert ack_result(replies, M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
    g.run(3.0)
    assert g.vehicle.mode == Mode.BRAKE and math.dist(g.vehicle.flight.pos_ned, here) < 0.05
