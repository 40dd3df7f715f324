"""MAV_CMD_DO_FENCE_ENABLE as ArduCopter answers it (MAVProxy's `fence enable` and
`fence disable` send it): param1 1 enables and 0 disables the fence by setting
FENCE_ENABLE, 2 disables the floor only; anything else is refused."""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from tests.support.vehicle_protocol_gcs import Gcs, ack_result, hover, of

M = mavlink2
FENCE_ENABLE = M.MAV_CMD_DO_FENCE_ENABLE


def fence_enable_values(replies: list) -> list[float]:
    return [m.param_value for m in of(replies, "PARAM_VALUE") if m.param_id == "FENCE_ENABLE"]


def test_enable_and_disable_set_fence_enable_and_say_so():
    g = Gcs()
    assert g.server.values["FENCE_ENABLE"] == 0 and not g.vehicle.fence_settings.enable
    replies = g.cmd(FENCE_ENABLE, 1)
    assert ack_result(replies, FENCE_ENABLE) == M.MAV_RESULT_ACCEPTED
    assert fence_enable_values(replies) == [1.0]             # after the ACK, as ArduPilot
    assert g.server.values["FENCE_ENABLE"] == 1 and g.vehicle.fence_settings.enable
    g.run(1.0)
    assert of(g.heard, "FENCE_STATUS")                       # sent while the fence is on
    replies = g.cmd(FENCE_ENABLE, 0)
    assert ack_result(replies, FENCE_ENABLE) == M.MAV_RESULT_ACCEPTED
    assert fence_enable_values(replies) == [0.0]
    assert not g.vehicle.fence_settings.enable


def test_disable_floor_only_changes_nothing_here_and_bad_values_are_refused():
    g = Gcs()
    g.cmd(FENCE_ENABLE, 1)
    replies = g.cmd(FENCE_ENABLE, 2)                         # no floor fence to disable
    assert ack_result(replies, FENCE_ENABLE) == M.MAV_RESULT_ACCEPTED
    assert not fence_enable_values(replies) and g.vehicle.fence_settings.enable
    for bad in (3, -1, 0.5, math.nan):
        assert ack_result(g.cmd(FENCE_ENABLE, bad), FENCE_ENABLE) == M.MAV_RESULT_DENIED
    assert g.server.values["FENCE_ENABLE"] == 1
    unsigned = g.cmd(FENCE_ENABLE, 0, trusted=False)         # signing on, unsigned sender
    assert ack_result(unsigned, FENCE_ENABLE) == M.MAV_RESULT_DENIED
    assert g.vehicle.fence_settings.enable


def test_a_fence_enabled_by_command_acts_in_flight():
    g = Gcs()
    g.send("param_set", 1, 1, b"FENCE_ALT_MAX", 10.0, M.MAV_PARAM_TYPE_REAL32)
    hover(g, 3.0)
    assert ack_result(g.cmd(FENCE_ENABLE, 1), FENCE_ENABLE) == M.MAV_RESULT_ACCEPTED
    g.send("set_position_target_local_ned", 0, 1, 1, M.MAV_FRAME_LOCAL_NED, 0b110111111000,
           0.0, 0.0, -15.0, 0, 0, 0, 0, 0, 0, 0, 0)
    g.run(15.0)                                      # climbs to the 10 m ceiling, breaches
    texts = [m.text for m in of(g.heard, "STATUSTEXT")]
    assert any("fence" in t.lower() for t in texts), texts
    assert g.vehicle.mode != M.COPTER_MODE_GUIDED        # the breach's recovery took over
