"""Telemetry stream scheduler on a fake simulated clock."""

from __future__ import annotations

import math

import pytest

from autopilot.mavlink.streams import (
    DEFAULT_STREAM_HZ,
    StreamScheduler,
    message_id,
    message_name,
)


def count_due(sched: StreamScheduler, name: str, dt: float, duration: float) -> int:
    n = 0
    for k in range(round(duration / dt)):
        n += name in sched.due(k * dt)
    return n


def test_default_table_matches_design():
    assert DEFAULT_STREAM_HZ["HEARTBEAT"] == 1.0
    assert DEFAULT_STREAM_HZ["ATTITUDE"] == 20.0
    assert DEFAULT_STREAM_HZ["LOCAL_POSITION_NED"] == 20.0
    assert DEFAULT_STREAM_HZ["GLOBAL_POSITION_INT"] == 10.0
    assert DEFAULT_STREAM_HZ["GPS_RAW_INT"] == 5.0
    assert DEFAULT_STREAM_HZ["VFR_HUD"] == 4.0
    assert DEFAULT_STREAM_HZ["SERVO_OUTPUT_RAW"] == 10.0
    # ArduPilot's, at the 4 Hz DroneKit and MAVProxy ask ArduCopter for
    assert DEFAULT_STREAM_HZ["EKF_STATUS_REPORT"] == 4.0
    assert DEFAULT_STREAM_HZ["VIBRATION"] == 4.0
    assert DEFAULT_STREAM_HZ["RC_CHANNELS"] == 4.0
    assert DEFAULT_STREAM_HZ["FENCE_STATUS"] == 1.0  # built only while FENCE_ENABLE is 1
    # built only with realistic sensing
    for name in ("RAW_IMU", "SCALED_PRESSURE", "SIMSTATE"):
        assert DEFAULT_STREAM_HZ[name] == 4.0
    assert len(DEFAULT_STREAM_HZ) == 22
    assert all(message_id(name) is not None for name in DEFAULT_STREAM_HZ)
    with pytest.raises(TypeError):
        DEFAULT_STREAM_HZ["ATTITUDE"] = 1.0  # type: ignore[index]


def test_id_name_mapping():
    assert message_id("ATTITUDE") == 30
    assert message_name(30) == "ATTITUDE"
    assert message_id("HEARTBEAT") == 0
    assert message_id("NOT_A_MESSAGE") is None
    assert message_name(99999) is None
    # PROTOCOL_VERSION (common.xml id 300) is missing from pymavlink's dialect
    assert message_id("PROTOCOL_VERSION") == 300
    assert message_name(300) == "PROTOCOL_VERSION"


def test_everything_due_first_then_at_its_rate():
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert set(sched.due(0.0)) == set(DEFAULT_STREAM_HZ)
    assert sched.due(0.001) == []
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert count_due(sched, "ATTITUDE", 0.01, 1.0) == 20
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert count_due(sched, "HEARTBEAT", 0.01, 3.0) == 3
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert count_due(sched, "VFR_HUD", 0.01, 10.0) == 40


def test_no_drift_when_step_does_not_divide_interval():
    # 20 Hz with a 13 ms step: rescheduling from "now" would give ~1923 in 100 s.
    sched = StreamScheduler({"ATTITUDE": 20.0})
    n = count_due(sched, "ATTITUDE", 0.013, 100.0)
    assert abs(n - 2000) <= 1


def test_late_stream_is_sent_once_and_skips_missed_slots():
    sched = StreamScheduler({"GLOBAL_POSITION_INT": 10.0})
    assert sched.due(0.0) == ["GLOBAL_POSITION_INT"]
    assert sched.due(1.05) == ["GLOBAL_POSITION_INT"]  # ten slots missed: one message
    assert sched.due(1.06) == []
    assert sched.due(1.099) == []
    assert sched.due(1.1) == ["GLOBAL_POSITION_INT"]  # keeps the 0.1 s phase


def test_set_interval_semantics():
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert sched.interval_us("ATTITUDE") == 50_000
    assert sched.set_interval("ATTITUDE", -1)
    assert sched.interval_us("ATTITUDE") == -1
    assert "ATTITUDE" not in sched.due(0.0)
    assert count_due(sched, "ATTITUDE", 0.01, 1.0) == 0
    assert sched.set_interval("ATTITUDE", 200_000)
    assert sched.interval_us("ATTITUDE") == 200_000
    sched2 = StreamScheduler(DEFAULT_STREAM_HZ)
    sched2.set_interval("ATTITUDE", 200_000)
    assert count_due(sched2, "ATTITUDE", 0.01, 2.0) == 10
    assert sched.set_interval("ATTITUDE", 0)
    assert sched.interval_us("ATTITUDE") == 50_000


def test_interval_change_takes_effect_at_next_due():
    sched = StreamScheduler({"HEARTBEAT": 1.0})
    sched.due(0.0)
    assert sched.due(0.5) == []
    sched.set_interval("HEARTBEAT", 100_000)
    assert sched.due(0.5) == ["HEARTBEAT"]
    assert sched.due(0.6) == ["HEARTBEAT"]


def test_refused_requests_change_nothing():
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert not sched.set_interval("PARAM_VALUE", 100_000)  # real message, not a stream
    assert sched.interval_us("PARAM_VALUE") == 0  # "not available"
    assert not sched.set_interval("NOT_A_MESSAGE", 100_000)
    assert not sched.set_interval("ATTITUDE", -5)
    assert not sched.set_interval("ATTITUDE", math.nan)
    assert sched.interval_us("ATTITUDE") == 50_000


def test_by_id_helpers():
    sched = StreamScheduler(DEFAULT_STREAM_HZ)
    assert sched.set_interval_by_id(30, 1_000_000)
    assert sched.interval_us_by_id(30) == 1_000_000
    assert not sched.set_interval_by_id(99999, 1000)
    assert sched.interval_us_by_id(99999) == 0


def test_zero_default_rate_is_available_but_off():
    sched = StreamScheduler({"HEARTBEAT": 1.0, "ATTITUDE": 0.0})
    assert sched.supports("ATTITUDE")
    assert sched.interval_us("ATTITUDE") == -1
    assert sched.due(0.0) == ["HEARTBEAT"]
    assert sched.set_interval("ATTITUDE", 0)
    assert sched.interval_us("ATTITUDE") == -1
    assert sched.set_interval("ATTITUDE", 500_000)
    assert "ATTITUDE" in sched.due(0.1)


def test_bad_defaults_are_refused():
    with pytest.raises(ValueError):
        StreamScheduler({"NOT_A_MESSAGE": 1.0})
    with pytest.raises(ValueError):
        StreamScheduler({"ATTITUDE": -1.0})
    with pytest.raises(ValueError):
        StreamScheduler({"ATTITUDE": math.inf})
