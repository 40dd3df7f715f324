"""The vehicle's MAVLink glue: scripted messages, fake (simulated) time, no sockets.

Identity, streams, commands and parameters here; the ground station ``Gcs`` flying
missions and targets: tests/test_vehicle_protocol_flight.py."""

from __future__ import annotations

import math
from collections import Counter

import pytest

from autopilot.mavlink.params_table import gain_names
from autopilot.mavlink.vehicle_identity import CAPABILITIES
from autopilot.mission.geo import deg_to_e7, local_to_global
from autopilot.vehicle.modes import LandedState, Mode
from tests.support.vehicle_protocol_gcs import HOME, Gcs, M, ack_result, of

# --------------------------------------------------------------------------- identity


def test_heartbeat_identity_on_the_ground_and_armed():
    g = Gcs()
    (hb,) = of(g.run(0.05), "HEARTBEAT")
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_TRICOPTER, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert hb.base_mode == M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.custom_mode == 0 and hb.system_status == M.MAV_STATE_STANDBY
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0)
    hbs = of(g.run(2.0), "HEARTBEAT")
    assert hbs[-1].base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hbs[-1].custom_mode == Mode.GUIDED
    assert hbs[-1].system_status == M.MAV_STATE_ACTIVE


def test_default_streams_rates_and_simulated_timestamps():
    g = Gcs()
    out = g.run(2.0)
    counts = Counter(m.get_type() for m in out)
    for name, hz in {"ATTITUDE": 20, "ATTITUDE_QUATERNION": 20, "LOCAL_POSITION_NED": 20,
                     "GLOBAL_POSITION_INT": 10, "GPS_RAW_INT": 5, "VFR_HUD": 4,
                     "POSITION_TARGET_LOCAL_NED": 10, "SERVO_OUTPUT_RAW": 10,
                     "HEARTBEAT": 1, "SYS_STATUS": 1, "SYSTEM_TIME": 1, "BATTERY_STATUS": 1,
                     "EXTENDED_SYS_STATE": 1, "HOME_POSITION": 1}.items():
        assert abs(counts[name] - 2 * hz) <= 1, (name, counts[name])
    att = of(out, "ATTITUDE")
    assert att[0].time_boot_ms == 50 and att[-1].time_boot_ms == 2000
    gps = of(out, "GPS_RAW_INT")
    assert gps[0].fix_type == M.GPS_FIX_TYPE_3D_FIX
    assert all(m.time_usec % 1000 == 0 and m.time_usec <= 2_000_000 for m in gps)
    st = of(out, "SYSTEM_TIME")[-1]
    assert st.time_unix_usec == int((1.7e9 + st.time_boot_ms / 1000) * 1e6)
    sys_status = of(out, "SYS_STATUS")[-1]
    gps_bit = M.MAV_SYS_STATUS_SENSOR_GPS
    assert sys_status.onboard_control_sensors_present & gps_bit
    assert sys_status.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    (ext,) = of(out, "EXTENDED_SYS_STATE")[-1:]
    assert ext.landed_state == LandedState.ON_GROUND


def test_global_position_follows_local_position_and_home():
    g = Gcs()
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 3.0)
    out = g.run(6.0)
    gp = of(out, "GLOBAL_POSITION_INT")[-1]
    assert gp.relative_alt == pytest.approx(3000, abs=100)
    assert gp.alt == pytest.approx(gp.relative_alt + 488000, abs=1)
    lat, lon = local_to_global(*g.vehicle.flight.pos_ned[0:2], HOME)
    assert gp.lat == pytest.approx(deg_to_e7(lat), abs=2)
    assert gp.lon == pytest.approx(deg_to_e7(lon), abs=2)
    servo = of(out, "SERVO_OUTPUT_RAW")[-1]
    for raw in (servo.servo1_raw, servo.servo2_raw, servo.servo4_raw):
        assert 1300 < raw < 2000
    assert 1000 <= servo.servo7_raw <= 2000


# --------------------------------------------------------------------------- commands


def test_unknown_command_is_unsupported_at_once():
    g = Gcs()
    assert ack_result(g.cmd(M.MAV_CMD_DO_DIGICAM_CONTROL), M.MAV_CMD_DO_DIGICAM_CONTROL) \
        == M.MAV_RESULT_UNSUPPORTED


def test_arming_refused_in_land_with_statustext():
    g = Gcs()
    assert ack_result(g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.LAND),
                      M.MAV_CMD_DO_SET_MODE) == M.MAV_RESULT_ACCEPTED
    replies = g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ack_result(replies, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_DENIED
    assert any("PreArm" in m.text for m in of(replies, "STATUSTEXT"))
    assert not g.vehicle.armed


@pytest.mark.parametrize("command,params", [
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (2,)),
    (M.MAV_CMD_COMPONENT_ARM_DISARM, (math.nan,)),
    (M.MAV_CMD_DO_SET_MODE, (1, 77)),
    (M.MAV_CMD_DO_SET_MODE, (0, Mode.GUIDED)),
    (M.MAV_CMD_DO_SET_MODE, (1, math.inf)),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (M.MAVLINK_MSG_ID_ATTITUDE, math.inf)),
    (M.MAV_CMD_SET_MESSAGE_INTERVAL, (99999, 1000)),
    (M.MAV_CMD_REQUEST_MESSAGE, (99999,)),
])
def test_bad_fields_are_denied_and_change_nothing(command, params):
    g = Gcs()
    assert ack_result(g.cmd(command, *params), command) == M.MAV_RESULT_DENIED
    assert g.vehicle.mode == Mode.STABILIZE and not g.vehicle.armed
    assert g.proto.streams.interval_us("ATTITUDE") == 50_000


def test_takeoff_retransmission_is_idempotent():
    g = Gcs()
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    first = g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0)
    g.run(0.5)
    again = g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0, confirmation=1)
    assert ack_result(first, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
    assert ack_result(again, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_ACCEPTED
    assert not of(again, "STATUSTEXT")  # not executed again ("already flying")
    other = g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 3.0)
    assert ack_result(other, M.MAV_CMD_NAV_TAKEOFF) == M.MAV_RESULT_DENIED


def test_untrusted_sender_changes_nothing():
    g = Gcs()
    replies = g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, trusted=False)
    assert ack_result(replies, M.MAV_CMD_COMPONENT_ARM_DISARM) == M.MAV_RESULT_DENIED
    g.send("set_mode", 1, 1, Mode.GUIDED, trusted=False)
    (ack,) = of(g.send("mission_count", 1, 1, 3, 0, trusted=False), "MISSION_ACK")
    assert ack.type == M.MAV_MISSION_DENIED
    errors = of(g.send("param_set", 1, 1, b"CTRL_TYPE", 1.0, M.MAV_PARAM_TYPE_INT8,
                       trusted=False), "PARAM_ERROR")
    assert errors and g.vehicle.flight.controller == "pid"
    assert g.vehicle.mode == Mode.STABILIZE and not g.vehicle.armed
    # reads are still answered
    replies = g.cmd(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION, trusted=False)
    assert of(replies, "HOME_POSITION")


def test_set_mode_message_is_acked_like_ardupilot():
    g = Gcs()
    replies = g.send("set_mode", 1, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.LOITER)
    assert ack_result(replies, M.MAVLINK_MSG_ID_SET_MODE) == M.MAV_RESULT_ACCEPTED
    assert g.vehicle.mode == Mode.LOITER


def test_capabilities_home_and_message_intervals():
    g = Gcs()
    replies = g.cmd(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    (ver,) = of(replies, "AUTOPILOT_VERSION")
    for bit in (M.MAV_PROTOCOL_CAPABILITY_MISSION_INT, M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
                M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT,
                M.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
                M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert ver.capabilities & bit
    assert ver.capabilities == CAPABILITIES and ver.flight_sw_version != 0
    (home,) = of(g.cmd(M.MAV_CMD_GET_HOME_POSITION), "HOME_POSITION")
    assert home.latitude == deg_to_e7(HOME.lat_deg) and home.altitude == 488000
    assert ack_result(g.cmd(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 1e6),
                      M.MAV_CMD_SET_MESSAGE_INTERVAL) == M.MAV_RESULT_ACCEPTED
    (iv,) = of(g.cmd(M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE),
               "MESSAGE_INTERVAL")
    assert iv.interval_us == 1_000_000
    assert len(of(g.run(3.0), "ATTITUDE")) in (3, 4)
    g.cmd(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
    assert not of(g.run(1.0), "ATTITUDE")


def test_interval_of_a_message_id_beyond_uint16_is_denied_not_unencodable():
    g = Gcs()  # MESSAGE_INTERVAL.message_id is a uint16 (found by the fuzzer)
    for params in ((70000,), (M.MAVLINK_MSG_ID_MESSAGE_INTERVAL, 70000)):
        command = (M.MAV_CMD_GET_MESSAGE_INTERVAL if len(params) == 1
                   else M.MAV_CMD_REQUEST_MESSAGE)
        replies = g.cmd(command, *params)
        assert ack_result(replies, command) == M.MAV_RESULT_DENIED
        assert not of(replies, "MESSAGE_INTERVAL")
        for m in replies:
            m.pack(g.mav)


def test_reposition_command_int_flies_there():
    g = Gcs()
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.GUIDED)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0)
    g.run(5.0)
    lat, lon = local_to_global(3.0, -2.0, HOME)
    replies = g.send("command_int", 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                     M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan, deg_to_e7(lat),
                     deg_to_e7(lon), 2.5)
    assert ack_result(replies, M.MAV_CMD_DO_REPOSITION) == M.MAV_RESULT_ACCEPTED
    g.run(10.0)
    n, e, d = g.vehicle.flight.pos_ned
    assert math.dist((n, e, -d), (3.0, -2.0, 2.5)) < 0.2
    bad = g.send("command_int", 1, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                 M.MAV_CMD_DO_REPOSITION, 0, 0, -1, 1, 0, math.nan, 95 * 10**7, 0, 2.5)
    assert ack_result(bad, M.MAV_CMD_DO_REPOSITION) == M.MAV_RESULT_DENIED


# --------------------------------------------------------------------------- params etc.


def test_param_table_names_and_controller_switch():
    g = Gcs()
    names = [s.name for s in g.server.specs]
    assert all(len(n) <= 16 for n in names) and len(set(names)) == len(names)
    assert set(gain_names()) <= set(names)
    for n in ("CTRL_TYPE", "WPNAV_SPEED", "WPNAV_RADIUS", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT",
              "SIM_WIND_SPD", "SIM_WIND_DIR", "IBSM_ROLL_LAM", "PID_X_KP"):
        assert n in names
    (pv,) = of(g.send("param_set", 1, 1, b"CTRL_TYPE", 1.0, M.MAV_PARAM_TYPE_REAL32),
               "PARAM_VALUE")
    assert pv.param_value == 1.0 and g.vehicle.flight.controller == "ibsm"
    g.send("param_set", 1, 1, b"PID_X_KP", 6.5, M.MAV_PARAM_TYPE_REAL32)
    assert g.vehicle.flight.gains["pid"].get("x", "kp") == 6.5
    g.send("param_set", 1, 1, b"WPNAV_SPEED", 250.0, M.MAV_PARAM_TYPE_REAL32)
    assert g.vehicle.settings.cruise_speed_m_s == pytest.approx(2.5)
    g.send("param_set", 1, 1, b"SIM_WIND_SPD", 2.0, M.MAV_PARAM_TYPE_REAL32)
    assert g.vehicle.flight.params.environment.wind_ned_m_s[0] == pytest.approx(-2.0)
    (err,) = of(g.send("param_set", 1, 1, b"WPNAV_SPEED", math.nan, M.MAV_PARAM_TYPE_REAL32),
                "PARAM_ERROR")
    assert g.vehicle.settings.cruise_speed_m_s == pytest.approx(2.5)
    assert err.error == M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE


def test_timesync_uses_simulated_time_and_long_texts_are_chunked():
    g = Gcs()
    g.run(1.0)
    (ts,) = of(g.send("timesync", 0, 123), "TIMESYNC")
    assert ts.tc1 == 1_000_000_000 and ts.ts1 == 123
    g.vehicle.say("x" * 120, 4)
    texts = of(g.run(0.05), "STATUSTEXT")
    assert [m.chunk_seq for m in texts] == [0, 1, 2] and len({m.id for m in texts}) == 1
    assert "".join(m.text for m in texts) == "x" * 120


def _controller_texts(msgs: list) -> list[str]:
    return [m.text for m in of(msgs, "STATUSTEXT") if m.text.startswith("Controller: ")]


def test_banner_on_request_and_with_the_parameter_list_as_ardupilot():
    """A ground station that connects after start still learns the controller's label:
    MAV_CMD_DO_SEND_BANNER and PARAM_REQUEST_LIST make the vehicle say it again."""
    g = Gcs()
    g.run(0.5)
    g.heard.clear()
    replies = g.cmd(M.MAV_CMD_DO_SEND_BANNER)
    assert ack_result(replies, M.MAV_CMD_DO_SEND_BANNER) == M.MAV_RESULT_ACCEPTED
    assert _controller_texts(replies + g.run(0.2)) == ["Controller: PID"]
    replies = g.send("param_set", 1, 1, b"CTRL_TYPE", 2.0, M.MAV_PARAM_TYPE_REAL32)
    assert _controller_texts(replies + g.run(0.2)) == ["Controller: SE3"]
    replies = g.send("param_request_list", 1, 1)
    assert _controller_texts(replies + g.run(0.2)) == ["Controller: SE3"]
    replies = g.send("param_request_list", 7, 1)  # another system's list: not ours
    assert _controller_texts(replies + g.run(0.2)) == []
