"""The mission commands of real plans: accepted on upload, decoded, written and read back.

Survey-style plans (QGroundControl, Mission Planner) carry CONDITION_YAW, ROI, spline
waypoints, loiter turns, jumps, DO_LAND_START and camera, gimbal, servo and relay
commands.  Flights of them are in ``test_mission_commands_flight.py``.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.mission_bridge import decode_plan
from autopilot.mavlink.mission_server import MissionServer
from autopilot.mission.codec import (
    decode_mav_items,
    home_item,
    mav_items_to_mission,
    mission_to_mav_items,
)
from autopilot.mission.file_error import MissionFileError
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.items.change_speed import ChangeSpeed
from autopilot.mission.items.command import PAYLOAD_COMMANDS, Command
from autopilot.mission.items.condition_yaw import ConditionYaw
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
from autopilot.mission.mav_frames import MissionCodecError
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Mission
from autopilot.mission.plan_file import read_plan, write_plan
from autopilot.mission.wire import check_item
from autopilot.mission.wpl_file import read_wpl, write_wpl
from autopilot.mission.yaml_dump import dump_mission
from autopilot.mission.yaml_file import parse_mission
from autopilot.mission.yaml_text import parse_yaml_text
from tests.support.mission_command_items import HOME, MIS, REL, at, cmd
from tests.support.mission_server_client import Gcs, ack

M = mavlink2


def survey_items() -> list[MavItem]:
    """A survey-style plan as a ground station uploads it (home at seq 0)."""
    nan = math.nan
    rows = [
        cmd(0, M.MAV_CMD_DO_CHANGE_SPEED, 1, 1.5, -1, 0),
        at(0, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 5, 0, 0, 0, nan),
        cmd(0, M.MAV_CMD_CONDITION_YAW, 90, 30, 0, 0),
        at(0, M.MAV_CMD_DO_SET_ROI_LOCATION, 10, 0, 0, 0),
        at(0, M.MAV_CMD_NAV_WAYPOINT, 5, 0, 5, 0, 0.5, 0, nan),
        cmd(0, M.MAV_CMD_DO_SET_ROI_NONE),
        cmd(0, M.MAV_CMD_DO_SET_CAM_TRIGG_DIST, 5, 0, 1, 0),
        at(0, M.MAV_CMD_NAV_SPLINE_WAYPOINT, 10, 0, 5),
        at(0, M.MAV_CMD_NAV_SPLINE_WAYPOINT, 10, 5, 5),
        cmd(0, M.MAV_CMD_DO_SET_SERVO, 9, 1900),
        cmd(0, M.MAV_CMD_IMAGE_START_CAPTURE, 0, 2, 0, 0, 0, 0, nan),
        cmd(0, M.MAV_CMD_IMAGE_STOP_CAPTURE, 0, nan, nan, nan, 0, 0, nan),
        cmd(0, M.MAV_CMD_DO_DIGICAM_CONFIGURE, 1, 1000, 4, 100),
        cmd(0, M.MAV_CMD_DO_DIGICAM_CONTROL, 0, 0, 0, 0, 1),
        cmd(0, M.MAV_CMD_DO_MOUNT_CONTROL, -45, 0, 0, 0, 0, 0, 2),
        cmd(0, M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, -90, 0, nan, nan, 0, 0, 0),
        cmd(0, M.MAV_CMD_DO_SET_RELAY, 0, 1),
        cmd(0, M.MAV_CMD_VIDEO_START_CAPTURE, 0, 1),
        cmd(0, M.MAV_CMD_VIDEO_STOP_CAPTURE, 0),
        cmd(0, M.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL, 2, 0, 0),
        at(0, M.MAV_CMD_NAV_LOITER_TURNS, 10, 5, 5, 2, 0, -3, 0),
        cmd(0, M.MAV_CMD_DO_JUMP, 8, 1),
        at(0, M.MAV_CMD_NAV_LOITER_UNLIM, 0, 5, 5, 0, 0, 0, nan),
        cmd(0, M.MAV_CMD_DO_LAND_START),
        at(0, M.MAV_CMD_NAV_WAYPOINT, 0, 0, 5),
        at(0, M.MAV_CMD_NAV_LAND, 0, 0, 0),
    ]
    return [home_item(HOME)] + [replace(r, seq=k + 1) for k, r in enumerate(rows)]


def same(u: object, v: object, tol_m: float) -> bool:
    """Equal, floats within ``tol_m`` (NaN equals NaN), tuples element by element."""
    if isinstance(u, float) and isinstance(v, float):
        return (math.isnan(u) and math.isnan(v)) or abs(u - v) <= tol_m
    if isinstance(u, tuple) and isinstance(v, tuple):
        return len(u) == len(v) and all(same(a, b, tol_m) for a, b in zip(u, v, strict=True))
    return u == v


def close_items(a: tuple, b: tuple, tol_m: float = 0.02) -> bool:
    """Same item kinds and values; positions within ``tol_m`` (degE7 steps are ~1 cm)."""
    return len(a) == len(b) and all(
        type(x) is type(y) and all(same(getattr(x, f.name), getattr(y, f.name), tol_m)
                                   for f in fields(x))
        for x, y in zip(a, b, strict=True))


# --------------------------------------------------------------------------- upload


def test_a_survey_plan_is_accepted_by_the_mission_server_and_decodes():
    server, gcs = MissionServer(), Gcs()
    items = survey_items()
    assert ack(gcs.upload(server, items)) == M.MAV_MISSION_ACCEPTED
    assert [i.command for i in server.items] == [i.command for i in items]
    plan, seqs = decode_plan(list(server.items), HOME, 1.0, 0.2)
    assert (seqs.first_seq, seqs.total) == (1, len(items) - 1)
    got = plan.mission.items
    kinds = [type(i).__name__ for i in got]
    assert kinds == ["Takeoff", "ConditionYaw", "SetRoi", "Waypoint", "RoiNone", "Command",
                     "SplineWaypoint", "SplineWaypoint"] + ["Command"] * 11 + [
        "LoiterTurns", "Jump", "LoiterUnlimited", "LandStart", "Waypoint", "Land"]
    assert plan.mission.speed_m_s == 1.5 and plan.placeholders == {0}
    assert got[1] == ConditionYaw(angle_deg=90.0, rate_deg_s=30.0, direction=0, relative=False)
    assert close_items(got[2:3], (SetRoi(10.0, 0.0, 0.0),))
    assert close_items(got[6:7], (SplineWaypoint(10.0, 0.0, 5.0),))
    assert got[8] == Command(183, (9.0, 1900.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert close_items(got[19:20], (LoiterTurns(10.0, 5.0, 5.0, turns=2.0, radius_m=3.0,
                                                clockwise=False),))
    # DO_JUMP to seq 8 (the first spline): plan step 7, navigator item 6.
    assert got[20] == Jump(target=6, repeat=1) and plan.step_of(6) == 7
    assert seqs.seq_of(plan.step_of(6)) == 8
    assert close_items(got[21:22], (LoiterUnlimited(0.0, 5.0, 5.0),))
    assert plan.land_start_index() == 22


@pytest.mark.parametrize("command", sorted(PAYLOAD_COMMANDS))
def test_every_payload_command_is_accepted_with_nan_for_unused_params(command):
    assert check_item(MIS, command, [math.nan] * 7) == M.MAV_MISSION_ACCEPTED
    out = mav_items_to_mission([cmd(0, command, 1, 2, 3, 4, 5, 6, 7)], HOME).items
    assert out == (Command(command, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)),)


@pytest.mark.parametrize(("frame", "command", "result"), [
    (MIS, 115, M.MAV_MISSION_ACCEPTED), (MIS, 177, M.MAV_MISSION_ACCEPTED),
    (MIS, 189, M.MAV_MISSION_ACCEPTED), (MIS, 197, M.MAV_MISSION_ACCEPTED),
    (MIS, 201, M.MAV_MISSION_ACCEPTED), (REL, 17, M.MAV_MISSION_ACCEPTED),
    (REL, 18, M.MAV_MISSION_ACCEPTED), (REL, 82, M.MAV_MISSION_ACCEPTED),
    (REL, 195, M.MAV_MISSION_ACCEPTED),
    (MIS, 18, M.MAV_MISSION_UNSUPPORTED_FRAME), (MIS, 82, M.MAV_MISSION_UNSUPPORTED_FRAME),
    (MIS, 195, M.MAV_MISSION_UNSUPPORTED_FRAME), (REL, 31, M.MAV_MISSION_UNSUPPORTED),
])
def test_wire_check_of_the_new_commands(frame, command, result):
    assert check_item(frame, command, [0.0] * 7) == result


def test_a_positional_command_outside_lat_lon_range_is_refused_on_upload():
    server, gcs = MissionServer(), Gcs()
    bad = MavItem(seq=1, frame=REL, command=82, x=95 * 10**7, y=0, z=5.0)
    assert ack(gcs.upload(server, [home_item(HOME), bad])) == M.MAV_MISSION_INVALID_PARAM5_X
    assert server.items == ()


# --------------------------------------------------------------------------- codec


MISSION = Mission("cmds", (
    Takeoff(5.0),
    ConditionYaw(angle_deg=45.0, rate_deg_s=20.0, direction=-1, relative=True),
    SetRoi(12.0, -3.0, 1.5),
    SplineWaypoint(4.0, 2.0, 5.0, hold_s=1.0),
    RoiNone(),
    LoiterTurns(4.0, 2.0, 5.0, turns=1.5, radius_m=2.5, clockwise=False),
    LoiterTurns(None, None, 6.0, turns=1.0),
    Command(206, (5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)),
    Jump(target=3, repeat=2),
    Command(183, (10.0, 1200.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    LoiterUnlimited(1.0, 1.0, 4.0),
    LandStart(),
    ChangeSpeed(2.0),
    Waypoint(0.0, 0.0, 5.0),
    Land(),
), speed_m_s=1.0, acceptance_radius_m=0.3, home=HOME)


@pytest.mark.parametrize("frame", ["global_relative", "global", "local"])
def test_codec_round_trip_of_the_new_items(frame):
    items = mission_to_mav_items(MISSION, HOME, frame, with_home_item=True)
    jump = items[10]
    assert jump.command == 177 and jump.param1 == 5.0 and jump.param2 == 2.0  # seq of item 4
    assert items[5].command == 82 and items[7].param3 == -2.5  # counter-clockwise
    back = decode_mav_items(items, HOME, name="cmds").mission
    assert close_items(back.items, MISSION.items)
    if frame == "local":
        assert back.items == MISSION.items


def test_jump_targets_follow_placeholders_and_home():
    items = [home_item(HOME), cmd(1, 178, 1, 2.0, -1), at(2, 22, 0, 0, 3),
             cmd(3, 178, 1, -1, -1), at(4, 16, 1, 0, 3), cmd(5, 177, 3, 1), cmd(6, 177, 0, 1)]
    got = decode_mav_items(items, HOME).mission.items
    # seq 3 is a "no change" placeholder: the jump goes to the next flown item (seq 4);
    # seq 0 (home) means the first item.
    assert got[2] == Jump(target=1, repeat=1) and got[3] == Jump(target=0, repeat=1)


@pytest.mark.parametrize(("item", "message"), [
    (cmd(3, 177, 9, 1), r"seq 3 \(DO_JUMP\): jump target seq 9 is not in the mission"),
    (cmd(3, 177, 3, 1), r"seq 3 \(DO_JUMP\): a jump to itself"),
    (cmd(3, 177, 1.5, 1), r"target seq param1 must be a whole number >= 0"),
    (cmd(3, 177, 1, -2), r"repeat count param2 must be a whole number >= -1"),
    (cmd(3, 115, 90, 10, 2, 0), r"direction param3 must be -1, 0 or 1"),
    (cmd(3, 115, 90, 10, 0, 0.5), r"relative param4 must be 0 or 1"),
    (cmd(3, 115, 90, -1, 0, 0), r"rate param2 must be >= 0"),
    (at(3, 18, 0, 0, 5, 0, 0, 3), r"seq 3 \(NAV_LOITER_TURNS\): turns param1 must be > 0"),
])
def test_bad_command_items_are_named(item, message):
    items = [home_item(HOME), at(1, 22, 0, 0, 3), at(2, 16, 1, 0, 3), item]
    with pytest.raises(MissionCodecError, match=message) as info:
        decode_mav_items(items, HOME)
    assert info.value.seq == 3


def test_roi_forms_as_arducopter_reads_them():
    zero = MavItem(seq=1, frame=REL, command=195, x=0, y=0, z=0.0)
    legacy_none = cmd(2, 201, 0)
    legacy_loc = at(3, 201, 4, 5, 2, 3)
    got = mav_items_to_mission([zero, legacy_none, legacy_loc], HOME, seq0_is_home=False)
    assert close_items(got.items, (RoiNone(), RoiNone(), SetRoi(4.0, 5.0, 2.0)))


def test_a_mission_with_a_jump_outside_it_does_not_encode():
    bad = Mission("j", (Takeoff(2.0), Jump(target=5, repeat=1)))
    with pytest.raises(MissionCodecError, match="jump to item 6"):
        mission_to_mav_items(bad, HOME)


# --------------------------------------------------------------------------- files


def test_yaml_round_trip_of_the_new_item_kinds():
    text = dump_mission(MISSION)
    for kind in ("loiter_turns", "spline_waypoint", "condition_yaw", "roi", "roi_none",
                 "jump", "land_start", "command", "loiter_unlimited"):
        assert f"- {kind}:" in text
    assert "jump: {item: 4, repeat: 2}" in text
    back = parse_mission(parse_yaml_text(text, "m.yaml"), "m.yaml")
    assert back == MISSION


def yaml_error(items: str) -> MissionFileError:
    text = f"name: t\nitems:\n  - takeoff: {{z: 3}}\n{items}"
    with pytest.raises(MissionFileError) as info:
        parse_mission(parse_yaml_text(text, "m.yaml"), "m.yaml")
    return info.value


@pytest.mark.parametrize(("items", "message", "item", "key"), [
    ("  - jump: {item: 7, repeat: 1}\n",
     "m.yaml: item 2 (jump): key 'item' must name an item of the mission (1..2), got 7",
     2, "item"),
    ("  - jump: {item: 2, repeat: 1}\n",
     "m.yaml: item 2 (jump): key 'item' names the jump itself, which would never end", 2, "item"),
    ("  - jump: {item: 1, repeat: -3}\n",
     "m.yaml: item 2 (jump): key 'repeat' must be a whole number >= -1, got -3", 2, "repeat"),
    ("  - command: {id: 16}\n",
     "m.yaml: item 2 (command): key 'id': command 16 is not a payload command", 2, "id"),
    ("  - condition_yaw: {angle_deg: 10, direction: 2}\n",
     "m.yaml: item 2 (condition_yaw): key 'direction' must be -1 (counter-clockwise), "
     "0 (shortest) or 1 (clockwise), got 2", 2, "direction"),
    ("  - loiter_turns: {x: 1, z: 3, turns: 1}\n",
     "m.yaml: item 2 (loiter_turns): key 'y' is missing", 2, "y"),
    ("  - loiter_turns: {z: 3, turns: 0}\n",
     "m.yaml: item 2 (loiter_turns): key 'turns' must be > 0, got 0", 2, "turns"),
    ("  - spline_waypoint: {x: 1, y: 1, z: 3, yaw_deg: 4}\n",
     "m.yaml: item 2 (spline_waypoint): key 'yaw_deg' is not allowed", 2, "yaw_deg"),
])
def test_yaml_errors_name_the_file_item_and_key(items, message, item, key):
    e = yaml_error(items)
    assert str(e).startswith(message), str(e)
    assert (e.source, e.item, e.key) == ("m.yaml", item, key)


@pytest.mark.parametrize(("write", "read", "suffix"), [
    (write_plan, read_plan, ".plan"), (write_wpl, read_wpl, ".waypoints")])
def test_plan_and_wpl_files_carry_the_new_items(tmp_path, write, read, suffix):
    items = mission_to_mav_items(MISSION, HOME, with_home_item=True)
    path = tmp_path / f"cmds{suffix}"
    write(path, items, HOME)
    back, home = read(path)
    assert [(i.command, i.frame, i.param1, i.param2, i.param3, i.param4, i.x, i.y)
            for i in back] == [(i.command, i.frame, i.param1, i.param2, i.param3, i.param4,
                                i.x, i.y) for i in items]
    assert [i.z for i in back] == pytest.approx([i.z for i in items], abs=1e-6)
    mission = load_any_mission(path)
    assert close_items(mission.items, MISSION.items)


@pytest.mark.parametrize(("write", "suffix"), [(write_plan, ".plan"), (write_wpl, ".waypoints")])
def test_jump_targets_survive_files_written_from_items_without_home(tmp_path, write, suffix):
    # MAVSDK-style items start at seq 0; the file numbers from 1 after home, so the
    # writer must move DO_JUMP's target with the items it renumbers.
    items = mission_to_mav_items(MISSION, HOME, with_home_item=False)
    assert items[0].seq == 0 and any(i.command == 177 for i in items)
    path = tmp_path / f"nohome{suffix}"
    write(path, items, HOME)
    assert close_items(load_any_mission(path).items, MISSION.items)


def test_the_survey_plan_survives_a_plan_file_round_trip(tmp_path):
    items = survey_items()
    write_plan(tmp_path / "s.plan", items, HOME)
    back, _ = read_plan(tmp_path / "s.plan")
    before = mav_items_to_mission(items, HOME).items
    after = mav_items_to_mission(back, HOME).items
    assert close_items(after, before, tol_m=0.0)
