"""The flight the ground station rebuilds from telemetry (gcs.files.flight_log) and its
tracking metrics, the last armed flight only."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.files.flight_log import flight_metrics, track_from_messages

R = mavlink2


def test_flight_metrics_from_telemetry():
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = R.MAVLink(None)

    def wire(msg):
        (m,) = parser.parse_buffer(msg.pack(mav))
        return m

    msgs = [wire(mav.heartbeat_encode(15, 3, 128 | 1, 3, 4))]
    for k in range(201):
        t_ms = 1000 + 50 * k
        msgs.append(wire(mav.position_target_local_ned_encode(t_ms, 1, 0, 1.0 * k / 200, 0, -3,
                                                              0, 0, 0, 0, 0, 0, 0, 0)))
        off = 0.1 if k % 2 else -0.1
        msgs.append(wire(mav.local_position_ned_encode(t_ms, k / 200 + off, 0, -3, 0, 0, 0)))
        msgs.append(wire(mav.attitude_encode(t_ms, 0, 0, 0, 0, 0, 0)))
    track = track_from_messages(msgs)
    assert len(track.t_s) == 201 and track.armed.all()
    m = flight_metrics(track)
    assert m["rms_error_m"] == pytest.approx(0.1, rel=1e-6)
    assert m["max_error_m"] == pytest.approx(0.1, rel=1e-6)
    assert m["itae"] == pytest.approx(0.1 * 10.0 ** 2 / 2, rel=1e-3)
    assert math.isnan(flight_metrics(track_from_messages([]))["rms_error_m"])


def test_metrics_use_the_last_flight_only():
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    parser = R.MAVLink(None)

    def wire(msg):
        (m,) = parser.parse_buffer(msg.pack(mav))
        return m

    msgs = []
    for flight, err in ((0, 1.0), (1, 0.01)):
        msgs.append(wire(mav.heartbeat_encode(15, 3, 129, 3, 4)))  # armed
        for k in range(50):
            t = 1000 * (1 + 100 * flight) + 50 * k
            msgs.append(wire(mav.position_target_local_ned_encode(t, 1, 0, 0, 0, -2, 0, 0, 0,
                                                                  0, 0, 0, 0, 0)))
            msgs.append(wire(mav.local_position_ned_encode(t, err, 0, -2, 0, 0, 0)))
        msgs.append(wire(mav.heartbeat_encode(15, 3, 1, 3, 3)))  # disarmed
        msgs.append(wire(mav.local_position_ned_encode(t + 50, 0, 0, 0, 0, 0, 0)))
    m = flight_metrics(track_from_messages(msgs))
    assert m["max_error_m"] == pytest.approx(0.01, rel=1e-5)
