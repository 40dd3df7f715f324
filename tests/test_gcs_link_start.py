"""Starting a mission with VehicleLink against the real vehicle in-process (tests.support.
gcs_link_rig.VehicleRig, ideal sensing, fake time): `fly_mission` (AUTO, then arm) and
`arm_and_start_mission` (GUIDED, arm, MISSION_START, as QGroundControl starts an
ArduCopter), each step once the one before is accepted, and their refusals."""

from __future__ import annotations

from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mission.areas import FenceCircle, Geofence
from autopilot.mission.interchange import load_any_mission
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import Mode
from gcs.link.vehicle_commands import REASON_WAIT_S
from tests.support.gcs_link_rig import MISSIONS, LinkRig, Rig, VehicleRig

R = mavlink2


@pytest.fixture
def rig(tmp_path) -> VehicleRig:
    r = VehicleRig(tmp_path)
    r.connect()
    return r


def _square():
    return load_any_mission(f"{MISSIONS}/square.yaml")


def _uploaded(r: LinkRig, mission=None) -> None:
    """The square (or ``mission``, with its fence) uploaded."""
    h = r.link.upload_mission(mission or _square())
    r.until(lambda: h.done)
    assert h.ok and r.link.plan is not None
    r.until(lambda: r.link.fresh_snapshot().mission_total == 7)  # the vehicle says so


def test_fly_mission_enters_auto_then_arms(rig):
    """One step from disarmed to flying: DO_SET_MODE AUTO, and only once it is accepted,
    ARM (the vehicle starts the mission as it arms; no MISSION_START to lose)."""
    _uploaded(rig)
    done = rig.link.fly_mission()
    rig.until(lambda: done.done)
    assert done.accepted
    assert rig.ap.mode == Mode.AUTO and rig.ap.armed
    assert rig.ap.mission_state == MissionState.ACTIVE
    cmds = [m.command for m in rig.vehicle.commands]
    assert cmds.index(R.MAV_CMD_DO_SET_MODE) < cmds.index(R.MAV_CMD_COMPONENT_ARM_DISARM)
    assert R.MAV_CMD_MISSION_START not in cmds


def test_fly_mission_does_not_arm_when_auto_is_refused(rig):
    """The real vehicle refuses AUTO without a mission."""
    done = rig.link.fly_mission()
    rig.until(lambda: done.done)
    assert not done.accepted and done.result == R.MAV_RESULT_DENIED
    rig.until(lambda: "vehicle: Mode change to AUTO refused: no mission" in rig.logs())
    rig.settle()
    assert not rig.ap.armed and rig.ap.mode == Mode.STABILIZE
    assert R.MAV_CMD_COMPONENT_ARM_DISARM not in [m.command for m in rig.vehicle.commands]


def test_arm_and_start_mission_guided_then_arm_then_start(rig):
    """As QGroundControl starts an ArduCopter on the ground: GUIDED, arm, MISSION_START,
    each only once the one before is accepted; the vehicle then flies the mission."""
    _uploaded(rig)
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.until(lambda: done.done)
    assert done.accepted and done.message == "start mission: accepted"
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]
    assert rig.vehicle.commands[before].param2 == Mode.GUIDED
    rig.until(lambda: rig.link.fresh_snapshot().landed_state == "IN_AIR")  # took off
    snap = rig.link.fresh_snapshot()
    assert snap.armed and snap.mode == "AUTO" and snap.mission_state == R.MISSION_STATE_ACTIVE
    assert rig.ap.armed and rig.ap.mode == Mode.AUTO
    assert rig.ap.mission_state == MissionState.ACTIVE


def test_arm_and_start_mission_in_guided_skips_the_mode_change(rig):
    _uploaded(rig)
    rig.link.set_mode("GUIDED")
    rig.until(lambda: rig.link.fresh_snapshot().mode == "GUIDED")  # its heartbeat says so
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.until(lambda: done.done)
    assert done.accepted
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_COMPONENT_ARM_DISARM, R.MAV_CMD_MISSION_START]


def test_arm_and_start_mission_refused_with_the_vehicles_reason(rig):
    """The vehicle stands in an exclusion circle of its (enabled) fence: it refuses to arm
    (DENIED, its PreArm text trailing the ACK); the refusal waits for the text, says it
    in one line, and nothing more is sent."""
    fenced = replace(_square(), fence=Geofence(circles=(FenceCircle(0.0, 0.0, 5.0, False),)))
    _uploaded(rig, fenced)
    on = rig.link.set_param("FENCE_ENABLE", 1)
    rig.until(lambda: on.done)
    assert on.accepted and rig.ap.fence is not None
    before = len(rig.vehicle.commands)
    done = rig.link.arm_and_start_mission()
    rig.until(lambda: done.done)
    assert not done.accepted and done.result == R.MAV_RESULT_DENIED
    why = "start mission: not started: arm refused (DENIED): PreArm: vehicle outside fence"
    assert done.message == why and rig.logs().count(why) == 1
    rig.settle()
    assert [m.command for m in rig.vehicle.commands[before:]] == [
        R.MAV_CMD_DO_SET_MODE, R.MAV_CMD_COMPONENT_ARM_DISARM]
    assert not rig.ap.armed


def test_arm_and_start_mission_refusal_without_a_text(tmp_path):
    """A FakeVehicle: the real vehicle refuses only with DENIED and always says why, so
    a MISSION_START FAILED without a text is scripted."""
    r = Rig(tmp_path, refuse={R.MAV_CMD_MISSION_START: R.MAV_RESULT_FAILED})
    r.connect()
    _uploaded(r)
    r.vehicle.emit = _drop_texts(r.vehicle.emit)
    start = r.now
    done = r.link.arm_and_start_mission()
    r.until(lambda: done.done)
    assert REASON_WAIT_S <= r.now - start <= REASON_WAIT_S + 0.1  # waited for a reason
    assert done.message == ("start mission: not started: start mission refused (FAILED) "
                            "(the vehicle is armed: d disarms it)")


def test_arm_and_start_mission_unanswered_arm(rig):
    """Every COMMAND_ACK of the ARM is lost on the wire: no MISSION_START follows."""
    _uploaded(rig)
    rig.transport.drops.append(lambda m: m.get_type() == "COMMAND_ACK"
                               and m.command == R.MAV_CMD_COMPONENT_ARM_DISARM)
    done = rig.link.arm_and_start_mission()
    rig.until(lambda: done.done)
    assert done.message == ("start mission: not started: arm: no answer from the vehicle "
                            "(10 tries)")
    rig.settle()
    assert R.MAV_CMD_MISSION_START not in [m.command for m in rig.vehicle.commands]


def _drop_texts(emit):
    def without_texts(msg):
        if msg.get_type() != "STATUSTEXT":
            emit(msg)
    return without_texts


def test_arm_and_start_mission_needs_a_vehicle_and_a_mission(tmp_path):
    r = VehicleRig(tmp_path)
    with pytest.raises(ValueError, match=r"not connected to a vehicle \(no heartbeat yet\)"):
        r.link.arm_and_start_mission()
    r.connect()
    before = len(r.vehicle.commands)
    with pytest.raises(ValueError, match="no mission on the vehicle"):
        r.link.arm_and_start_mission()
    r.settle()
    assert r.vehicle.commands[before:] == [] and not r.ap.armed
