"""Starting a mission with VehicleLink against a scripted vehicle: `fly_mission` (AUTO,
then arm) and `arm_and_start_mission` (GUIDED, arm, MISSION_START, as QGroundControl
starts an ArduCopter), each step once the one before is accepted, and their refusals."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.interchange import load_any_mission
from gcs.files.mission_plan import build_plan
from tests.support.gcs_fakes import MODES
from tests.support.gcs_link_rig import MISSIONS, Rig

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> Rig:
    r = Rig(tmp_path)
    r.run(0.2)
    return r


def test_fly_mission_enters_auto_then_arms(rig):
    """One step from disarmed to flying: DO_SET_MODE AUTO, and only once it is accepted,
    ARM (the vehicle starts the mission as it arms; no MISSION_START to lose)."""
    done = rig.link.fly_mission()
    rig.run(0.3)
    assert done.accepted
    assert rig.vehicle.custom_mode == MODES["AUTO"] and rig.vehicle.armed
    cmds = [m.command for m in rig.vehicle.commands]
    assert cmds.index(R.MAV_CMD_DO_SET_MODE) < cmds.index(R.MAV_CMD_COMPONENT_ARM_DISARM)
    assert R.MAV_CMD_MISSION_START not in cmds


def test_fly_mission_does_not_arm_when_auto_is_refused(tmp_path):
    r = Rig(tmp_path, refuse={R.MAV_CMD_DO_SET_MODE: R.MAV_RESULT_DENIED})
    r.run(0.2)
    done = r.link.fly_mission()
    r.run(0.3)
    assert done.done and not done.accepted
    assert not r.vehicle.armed
    assert R.MAV_CMD_COMPONENT_ARM_DISARM not in [m.command for m in r.vehicle.commands]


def _uploaded(r: Rig) -> None:
    r.link.upload(build_plan(load_any_mission(f"{MISSIONS}/square.yaml")))
    r.run(0.1)
    assert r.link.plan is not None and r.link.fresh_snapshot().mission_total == 7


def test_arm_and_start_mission_guided_then_arm_then_start(rig):
    """As QGroundControl starts an ArduCopter on the ground: GUIDED, arm, MISSION_START,
    each only once the one before is accepted; the vehicle then flies the mission."""
    _uploaded(rig)
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.run(1.1)  # and a heartbeat
    assert done.accepted and done.message == "start mission: accepted"
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]
    assert rig.vehicle.commands[before].param2 == MODES["GUIDED"]
    snap = rig.link.fresh_snapshot()
    assert snap.armed and snap.mode == "AUTO" and snap.landed_state == "IN_AIR"
    assert snap.mission_state == R.MISSION_STATE_ACTIVE and rig.vehicle.flying_mission


def test_arm_and_start_mission_in_guided_skips_the_mode_change(rig):
    _uploaded(rig)
    rig.link.set_mode("GUIDED")
    rig.run(1.1)  # a heartbeat in GUIDED
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.run(0.2)
    assert done.accepted
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]


def test_arm_and_start_mission_refused_with_the_vehicles_reason(tmp_path):
    """The PreArm text trails the ACK (as the autopilot's vehicle sends it): the refusal
    waits for it, says it in one line, and nothing more is sent."""
    r = Rig(tmp_path, prearm="vehicle is moving")
    r.run(0.2)
    _uploaded(r)
    before = len(r.vehicle.commands)
    done = r.link.arm_and_start_mission()
    r.run(0.3)
    assert done.done and not done.accepted and done.result == R.MAV_RESULT_DENIED
    why = "start mission: not started: arm refused (DENIED): PreArm: vehicle is moving"
    assert done.message == why and r.logs().count(why) == 1
    assert [m.command for m in r.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM]
    assert not r.vehicle.armed


def test_arm_and_start_mission_refusal_without_a_text_and_unanswered(tmp_path):
    r = Rig(tmp_path, refuse={R.MAV_CMD_MISSION_START: R.MAV_RESULT_FAILED})
    r.run(0.2)
    _uploaded(r)
    r.vehicle.emit = _drop_texts(r.vehicle.emit)
    done = r.link.arm_and_start_mission()
    r.run(0.2)
    assert not done.done  # waiting (REASON_WAIT_S) for the vehicle to say why
    r.run(0.5)
    assert done.message == ("start mission: not started: start mission refused (FAILED) "
                            "(the vehicle is armed: d disarms it)")
    r2 = Rig(tmp_path, silent={R.MAV_CMD_COMPONENT_ARM_DISARM})
    r2.run(0.2)
    _uploaded(r2)
    done = r2.link.arm_and_start_mission()
    r2.run(6.0)
    assert done.message == ("start mission: not started: arm: no answer from the vehicle "
                            "(10 tries)")
    assert R.MAV_CMD_MISSION_START not in [m.command for m in r2.vehicle.commands]


def _drop_texts(emit):
    def without_texts(msg):
        if msg.get_type() != "STATUSTEXT":
            emit(msg)
    return without_texts


def test_arm_and_start_mission_needs_a_vehicle_and_a_mission(tmp_path):
    r = Rig(tmp_path)
    with pytest.raises(ValueError, match=r"not connected to a vehicle \(no heartbeat yet\)"):
        r.link.arm_and_start_mission()
    r.run(0.2)
    before = len(r.vehicle.commands)
    with pytest.raises(ValueError, match="no mission on the vehicle"):
        r.link.arm_and_start_mission()
    r.run(0.2)
    assert r.vehicle.commands[before:] == [] and not r.vehicle.armed
