"""The mission commands flown: offline flights measured from their tracks, and the vehicle
over MAVLink on fake time (MISSION_CURRENT after a jump, servo outputs, AUTO_RTL).

The oracles are computed from the logged track, not from the reference: distances and
swept angles about a circle's centre, the closest approach and the speed there for
spline points, the bearing to the ROI, the heading reached, passes counted.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.closed_loop import LOG_EULER, LOG_POS, LOG_VEL
from autopilot.flight.flight import Flight
from autopilot.flight.fly import FlightRecord, fly_mission
from autopilot.flight.navigator import Navigator
from autopilot.mission.codec import home_item
from autopilot.mission.items.command import Command
from autopilot.mission.items.condition_yaw import ConditionYaw
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.land import Land
from autopilot.mission.items.land_start import LandStart
from autopilot.mission.items.loiter_turns import LoiterTurns
from autopilot.mission.items.loiter_unlimited import LoiterUnlimited
from autopilot.mission.items.roi import SetRoi
from autopilot.mission.items.roi_none import RoiNone
from autopilot.mission.items.spline_waypoint import SplineWaypoint
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.vehicle.mission import MissionState, Plan
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import VehicleSettings
from autopilot.vehicle.vehicle import Vehicle
from tests.support.mission_command_items import at, cmd
from tests.support.vehicle_protocol_gcs import Gcs, ack_result, of

M = mavlink2
HOME = Home()


def window(rec: FlightRecord, index: int) -> np.ndarray:
    """Mask of the samples flown while item ``index`` was active (first time)."""
    t0 = next(e.t_s for e in rec.events if e.kind == "started" and e.index == index)
    t1 = next(e.t_s for e in rec.events if e.kind == "reached" and e.index == index)
    return (rec.t_s > t0) & (rec.t_s <= t1)


def wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


# --------------------------------------------------------------------------- offline


@pytest.mark.parametrize(("turns", "radius", "clockwise"), [(2.0, 2.0, False), (1.5, 3.0, True)])
def test_loiter_turns_flies_the_circles(turns, radius, clockwise):
    centre = (radius, 0.0)  # the takeoff point is on the circle (its south edge)
    m = Mission("circle", (Takeoff(3.0), LoiterTurns(*centre, 3.0, turns=turns, radius_m=radius,
                                                     clockwise=clockwise), Land()))
    rec = fly_mission(m, Flight(), max_time_s=200.0)
    assert rec.completed, rec.reason
    w = window(rec, 1)
    pos = rec.log[w, LOG_POS:LOG_POS + 3]
    dn, de = pos[:, 0] - centre[0], pos[:, 1] - centre[1]
    dist = np.hypot(dn, de)
    assert np.max(np.abs(dist - radius)) < 0.15
    assert np.max(np.abs(-pos[:, 2] - 3.0)) < 0.1
    swept = np.unwrap(np.arctan2(de, dn))
    total = swept[-1] - swept[0]
    assert total == pytest.approx((1 if clockwise else -1) * 2 * math.pi * turns, abs=0.15)
    # Nose to the centre while circling (ArduCopter's circle): the heading is the bearing.
    yaw = rec.log[w, LOG_EULER + 2]
    settled = slice(len(yaw) // 10, None)
    assert np.max(np.abs(wrap(yaw - np.arctan2(-de, -dn))[settled])) < 0.1


def test_spline_waypoints_are_passed_without_a_corner():
    pts = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]
    m = Mission("spline", (Takeoff(3.0), *(SplineWaypoint(n, e, 3.0) for n, e in pts), Land()))
    rec = fly_mission(m, Flight(), max_time_s=200.0)
    assert rec.completed, rec.reason
    assert [e.index for e in rec.events if e.kind == "reached"] == [0, 1, 2, 3, 4]
    pos, vel = rec.log[:, LOG_POS:LOG_POS + 2], rec.log[:, LOG_VEL:LOG_VEL + 2]
    speeds = []
    for p in pts:
        d = np.hypot(pos[:, 0] - p[0], pos[:, 1] - p[1])
        k = int(np.argmin(d))
        assert d[k] < 0.3, p
        speeds.append(float(np.hypot(*vel[k])))
    # Flown through: moving at about the cruise speed at the two inner points (a waypoint
    # leg stops there), and at rest at the last.
    assert min(speeds[:2]) > 0.7 and speeds[2] < 0.1
    # No corner: the track's heading turns smoothly while moving.
    span = window(rec, 1) | window(rec, 2)
    moving = span & (np.hypot(vel[:, 0], vel[:, 1]) > 0.5)
    heading = np.unwrap(np.arctan2(vel[moving, 1], vel[moving, 0]))
    dt = np.diff(rec.t_s[moving])
    rate = np.abs(np.diff(heading)) / dt
    assert np.all(dt < 0.011)  # one moving stretch, no stop at (4, 4)
    assert np.max(rate) < math.radians(90.0)
    assert np.all(np.diff(heading) > -0.01)  # one way round, from north towards south-east
    assert math.pi / 2 < heading[-1] - heading[0] < math.pi


@pytest.mark.parametrize("plant", ["paper", "full"])
def test_roi_points_the_nose_at_the_location_while_set(plant):
    roi = (0.0, 8.0)
    m = Mission("roi", (Takeoff(3.0), SetRoi(*roi), Waypoint(6.0, 0.0, 3.0),
                        Waypoint(6.0, 4.0, 3.0), RoiNone(), Waypoint(2.0, 4.0, 3.0), Land()))
    rec = fly_mission(m, Flight(plant=plant), max_time_s=200.0)
    assert rec.completed, rec.reason
    pos, yaw = rec.log[:, LOG_POS:LOG_POS + 2], rec.log[:, LOG_EULER + 2]
    bearing = np.arctan2(roi[1] - pos[:, 1], roi[0] - pos[:, 0])
    w = window(rec, 2) | window(rec, 3)
    t_set = rec.t_s[w][0]
    settled = w & (rec.t_s > t_set + 4.0)  # 90 deg blended in at 30 deg/s, then tracked
    assert np.max(np.abs(wrap(yaw - bearing)[settled])) < 0.08
    # After ROI_NONE the heading is held (the last bearing), not turned to the ROI.
    after = window(rec, 5)
    assert np.ptp(yaw[after]) < 0.05
    assert np.max(np.abs(wrap(yaw - bearing)[after][-50:])) > 0.3


@pytest.mark.parametrize("plant", ["paper", "full"])
def test_condition_yaw_reaches_the_heading_in_the_asked_direction(plant):
    m = Mission("yaw", (Takeoff(3.0), ConditionYaw(90.0, rate_deg_s=30.0), Delay(2.0),
                        ConditionYaw(45.0, relative=True, direction=-1), Delay(2.0),
                        ConditionYaw(0.0, rate_deg_s=60.0, direction=1), Delay(2.0), Land()))
    rec = fly_mission(m, Flight(plant=plant), max_time_s=200.0)
    assert rec.completed, rec.reason
    yaw = rec.log[:, LOG_EULER + 2]

    def heading_after(index: int) -> float:
        return float(yaw[window(rec, index)][-1])  # at the end of the following delay

    assert math.degrees(heading_after(2)) == pytest.approx(90.0, abs=3.0)
    assert math.degrees(heading_after(4)) == pytest.approx(45.0, abs=3.0)
    assert math.degrees(wrap(np.array(heading_after(6)))) == pytest.approx(0.0, abs=3.0)
    # 45 -> 0 clockwise is a turn of +315 deg, taking about 315/60 s, not -45 deg.
    turn = np.unwrap(yaw[window(rec, 5)])
    assert math.degrees(turn[-1] - turn[0]) == pytest.approx(315.0, abs=5.0)
    # Turning on the spot.
    pos = rec.log[window(rec, 1) | window(rec, 3), LOG_POS:LOG_POS + 2]
    assert np.max(np.hypot(pos[:, 0], pos[:, 1])) < 0.1


def passes(rec: FlightRecord, point: tuple[float, float], near: float = 0.2,
           far: float = 0.6) -> int:
    """How many times the track came within ``near`` of ``point`` (leaving beyond ``far``)."""
    d = np.hypot(rec.log[:, 0] - point[0], rec.log[:, 1] - point[1])
    count, inside = 0, False
    for x in d:
        if not inside and x < near:
            count, inside = count + 1, True
        elif inside and x > far:
            inside = False
    return count


@pytest.mark.parametrize("repeat", [0, 2])
def test_do_jump_repeats_the_target_items(repeat):
    m = Mission("jump", (Takeoff(2.0), Waypoint(2.0, 0.0, 2.0), Waypoint(0.0, 0.0, 2.0),
                         Jump(target=1, repeat=repeat), Waypoint(0.0, 2.0, 2.0), Land()))
    rec = fly_mission(m, Flight(), max_time_s=200.0)
    assert rec.completed, rec.reason
    assert passes(rec, (2.0, 0.0)) == 1 + repeat
    assert passes(rec, (0.0, 2.0)) == 1
    reached = [e.index for e in rec.events if e.kind == "reached"]
    assert reached == [0] + [1, 2, 3] * (1 + repeat) + [4, 5]
    assert [e.index for e in rec.events if e.kind == "jumped"] == [1] * repeat


def test_a_jump_for_ever_keeps_flying_and_a_motionless_loop_ends():
    m = Mission("loop", (Takeoff(2.0), Waypoint(2.0, 0.0, 2.0), Waypoint(0.0, 0.0, 2.0),
                         Jump(target=1, repeat=-1), Land()))
    rec = fly_mission(m, Flight(), max_time_s=60.0)
    assert rec.reason == "time limit" and passes(rec, (2.0, 0.0)) >= 4
    nav = Navigator(Mission("spin", (Command(206, (5.0,) + (0.0,) * 6), Jump(0, -1))))
    events = nav.start(0.0, np.zeros(3), 0.0)
    assert nav.done and events[-1].kind == "done"


# --------------------------------------------------------------------------- vehicle


def test_loiter_unlimited_holds_until_set_current():
    v = Vehicle(Flight(), HOME)
    m = Mission("hold", (Takeoff(2.0), LoiterUnlimited(1.0, 1.0, 2.0), Waypoint(0.0, 0.0, 2.0),
                         Land()))
    assert v.load_plan(Plan(m), 0.0).ok
    assert v.set_mode(Mode.AUTO, 0.0).ok and v.arm(0.0).ok
    v.step(60.0)
    reached = [e.step for e in v.take_events() if e.kind == "reached"]
    assert reached == [0] and v.current_step == 1 and v.mission_state == MissionState.ACTIVE
    assert np.hypot(v.flight.pos_ned[0] - 1.0, v.flight.pos_ned[1] - 1.0) < 0.1
    assert v.set_mission_current(2, v.t_s).ok
    while v.armed and v.t_s < 120.0:
        v.step(v.t_s + 1.0)
    assert [e.step for e in v.take_events() if e.kind == "reached"] == [2, 3]
    assert np.hypot(*v.flight.pos_ned[:2]) < 0.2 and not v.armed


def fly_protocol(g: Gcs, until_s: float, stop=None) -> list:
    """Arm in AUTO and run in 0.5 s slices until disarmed, ``stop(out)`` or ``until_s``."""
    g.cmd(M.MAV_CMD_DO_SET_MODE, 1, Mode.AUTO)
    g.cmd(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    out: list = []
    while g.now < until_s:
        out += g.run(0.5)
        if not g.vehicle.armed or (stop is not None and stop(out)):
            break
    return out


def test_do_jump_sends_mission_current_back_and_reaches_items_again():
    items = [home_item(HOME), at(1, 22, 0, 0, 2), at(2, 16, 2, 0, 2), at(3, 16, 0, 0, 2),
             cmd(4, 177, 2, 1), at(5, 21, 0, 0, 0)]
    g = Gcs()
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    out = fly_protocol(g, 120.0)
    assert not g.vehicle.armed
    seqs = [m.seq for m in of(out, "MISSION_CURRENT")]
    changes = [s for k, s in enumerate(seqs) if k == 0 or s != seqs[k - 1]]
    assert changes == [1, 2, 3, 2, 3, 5]
    reached = [m.seq for m in of(out, "MISSION_ITEM_REACHED")]
    assert reached == [1, 2, 3, 4, 2, 3, 4, 5]


def test_do_set_servo_shows_in_servo_output_raw():
    items = [home_item(HOME), at(1, 22, 0, 0, 2), cmd(2, 183, 9, 1900), cmd(3, 183, 6, 1100),
             cmd(4, 183, 1, 2000), at(5, 16, 0, 0, 2, 3.0), at(6, 21, 0, 0, 0)]
    g = Gcs()
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    before = of(g.run(0.5), "SERVO_OUTPUT_RAW")[-1]
    assert (before.servo9_raw, before.servo6_raw) == (0, 0)
    out = fly_protocol(g, 60.0, stop=lambda o: 5 in [m.seq for m in of(o, "MISSION_CURRENT")])
    servo = of(out + g.run(1.0), "SERVO_OUTPUT_RAW")[-1]
    assert (servo.servo9_raw, servo.servo6_raw) == (1900, 1100)
    # Channel 1 drives a motor (ArduPilot refuses DO_SET_SERVO there): not taken.
    assert g.vehicle.servo_pwm == {9: 1900, 6: 1100}
    assert 1000 < servo.servo1_raw < 2000  # the hovering motor's PWM
    reached = [m.seq for m in of(out, "MISSION_ITEM_REACHED")]
    assert reached[:4] == [1, 2, 3, 4]


def test_do_land_start_flies_the_landing_sequence_as_auto_rtl():
    """MAV_CMD_DO_LAND_START enters AUTO_RTL (27), as ArduCopter; RTL stays RTL even with
    a landing sequence in the plan (tested below)."""
    items = [home_item(HOME), at(1, 22, 0, 0, 2), at(2, 16, 4, 0, 2), at(3, 16, 4, 4, 2),
             cmd(4, 189), at(5, 16, 0, 4, 2), MavItem(seq=6, frame=6, command=21)]  # land here
    g = Gcs()
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    fly_protocol(g, 60.0, stop=lambda o: 2 in [m.seq for m in of(o, "MISSION_CURRENT")])
    g.run(1.0)
    out = g.cmd(M.MAV_CMD_DO_LAND_START)
    assert ack_result(out, M.MAV_CMD_DO_LAND_START) == M.MAV_RESULT_ACCEPTED
    out += g.run(0.5)
    assert of(out, "HEARTBEAT")[-1].custom_mode == Mode.AUTO_RTL == 27
    while g.vehicle.armed and g.now < 120.0:
        out += g.run(0.5)
    seqs = [m.seq for m in of(out, "MISSION_CURRENT")]
    assert set(seqs) <= {5, 6} and seqs[-1] == 6
    flying = [m for m in of(out, "MISSION_CURRENT") if m.mission_state == M.MISSION_STATE_ACTIVE]
    assert flying and {m.mission_mode for m in flying} == {1}  # 1: in mission mode
    assert [m.seq for m in of(out, "MISSION_ITEM_REACHED")] == [4, 5, 6]
    # It landed where the sequence lands (at 0, 4 m), not at home.
    pos = g.vehicle.flight.pos_ned
    assert math.hypot(pos[0] - 0.0, pos[1] - 4.0) < 0.3 and not g.vehicle.armed


def test_auto_rtl_is_refused_without_a_landing_sequence_and_rtl_stays_rtl():
    m = Mission("plain", (Takeoff(2.0), Waypoint(2.0, 0.0, 2.0), Land()))
    v = Vehicle(Flight(), HOME)
    v.load_plan(Plan(m), 0.0)
    assert not v.set_mode(Mode.AUTO_RTL, 0.0).ok  # on the ground, and no DO_LAND_START
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    v.step(3.0)
    refused = v.set_mode(Mode.AUTO_RTL, v.t_s)
    assert not refused.ok and "no DO_LAND_START" in refused.text
    assert v.set_mode(Mode.RTL, v.t_s).ok and v.mode == Mode.RTL
    with_start = Mission("ls", (Takeoff(2.0), Waypoint(2.0, 0.0, 2.0), LandStart(), Land()))
    v2 = Vehicle(Flight(), HOME)
    v2.load_plan(Plan(with_start), 0.0)
    assert v2.set_mode(Mode.RTL, 0.0).ok and v2.mode == Mode.RTL  # on the ground: plain RTL
    v2.set_mode(Mode.AUTO, 0.0)
    v2.arm(0.0)
    v2.step(3.0)
    assert v2.flying and v2.set_mode(Mode.RTL, v2.t_s).ok
    assert v2.mode == Mode.RTL                   # a landing sequence does not change RTL


def test_a_gcs_failsafe_asking_for_auto_rtl_flies_the_sequence_or_else_rtl():
    """FS_GCS_ENABLE 6, "Auto DO_LAND_START or RTL" (ArduCopter's value)."""
    for mission, expected in ((Mission("ls", (Takeoff(2.0), LandStart(), Land())),
                               Mode.AUTO_RTL),
                              (Mission("plain", (Takeoff(2.0), Land())), Mode.RTL)):
        v = Vehicle(Flight(), HOME, VehicleSettings(fs_gcs_enable=6))
        v.load_plan(Plan(mission), 0.0)
        assert v.set_mode(Mode.GUIDED, 0.0).ok and v.arm(0.0).ok
        assert v.takeoff(2.0, 0.0).ok
        v.gcs_heartbeat(0.0)
        v.step(4.0)
        assert v.mode == Mode.GUIDED
        v.step(4.0 + 6.0)                        # no GCS heartbeat for FS_GCS_TIMEOUT (5 s)
        assert v.mode == expected, mission.name


def test_the_survey_commands_example_flies_offline_and_repeats_its_pass():
    from pathlib import Path

    from autopilot.mission.yaml_file import load_mission

    path = Path(__file__).resolve().parent.parent / "missions" / "survey_commands.yaml"
    mission = load_mission(path)
    rec = fly_mission(mission, Flight())
    assert rec.completed, rec.reason
    assert rec.metrics()["max_error_m"] < 0.3
    reached = [e.index for e in rec.events if e.kind == "reached"]
    assert reached.count(6) == 2 and reached.count(12) == 2  # the jump's pass, twice
    assert passes(rec, (10.0, 5.0)) == 2
    assert np.hypot(rec.log[-1, 0] - 0.0, rec.log[-1, 1] - 5.0) < 0.3  # landed at (0, 5)


def test_do_set_servo_as_a_command_sets_an_output_and_refuses_motor_outputs():
    g = Gcs()
    (ok,) = of(g.cmd(M.MAV_CMD_DO_SET_SERVO, 10, 1234), "COMMAND_ACK")
    assert ok.result == M.MAV_RESULT_ACCEPTED
    assert of(g.run(0.5), "SERVO_OUTPUT_RAW")[-1].servo10_raw == 1234
    for channel, pwm in ((7, 1500), (2, 1500), (10, 5000), (17, 1500)):
        (ack,) = of(g.cmd(M.MAV_CMD_DO_SET_SERVO, channel, pwm), "COMMAND_ACK")
        assert ack.result == M.MAV_RESULT_DENIED, (channel, pwm)
    assert g.vehicle.servo_pwm == {10: 1234}
    texts = [m.text for m in of(g.heard, "STATUSTEXT")]
    assert "Set servo refused: output 7 is a motor/tail servo" in texts
