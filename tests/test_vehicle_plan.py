"""Plans: the vehicle fed decoded plans, and the protocol layer's seq <-> step mapping."""

from __future__ import annotations

from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.flight import Flight
from autopilot.flight.navigator import Navigator
from autopilot.mavlink.mission_bridge import MissionBridge, SeqMap, decode_plan
from autopilot.mission.codec import home_item
from autopilot.mission.items.change_speed import CMD_DO_CHANGE_SPEED
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import CMD_NAV_WAYPOINT, Waypoint
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from autopilot.mission.yaml_file import load_mission
from autopilot.vehicle.mission import MissionState, Plan
from autopilot.vehicle.modes import Mode
from autopilot.vehicle.settings import VehicleSettings
from autopilot.vehicle.vehicle import Vehicle
from tests.support.vehicle_protocol_gcs import Gcs, of, square_items

HOME = Home()
MISSIONS = __import__("pathlib").Path(__file__).resolve().parent.parent / "missions"
SHORT = Mission("short", (Takeoff(alt_m=2.0), Waypoint(north_m=2.0, east_m=0.0, alt_m=2.0),
                          Waypoint(north_m=2.0, east_m=2.0, alt_m=2.0), Land()))


def fly(v: Vehicle, until_s: float = 120.0) -> tuple[list[int], list[int]]:
    """Arm in AUTO and fly until disarmed: (steps reported reached, current steps seen)."""
    assert v.set_mode(Mode.AUTO, v.t_s).ok and v.arm(v.t_s).ok
    reached, currents = [], []
    while v.armed and v.t_s < until_s:
        v.step(v.t_s + 0.5)
        currents.append(v.current_step)
        reached += [e.step for e in v.take_events() if e.kind == "reached"]
    return reached, currents


# --------------------------------------------------------------------------- the vehicle


def test_a_plan_from_a_mission_file_flies_without_any_mavlink():
    v = Vehicle(Flight(), HOME)
    mission = load_mission(MISSIONS / "square.yaml")
    assert v.load_plan(Plan(mission), 0.0).ok
    assert v.mission_state == MissionState.NOT_STARTED and v.current_step == 0
    reached, currents = fly(v)
    assert reached == list(range(len(mission.items)))
    assert currents == sorted(currents) and v.mission_state == MissionState.COMPLETE
    assert not v.armed


def test_placeholder_steps_are_reported_when_the_mission_passes_them():
    v = Vehicle(Flight(), HOME)
    plan = Plan(SHORT, placeholders=frozenset({0, 3}))  # 0 T 1 W 2 W 3 4 L 5
    assert plan.length == 6 and plan.flown_steps() == (1, 2, 4, 5)
    assert [plan.index_of(s) for s in range(7)] == [0, 0, 1, 2, 2, 3, 4]
    v.load_plan(plan, 0.0)
    reached, _ = fly(v)
    assert reached == [0, 1, 2, 3, 4, 5]


def test_set_mission_current_takes_steps_and_refuses_others():
    v = Vehicle(Flight(), HOME)
    v.load_plan(Plan(SHORT, placeholders=frozenset({3})), 0.0)
    assert v.set_mission_current(3, 0.0).ok  # a placeholder: the next flown item
    assert v.current_step == 3 and v.mission_index == 3
    refused = v.set_mission_current(5, 0.0)
    assert not refused.ok and "no step 5 (steps 0..4)" in refused.text


def test_plans_without_speed_or_radius_take_the_settings_at_their_start():
    v = Vehicle(Flight(), HOME, VehicleSettings(cruise_speed_m_s=1.0))
    v.load_plan(Plan(SHORT, default_speed=True, default_radius=True), 0.0)
    v.apply_settings(VehicleSettings(cruise_speed_m_s=2.5, acceptance_radius_m=0.4))
    assert v.set_mode(Mode.AUTO, 0.0).ok and v.arm(0.0).ok
    assert isinstance(v.source, Navigator)
    assert (v.source.mission.speed_m_s, v.source.mission.acceptance_radius_m) == (2.5, 0.4)
    own = Vehicle(Flight(), HOME, VehicleSettings(cruise_speed_m_s=2.5))
    own.load_plan(Plan(replace(SHORT, speed_m_s=0.7)), 0.0)
    own.set_mode(Mode.AUTO, 0.0)
    own.arm(0.0)
    assert own.source.mission.speed_m_s == 0.7


def test_a_plan_rejects_placeholders_outside_its_steps():
    with pytest.raises(ValueError, match=r"placeholder steps \[6\] outside 0\.\.5"):
        Plan(SHORT, placeholders=frozenset({0, 6}))


def test_no_plan_with_an_error_is_refused_and_auto_says_why():
    v = Vehicle(Flight(), HOME)
    result = v.load_plan(None, 0.0, error="seq 3 (NAV_LAND): broken")
    assert not result.ok and result.text == "Mission not flyable: seq 3 (NAV_LAND): broken"
    refused = v.set_mode(Mode.AUTO, 0.0)
    assert not refused.ok and refused.text.endswith("seq 3 (NAV_LAND): broken")
    assert v.load_plan(None, 0.0).ok and v.mission_state == MissionState.NO_MISSION


# --------------------------------------------------------------------------- the protocol


def test_decode_plan_numbers_home_speed_and_no_change_items():
    items = [home_item(HOME)] + [replace(it, seq=it.seq + 1) for it in square_items()]
    nochange = MavItem(seq=0, frame=2, command=CMD_DO_CHANGE_SPEED, param1=1.0, param2=-1.0)
    items.insert(4, nochange)
    items = [replace(it, seq=k) for k, it in enumerate(items)]
    plan, seqs = decode_plan(items, HOME, 9.0, 9.0)
    # seq 0 home, 1 speed, 2 takeoff, 3 wp, 4 "no change", 5..7 wp, 8 land
    assert seqs == SeqMap(first_seq=1, count=9) and seqs.total == 8
    assert plan.placeholders == {0, 3} and plan.length == 8
    assert [seqs.seq_of(s) for s in plan.flown_steps()] == [2, 3, 5, 6, 7, 8]
    assert plan.mission.speed_m_s == 1.0 and not plan.default_speed  # the leading speed
    assert plan.mission.acceptance_radius_m == 0.2 and not plan.default_radius  # param2
    assert seqs.step_of(0) == 0 and seqs.valid(0) and not seqs.valid(9)


def test_decode_plan_marks_what_the_items_leave_to_the_settings():
    items = [replace(it, seq=k, param2=0.0 if it.command == CMD_NAV_WAYPOINT else it.param2)
             for k, it in enumerate(square_items()[1:])]  # no speed item, no radius
    plan, seqs = decode_plan(items, HOME, 2.0, 0.5)
    assert seqs == SeqMap(0, len(items)) and plan.placeholders == frozenset()
    assert plan.default_speed and plan.default_radius
    assert (plan.mission.speed_m_s, plan.mission.acceptance_radius_m) == (2.0, 0.5)


def test_decode_plan_names_the_item_it_cannot_fly():
    bad = [MavItem(seq=0, frame=3, command=22, z=-5.0)]
    with pytest.raises(MissionCodecError, match="seq 0"):
        decode_plan(bad, HOME, 1.0, 0.2)


def test_a_plan_given_directly_is_numbered_from_seq_zero():
    v = Vehicle(Flight(), HOME)
    bridge = MissionBridge(v)
    assert bridge.seqs is None and bridge.current_seq == 0 and bridge.total == 65535
    v.load_plan(Plan(SHORT), 0.0)
    assert bridge.seqs == SeqMap(0, 4) and bridge.total == 4


def test_replacing_a_flying_mission_resumes_at_the_same_seq():
    v = Vehicle(Flight(), HOME)
    bridge = MissionBridge(v)
    items = square_items()  # no home: seq 0 speed, 1 takeoff, 2..5 waypoints, 6 land
    bridge.load(items, 0.0)
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    while bridge.current_seq < 3:
        v.step(v.t_s + 0.1)
    assert bridge.current_seq == 3
    with_home = [home_item(HOME)] + [replace(it, seq=it.seq + 1) for it in items]
    assert bridge.load(with_home, v.t_s).ok  # seq 3 is now the first waypoint again
    assert bridge.current_seq == 3 and v.mission_state == MissionState.ACTIVE
    wp = v.source.mission.items[v.mission_index]  # seq 3 now: (5, 0, 5), not (5, 5, 5)
    assert isinstance(wp, Waypoint)
    assert (wp.north_m, wp.east_m, wp.alt_m) == pytest.approx((5.0, 0.0, 5.0), abs=0.01)


def test_progress_before_a_new_upload_keeps_the_old_numbering():
    g = Gcs()
    first = [home_item(HOME)] + [replace(it, seq=it.seq + 1) for it in square_items()]
    assert g.upload(first) == mavlink2.MAV_MISSION_ACCEPTED
    g.cmd(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.cmd(mavlink2.MAV_CMD_MISSION_START, 0, 0)
    g.heard.clear()
    # The second upload's last item arrives 15 s later: the vehicle flies those 15 s of
    # the first mission (home at seq 0) while handling it, then takes the new one.
    second = square_items()
    replies = g.send("mission_count", 1, 1, len(second), 0)
    for it in second[:-1]:
        replies = g.send("mission_item_int", 1, 1, it.seq, it.frame, it.command, 0, 1,
                         it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, 0)
    g.now += 15.0
    last = second[-1]
    replies = g.send("mission_item_int", 1, 1, last.seq, last.frame, last.command, 0, 1,
                     last.param1, last.param2, last.param3, last.param4, last.x, last.y,
                     last.z, 0)
    assert of(replies, "MISSION_ACK")[0].type == mavlink2.MAV_MISSION_ACCEPTED
    reached = [m.seq for m in of(replies, "MISSION_ITEM_REACHED")]
    assert reached[:3] == [1, 2, 3]  # the first mission's seqs: speed, takeoff, waypoint
    assert g.proto.mission.seqs == SeqMap(0, len(second))
