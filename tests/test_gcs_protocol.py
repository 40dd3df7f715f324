"""The ground station's I/O-free protocol clients on their own (scripted messages, fake
time): mode names, the vehicle clock estimate, STATUSTEXT chunks, a command in
progress, parameter values, and the controller's announcement and selection."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.protocol.guided_leg import ClockEstimate
from gcs.protocol.vehicle_state import mode_name, mode_number

R = mavlink2


def test_mode_names_follow_arducopter_numbering():
    assert (mode_name(3), mode_name(4), mode_name(9), mode_name(42)) == (
        "AUTO", "GUIDED", "LAND", "MODE 42")
    assert mode_number("loiter") == 5
    with pytest.raises(ValueError, match="unknown mode"):
        mode_number("WARP")


def test_clock_estimate_measures_speedup():
    c = ClockEstimate()
    assert c.now(0.0) is None
    for k in range(300):
        c.update(k * 0.01, 100.0 + k * 0.01 * 20.0)
    assert c.speedup == pytest.approx(20.0, rel=1e-6)
    assert c.now(2.995) == pytest.approx(100.0 + 2.995 * 20.0, rel=1e-6)


def _vehicle_msg(name: str, *args):
    mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
    (m,) = R.MAVLink(None).parse_buffer(getattr(mav, f"{name}_encode")(*args).pack(mav))
    return m


def test_statustext_chunks_are_joined():
    from gcs.protocol.statustext import StatusTextAssembler

    a = StatusTextAssembler()
    text = "Target ignored: targets are only followed in GUIDED mode, not AUTO"
    first = _vehicle_msg("statustext", 4, text[:50].encode(), 7, 0)
    second = _vehicle_msg("statustext", 4, text[50:].encode(), 7, 1)
    assert a.feed(first, 0.0) is None
    assert a.feed(second, 0.1) == (4, text)
    assert a.feed(_vehicle_msg("statustext", 6, b"Armed", 0, 0), 0.2) == (6, "Armed")
    assert a.feed(_vehicle_msg("statustext", 2, b"x" * 50, 9, 0), 1.0) is None
    assert a.flush(1.5) == [] and a.flush(2.0) == [(2, "x" * 50)]


def test_command_in_progress_waits_without_resending():
    from gcs.protocol.command_client import Commands

    c = Commands(timeout_s=1.0, progress_timeout_s=5.0)
    h, (msg,) = c.send("takeoff", 22, (0, 0, 0, 0, 0, 0, 3.0), (1, 1), 0.0)
    assert (msg.command, msg.param7, msg.confirmation) == (22, 3.0, 0)
    ack = _vehicle_msg("command_ack", 22, R.MAV_RESULT_IN_PROGRESS, 50, 0, 255, 190)
    assert c.handle(ack, 0.5) == [] and not h.done
    assert c.poll(3.0) == ([], [])  # in progress: no resend within the progress timeout
    done = _vehicle_msg("command_ack", 22, R.MAV_RESULT_ACCEPTED, 100, 0, 255, 190)
    assert c.handle(done, 3.5) == [h] and h.accepted
    other = _vehicle_msg("command_ack", 22, R.MAV_RESULT_ACCEPTED, 0, 0, 200, 190)
    h2, _ = c.send("takeoff", 22, (), (1, 1), 4.0)
    assert c.handle(other, 4.1) == [] and not h2.done  # addressed to another GCS
    with pytest.raises(ValueError):
        c.send("bad", 22, (float("inf"),), (1, 1), 5.0)


def test_param_value_parsing():
    from gcs.protocol.param_client import ParamEntry, parse_value

    real = ParamEntry("PID_X_KP", 4.0, R.MAV_PARAM_TYPE_REAL32, 1)
    ints = ParamEntry("CTRL_TYPE", 0.0, R.MAV_PARAM_TYPE_INT8, 0)
    assert parse_value(real, " 4.5 ") == 4.5 and parse_value(ints, "1") == 1.0
    for entry, text, why in ((real, "abc", "not a number"), (real, "nan", "finite"),
                             (real, "", "not a number"), (ints, "0.5", "integer"),
                             (real, "1e39", "float32")):
        with pytest.raises(ValueError, match=why):
            parse_value(entry, text)
    assert ints.text() == "0" and real.text() == "4"


def test_controller_announcement_and_choice_parsing():
    from gcs.protocol.controller_select import announced_controller, parse_choice

    assert announced_controller("Controller: SE3") == "SE3"
    assert announced_controller("Controller:  IBSM ") == "IBSM"
    assert announced_controller("Controller:") is None
    assert announced_controller("PreArm: Controller: X") is None
    assert parse_choice("2") == 2 and parse_choice(" se3 ") == "se3"
    with pytest.raises(ValueError, match=">= 0"):
        parse_choice("-3")


def test_controller_select_when_the_echo_comes_before_the_announcement():
    from gcs.protocol.controller_select import ControllerSelect
    from gcs.protocol.param_client import ParamSetHandle

    sent: list[tuple[int, object]] = []

    def set_type(value, on_done):
        sent.append((value, on_done))
        return ParamSetHandle("CTRL_TYPE", float(value))

    select = ControllerSelect("ibsm", set_type, ctrl_type=0, label="PID")
    handle = select.start()
    assert [v for v, _ in sent] == [1]
    echo = ParamSetHandle("CTRL_TYPE", 1.0, on_done=sent[0][1])
    echo.finish(True, 1.0)
    select.poll(10.0)
    assert not handle.done  # accepted, the announcement not yet in
    select.on_announcement("IBSM")
    assert handle.accepted and (handle.ctrl_type, handle.label) == (1, "IBSM")
