"""Messages scripts and ground stations wait for, as ArduCopter sends them: EKF_STATUS_REPORT,
RC_CHANNELS, VIBRATION (streams) and PROTOCOL_VERSION (on request).

The expected numbers are ArduPilot's and the MAVLink spec's, written out here, never
read from the code under test: the EKF_STATUS_FLAGS bits (ardupilotmega.xml) and the
flags ArduPilot's autotest waits for (831), DroneKit's ``is_armable`` and ``ekf_ok``
rules, ArduPilot SITL's idle RC input (``AP_RCProtocol_UDP``), PROTOCOL_VERSION's wire
layout (common.xml: id 300, 22-byte payload, CRC extra 217).  Scripted sequences run on
fake (simulated) time; the last test drives the real vehicle process over 127.0.0.1.
"""

from __future__ import annotations

import math
import struct
import time

import pytest
from pymavlink.generator.mavcrc import x25crc

from tests.support.autopilot_process import ARM, GUIDED, SET_MODE, TAKEOFF
from tests.support.autopilot_process import Vehicle as VehicleProcess
from tests.support.vehicle_protocol_gcs import Gcs, M, ack_result, of

# ArduPilot's EKF_STATUS_FLAGS (ardupilotmega.xml)
EKF_ATTITUDE, EKF_VELOCITY_HORIZ, EKF_VELOCITY_VERT = 1, 2, 4
EKF_POS_HORIZ_REL, EKF_POS_HORIZ_ABS, EKF_POS_VERT_ABS, EKF_POS_VERT_AGL = 8, 16, 32, 64
EKF_CONST_POS_MODE, EKF_PRED_POS_HORIZ_REL, EKF_PRED_POS_HORIZ_ABS = 128, 256, 512
EKF_UNINITIALIZED, EKF_GPS_GLITCHING = 1024, 32768
HEALTHY_EKF = 831  # Tools/autotest's wait_ekf_happy: 1|2|4|8|16|32|256|512

# MAVLink message ids (common.xml / ardupilotmega.xml)
RC_CHANNELS_ID, EKF_STATUS_REPORT_ID, VIBRATION_ID, PROTOCOL_VERSION_ID = 65, 193, 241, 300
REQUEST_MESSAGE, REQUEST_PROTOCOL_VERSION = 512, 519
SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL = 511, 510
ACCEPTED, DENIED = 0, 2
UINT16_MAX = 65535

SITL_RC_IDLE = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800)
"""AP_RCProtocol_UDP::set_default_pwm_input_values(): channels 1-8 with no transmitter."""
STREAM_HZ = 4.0  # DroneKit's connect(rate=4) and MAVProxy's streamrate 4, for every stream
STREAMS = {"EKF_STATUS_REPORT": EKF_STATUS_REPORT_ID, "VIBRATION": VIBRATION_ID,
           "RC_CHANNELS": RC_CHANNELS_ID}


def dronekit_ekf_ok(flags: int, armed: bool) -> bool:
    """DroneKit's Vehicle.ekf_ok (ArduCopter's position_ok())."""
    if armed:
        return bool(flags & EKF_POS_HORIZ_ABS) and not flags & EKF_CONST_POS_MODE
    return bool(flags & EKF_POS_HORIZ_ABS) or bool(flags & EKF_PRED_POS_HORIZ_ABS)


def dronekit_is_armable(mode: str, fix_type: int, flags: int) -> bool:
    """DroneKit's Vehicle.is_armable, with the 3-D fix this test also asks for."""
    return (mode != "INITIALISING" and fix_type > 1 and fix_type >= 3
            and bool(flags & EKF_PRED_POS_HORIZ_ABS))


def wire(msg, sysid: int = 1, compid: int = 1) -> bytes:
    return msg.pack(M.MAVLink(None, srcSystem=sysid, srcComponent=compid))


def round_trip(msg):
    """The message as a pymavlink receiver decodes it off the wire."""
    (decoded,) = M.MAVLink(None).parse_buffer(wire(msg))
    return decoded


def decode_protocol_version(packet: bytes) -> tuple[int, int, int, bytes, bytes]:
    """PROTOCOL_VERSION decoded by hand from a MAVLink 2 packet (common.xml's layout)."""
    magic, plen, incompat, _compat, _seq, sysid, compid = struct.unpack_from("<BBBBBBB", packet)
    msg_id = int.from_bytes(packet[7:10], "little")
    assert (magic, msg_id, incompat, sysid, compid) == (0xFD, PROTOCOL_VERSION_ID, 0, 1, 1)
    assert len(packet) == 10 + plen + 2 and plen <= 22
    crc = x25crc(packet[1:10 + plen])
    crc.accumulate(bytes([217]))
    assert struct.unpack_from("<H", packet, 10 + plen)[0] == crc.crc
    payload = packet[10:10 + plen] + bytes(22 - plen)  # MAVLink 2 trims trailing zeros
    return struct.unpack("<HHH8s8s", payload)


def fly(g: Gcs, alt: float = 2.0) -> None:
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, GUIDED)
    assert ack_result(g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), 400) == ACCEPTED
    assert ack_result(g.cmd(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, 0, 0, alt), 22) \
        == ACCEPTED
    g.run(alt + 4.0)
    assert g.vehicle.flying


def arrivals(g: Gcs, kind: str, seconds: float) -> list[float]:
    """Simulated times at which ``kind`` was sent over ``seconds`` (50 ms loop steps)."""
    times = []
    end = g.now + seconds
    while g.now < end - 1e-9:
        sent = len(of(g.run(0.05), kind))
        times += [g.now] * sent
    return times


# --------------------------------------------------------------------------- default rates


@pytest.mark.parametrize("kind", sorted(STREAMS))
def test_streamed_at_four_hz_by_default(kind):
    g = Gcs()
    times = arrivals(g, kind, 10.0)
    assert abs(len(times) - 10.0 * STREAM_HZ) <= 1, len(times)
    gaps = {round(b - a, 6) for a, b in zip(times, times[1:], strict=False)}
    assert gaps == {1.0 / STREAM_HZ}
    (iv,) = of(g.cmd(GET_MESSAGE_INTERVAL, STREAMS[kind]), "MESSAGE_INTERVAL")
    assert (iv.message_id, iv.interval_us) == (STREAMS[kind], 250_000)


# --------------------------------------------------------------------------- field values


def test_ekf_status_report_is_a_healthy_ekf_disarmed_and_armed():
    g = Gcs()
    ground = round_trip(of(g.run(1.0), "EKF_STATUS_REPORT")[-1])
    fly(g)
    air = round_trip(of(g.run(1.0), "EKF_STATUS_REPORT")[-1])
    for report, armed in ((ground, False), (air, True)):
        assert report.flags == HEALTHY_EKF
        assert not report.flags & (EKF_CONST_POS_MODE | EKF_UNINITIALIZED | EKF_GPS_GLITCHING)
        assert dronekit_ekf_ok(report.flags, armed)
        assert dronekit_is_armable("GUIDED", 3, report.flags)
        # ArduPilot's variances are innovation test ratios: < 0.5 good, 0.8 the failsafe
        for var in (report.velocity_variance, report.pos_horiz_variance,
                    report.pos_vert_variance, report.compass_variance):
            assert 0.0 < var < 0.5
        assert report.terrain_alt_variance == 0.0  # no rangefinder
        assert report.airspeed_variance == 0.0  # no airspeed sensor
    assert g.vehicle.armed


def test_rc_channels_are_sitl_idle_input():
    g = Gcs()
    out = g.run(0.8)  # sent at 0.05, 0.3, 0.55, 0.8 s
    rc = round_trip(of(out, "RC_CHANNELS")[-1])
    assert rc.chancount == 8
    assert tuple(getattr(rc, f"chan{i}_raw") for i in range(1, 9)) == SITL_RC_IDLE
    assert all(getattr(rc, f"chan{i}_raw") == UINT16_MAX for i in range(9, 19))
    assert rc.rssi == 255  # MAVLink: 255 invalid/unknown
    assert rc.time_boot_ms == 800  # simulated time
    fly(g)  # no transmitter: the same input in flight
    rc = of(g.run(0.5), "RC_CHANNELS")[-1]
    assert tuple(getattr(rc, f"chan{i}_raw") for i in range(1, 9)) == SITL_RC_IDLE


def test_vibration_small_on_the_ground_more_in_flight_never_clipping():
    g = Gcs()
    ground = round_trip(of(g.run(0.8), "VIBRATION")[-1])
    assert ground.time_usec == 800_000  # simulated time
    fly(g)
    air = of(g.run(1.0), "VIBRATION")[-1]
    for m in (ground, air):
        assert (m.clipping_0, m.clipping_1, m.clipping_2) == (0, 0, 0)
    levels = {"ground": (ground.vibration_x, ground.vibration_y, ground.vibration_z),
              "air": (air.vibration_x, air.vibration_y, air.vibration_z)}
    assert all(0.0 < v < 0.1 for v in levels["ground"])  # m/s/s: sensor noise only
    # ArduPilot's wiki: below 30 m/s/s is acceptable, below 15 good
    assert all(0.5 < v < 15.0 for v in levels["air"])
    assert all(a > b for a, b in zip(levels["air"], levels["ground"], strict=True))


# --------------------------------------------------------------------------- intervals


@pytest.mark.parametrize("kind", sorted(STREAMS))
def test_set_message_interval_changes_and_disables_the_stream(kind):
    g = Gcs()
    msg_id = STREAMS[kind]

    def interval() -> int:
        (iv,) = of(g.cmd(GET_MESSAGE_INTERVAL, msg_id), "MESSAGE_INTERVAL")
        return iv.interval_us

    g.run(0.5)
    assert ack_result(g.cmd(SET_MESSAGE_INTERVAL, msg_id, 1_000_000),
                      SET_MESSAGE_INTERVAL) == ACCEPTED
    assert interval() == 1_000_000
    assert len(arrivals(g, kind, 5.0)) in (5, 6)
    assert ack_result(g.cmd(SET_MESSAGE_INTERVAL, msg_id, 100_000),
                      SET_MESSAGE_INTERVAL) == ACCEPTED
    assert abs(len(arrivals(g, kind, 2.0)) - 20) <= 1
    assert ack_result(g.cmd(SET_MESSAGE_INTERVAL, msg_id, -1), SET_MESSAGE_INTERVAL) \
        == ACCEPTED
    assert interval() == -1
    assert arrivals(g, kind, 3.0) == []
    replies = g.cmd(REQUEST_MESSAGE, msg_id)  # still there on request
    assert ack_result(replies, REQUEST_MESSAGE) == ACCEPTED and len(of(replies, kind)) == 1
    assert ack_result(g.cmd(SET_MESSAGE_INTERVAL, msg_id, 0), SET_MESSAGE_INTERVAL) \
        == ACCEPTED  # 0: back to the default
    assert interval() == 250_000
    assert abs(len(arrivals(g, kind, 5.0)) - 20) <= 1


def test_other_streams_are_untouched_by_the_new_ones():
    g = Gcs()
    g.cmd(SET_MESSAGE_INTERVAL, RC_CHANNELS_ID, -1)
    out = g.run(2.0)
    assert not of(out, "RC_CHANNELS")
    assert abs(len(of(out, "SERVO_OUTPUT_RAW")) - 20) <= 1  # its ArduPilot stream partner
    assert abs(len(of(out, "EKF_STATUS_REPORT")) - 8) <= 1


# --------------------------------------------------------------------------- PROTOCOL_VERSION


@pytest.mark.parametrize("trusted", [True, False])
@pytest.mark.parametrize("command,params", [(REQUEST_PROTOCOL_VERSION, (1,)),
                                            (REQUEST_MESSAGE, (PROTOCOL_VERSION_ID,))],
                         ids=["REQUEST_PROTOCOL_VERSION", "REQUEST_MESSAGE_300"])
def test_protocol_version_answers_both_request_forms(command, params, trusted):
    g = Gcs()
    g.run(0.1)
    replies = g.cmd(command, *params, trusted=trusted)  # a read: answered even unsigned
    assert ack_result(replies, command) == ACCEPTED
    assert [m.get_type() for m in replies] == ["COMMAND_ACK", "PROTOCOL_VERSION"]
    version, lo, hi, spec_hash, lib_hash = decode_protocol_version(wire(replies[1]))
    assert (version, lo, hi) == (200, 100, 200)  # MAVLink 2.0 now, 1.0 to 2.0 supported
    assert spec_hash == lib_hash == bytes(8)  # unknown


def test_protocol_version_is_not_a_stream():
    g = Gcs()
    assert ack_result(g.cmd(SET_MESSAGE_INTERVAL, PROTOCOL_VERSION_ID, 1_000_000),
                      SET_MESSAGE_INTERVAL) == DENIED
    (iv,) = of(g.cmd(GET_MESSAGE_INTERVAL, PROTOCOL_VERSION_ID), "MESSAGE_INTERVAL")
    assert iv.interval_us == 0  # not available as a stream
    assert not of(g.run(2.0), "PROTOCOL_VERSION")


# --------------------------------------------------------------------------- real process


@pytest.fixture
def vehicle(tmp_path):
    v = VehicleProcess(tmp_path)
    yield v
    assert v.stop() == 0


def mode_name(hb) -> str:
    from pymavlink import mavutil

    return mavutil.mode_string_v10(hb)


def armed(hb) -> bool:
    return bool(hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)


def is_armable(v: VehicleProcess) -> bool:
    hb, gps, ekf = (v.last.get(k) for k in ("HEARTBEAT", "GPS_RAW_INT", "EKF_STATUS_REPORT"))
    if hb is None or gps is None or ekf is None:
        return False
    return (dronekit_is_armable(mode_name(hb), gps.fix_type, ekf.flags)
            and dronekit_ekf_ok(ekf.flags, armed(hb)))


@pytest.mark.timeout(400)
def test_dronekit_style_arm_and_takeoff_over_udp(vehicle):
    """DroneKit's documented arm_and_takeoff: wait for is_armable, GUIDED, arm, wait for
    armed, take off, wait for 95 % of the altitude; every wait is on a condition."""
    v = vehicle
    kinds = ("HEARTBEAT", "GPS_RAW_INT", "EKF_STATUS_REPORT")
    v.wait(kinds, 60.0, lambda m: is_armable(v))
    assert mode_name(v.last["HEARTBEAT"]) == "STABILIZE"
    rc = v.wait("RC_CHANNELS", 30.0)
    assert rc.chancount == 8 and (rc.chan3_raw, rc.chan9_raw, rc.rssi) == (1000, UINT16_MAX, 255)
    ground_vibe = v.wait("VIBRATION", 30.0)

    assert v.command(SET_MODE, 1, GUIDED) == ACCEPTED
    assert v.command(ARM, 1) == ACCEPTED
    v.wait("HEARTBEAT", 30.0, armed)
    ekf = v.wait("EKF_STATUS_REPORT", 30.0, lambda m: armed(v.last["HEARTBEAT"]))
    assert dronekit_ekf_ok(ekf.flags, armed=True) and ekf.flags == HEALTHY_EKF
    assert v.command(TAKEOFF, 0, 0, 0, math.nan, 0, 0, 2.0) == ACCEPTED
    v.wait("GLOBAL_POSITION_INT", 120.0, lambda m: m.relative_alt >= 0.95 * 2000)
    air_vibe = v.wait("VIBRATION", 30.0)
    # realistic sensing, no vibration modelled: the accelerometer's noise floor at rest,
    # in the air below ArduPilot's "good" 15 m/s/s
    assert 0.0 < ground_vibe.vibration_z < 0.1 and 0.0 < air_vibe.vibration_z < 15.0

    # the version handshake of QGroundControl 4.2 and older, off the real socket: pymavlink
    # has no PROTOCOL_VERSION class, so it arrives as UNKNOWN_300 and is decoded by hand
    v.conn.mav.command_long_send(1, 1, REQUEST_PROTOCOL_VERSION, 0, 1, 0, 0, 0, 0, 0, 0)
    ack = packet = None
    end = time.monotonic() + 30.0
    while (ack is None or packet is None) and time.monotonic() < end:
        m = v.conn.recv_match(blocking=True, timeout=0.2)
        if m is None:
            continue
        if m.get_type() == "COMMAND_ACK" and m.command == REQUEST_PROTOCOL_VERSION:
            ack = m
        elif m.get_type() == f"UNKNOWN_{PROTOCOL_VERSION_ID}":
            packet = bytes(m.data)
    assert ack is not None and ack.result == ACCEPTED
    assert packet is not None
    assert decode_protocol_version(packet)[:3] == (200, 100, 200)
