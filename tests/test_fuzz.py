"""Fuzzing the real `autopilot` process: garbage and hostile MAVLink at a hovering vehicle
(the packets: tests/support/mavlink_fuzz.py, what is sent, what is filtered out and why), and the
fuzzer's own expectations checked against the specification (the manual's tables)."""

from __future__ import annotations

import math
import socket
import time

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.autopilot_process import GUIDED
from tests.support.mavlink_fuzz import (
    BAD_MODES,
    MODES,
    PARAM_RANGES,
    Fuzzer,
    bad_param,
    moves_the_vehicle,
    refused_by_spec,
    spec_modes,
    spec_param_ranges,
)
from tests.support.piloted import Piloted, hover_at

R = mavlink2



def test_fuzzer_is_seeded_and_filters_what_the_vehicle_would_obey():
    a, b, c = Fuzzer(7), Fuzzer(7), Fuzzer(8)
    stream = [a.packet() for _ in range(50)]
    assert stream == [b.packet() for _ in range(50)]       # one seed, one stream
    assert len(set(stream)) > 40                            # a stream, not one packet
    assert stream != [c.packet() for _ in range(50)]       # another seed, another stream
    m = mavlink2.MAVLink(None)
    assert moves_the_vehicle(m.set_mode_encode(1, 1, 9))
    assert not moves_the_vehicle(m.set_mode_encode(7, 1, 9))  # someone else's
    assert moves_the_vehicle(m.command_long_encode(0, 0, R.MAV_CMD_NAV_LAND, 0, *[0] * 7))
    assert not moves_the_vehicle(m.command_long_encode(1, 1, 31000, 0, *[0] * 7))
    assert not moves_the_vehicle(m.command_long_encode(
        1, 1, R.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, *[0] * 7))  # unsupported: UNSUPPORTED
    assert not moves_the_vehicle(m.command_long_encode(
        1, 1, R.MAV_CMD_REQUEST_MESSAGE, 0, *[0] * 7))  # a read
    assert moves_the_vehicle(m.param_set_encode(1, 1, b"PID_X_KP", 1.0, 9))
    assert not moves_the_vehicle(m.param_set_encode(1, 1, b"NO_SUCH", 1.0, 9))
    assert moves_the_vehicle(m.mission_item_int_encode(1, 1, 0, 6, 16, 2, 1, *[0] * 4,
                                                       473977420, 85455940, 5.0, 0))


SAMPLE_PARAMETERS = """
## The parameter table

| name | default | range | meaning |
|------|---------|-------|---------|
| CTRL_TYPE | 0 | 0..1 | active controller |
| `PID_<CH>_KP/KI/KD` | shipped gains | 0..10000 | PID gains |
| GUID_TIMEOUT | 1 | 0.1..10 | guided target age |

Text after the table.
"""

SAMPLE_MODES = """
## The modes (HEARTBEAT custom_mode)

| # | mode | on the ground | in the air |
|---|------|---------------|------------|
| 0 | STABILIZE | idle | holds |
| 16, 17 | POSHOLD, BRAKE | idle | hold |
"""


def test_fuzzer_reads_the_manuals_parameter_and_mode_tables():
    """The "may obey" filter and the refusable values come from the specification (the
    manual's tables), not from the code under test."""
    ranges = spec_param_ranges(SAMPLE_PARAMETERS)
    assert ranges == {"CTRL_TYPE": (0, 1), "GUID_TIMEOUT": (0.1, 10.0),
                      **{f"PID_{ch}_{t}": (0, 10000) for ch in ("X", "Y", "Z", "ROLL",
                                                               "PITCH", "YAW")
                         for t in ("KP", "KI", "KD")}}
    assert spec_modes(SAMPLE_MODES) == {0, 16, 17}
    assert PARAM_RANGES["WPNAV_SPEED"] == (10, 2000) and "IBSM_YAW_K2" in PARAM_RANGES
    assert {0, 3, 4, 6, 9} <= MODES and not MODES & set(BAD_MODES)
    rng = np.random.default_rng(1)
    assert all(refused_by_spec(*bad_param(rng)) for _ in range(500))


FUZZ_PACKETS = 5000


@pytest.mark.slow
def test_fuzzed_vehicle_keeps_pace_answers_and_holds_its_hover(tmp_path):
    v = Piloted(tmp_path)
    try:
        hover = hover_at(v, 5.0)
        gains = {n: v.param(n) for n in ("PID_X_KP", "PID_Z_KD", "CTRL_TYPE", "WPNAV_SPEED",
                                          "FS_GCS_ENABLE", "SIM_WIND_SPD")}
        hostile = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        hostile.bind(("127.0.0.1", 0))
        target = v.address
        fuzz = Fuzzer(seed=2024)
        v.drain()
        worst, beats, first, last = 0.0, 0, None, None
        sent = 0
        while sent < FUZZ_PACKETS:
            for _ in range(25):
                hostile.sendto(fuzz.packet(), target)
                sent += 1
            for m in v.sync():  # flow control: the vehicle has handled the batch
                if m.get_type() == "LOCAL_POSITION_NED":
                    worst = max(worst, math.dist((m.x, m.y, m.z), hover))
                    first = first or (time.monotonic(), m.time_boot_ms)
                    last = (time.monotonic(), m.time_boot_ms)
                elif m.get_type() == "HEARTBEAT":
                    beats += 1
                    assert m.custom_mode == GUIDED, m.custom_mode
                    assert m.base_mode & R.MAV_MODE_FLAG_SAFETY_ARMED
        hostile.close()
        wall = last[0] - first[0]
        sim = (last[1] - first[1]) / 1000.0
        print(f"fuzz: {sent} datagrams {fuzz.kinds} in {wall:.1f} s wall, {sim:.1f} s sim, "
              f"{beats} heartbeats, worst hover error {worst:.3f} m")
        # (the loop's pace under fuzz, simulated / wall time: benchmarks/bench_reliability.py)
        assert beats >= 0.8 * sim  # 1 Hz of simulated time
        end = v.sim_s() + 2.0
        while v.sim_s() < end:
            m = v.wait("LOCAL_POSITION_NED")
            worst = max(worst, math.dist((m.x, m.y, m.z), hover))
        assert worst < 0.5, (worst, v.texts[-30:])
        assert v.mode_armed() == (GUIDED, True)
        v.conn.mav.ping_send(123456, 7, 0, 0)
        pong = v.wait("PING", 5.0, lambda m: m.seq == 7 and m.target_system == 255)
        assert pong.time_usec == 123456
        assert {n: v.param(n) for n in gains} == gains
    finally:
        assert v.stop() == 0
    counts = v.summary()
    assert counts["handler_errors"] == 0, v.stderr_text()[-2000:]
    assert counts["parse_errors"] > 0.1 * FUZZ_PACKETS
    assert "autopilot: dropped" not in v.stderr_text()


