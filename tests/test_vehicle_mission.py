"""The I/O-free vehicle flying missions, on fake time.

Missions are fed as MAVLink items through ``MissionBridge`` (the protocol layer's
decoder and seq numbering), so the seqs below are those a ground station sees.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from autopilot.mavlink.mission_bridge import MissionBridge
from autopilot.mission.codec import home_item
from autopilot.mission.mav_item import MavItem
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import LandedState, Mode
from autopilot.vehicle.vehicle import Vehicle
from tests.support.bare_vehicle import HOME, make, square_items, texts


def reached_seqs(v: Vehicle, m: MissionBridge) -> list[int]:
    """The seqs of the items the vehicle reported reached since the last events."""
    return [m.seq_of(e.step) for e in v.take_events() if e.kind == "reached"]


def test_mission_flies_reports_every_item_and_disarms_at_the_end():
    v = make()
    m = MissionBridge(v)
    items = square_items()
    assert m.load(items, 0.0).ok
    assert v.mission_state == MissionState.NOT_STARTED
    assert v.set_mode(Mode.AUTO, 0.0).ok
    assert v.arm(0.0).ok and v.mission_state == MissionState.ACTIVE
    reached, currents = [], []
    t = 0.0
    while v.armed and t < 120.0:
        t += 0.5
        v.step(t)
        currents.append(m.current_seq)
        reached += reached_seqs(v, m)
    assert reached == list(range(len(items)))
    assert v.mission_state == MissionState.COMPLETE
    assert not v.armed and v.landed_state == LandedState.ON_GROUND
    assert np.hypot(*v.flight.pos_ned[0:2]) < 0.3  # the last waypoint is (0, 0)
    assert currents == sorted(currents)


def test_home_item_is_not_flown_or_reported():
    v = make()
    m = MissionBridge(v)
    items = [home_item(HOME)] + [replace(it, seq=it.seq + 1) for it in square_items()]
    assert m.load(items, 0.0).ok
    assert m.seqs.first_seq == 1 and m.total == len(items) - 1
    assert m.current_seq == 1
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    v.step(20.0)
    reached = reached_seqs(v, m)
    assert reached[:2] == [1, 2] and 0 not in reached


def test_set_mission_current_jumps_in_flight():
    v = make()
    m = MissionBridge(v)
    m.load(square_items(), 0.0)
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    v.step(8.0)  # climbing or at the first waypoint
    v.take_events()
    assert m.set_current(4, v.t_s).ok  # waypoint (0, 5, 5)
    assert m.current_seq == 4
    closest = math.inf
    t = v.t_s
    while m.current_seq == 4 and t < 60.0:
        t += 0.1
        v.step(t)
        closest = min(closest, math.dist(v.flight.pos_ned[0:2], (0.0, 5.0)))
    assert closest < 0.3
    assert reached_seqs(v, m) == [4]
    assert not m.set_current(99, v.t_s).ok


def test_leaving_auto_pauses_and_reentering_resumes():
    v = make()
    m = MissionBridge(v)
    m.load(square_items(), 0.0)
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    v.step(12.0)
    seq = m.current_seq
    assert v.set_mode(Mode.LOITER, v.t_s).ok
    assert v.mission_state == MissionState.PAUSED
    here = v.flight.pos_ned
    v.step(v.t_s + 5.0)
    assert np.linalg.norm(v.flight.pos_ned - here) < 0.5  # holding
    assert v.set_mode(Mode.AUTO, v.t_s).ok
    assert v.mission_state == MissionState.ACTIVE and m.current_seq == seq


def test_mission_start_restarts_a_finished_mission_in_the_air():
    v = make()
    m = MissionBridge(v)
    items = square_items()[:-1]  # no landing: it ends hovering at (0, 0, 5)
    m.load(items, 0.0)
    v.set_mode(Mode.AUTO, 0.0)
    v.arm(0.0)
    v.step(60.0)
    assert v.mission_state == MissionState.COMPLETE and v.flying
    v.take_events()
    assert v.start_mission(v.t_s).ok
    assert v.mission_state == MissionState.ACTIVE
    v.step(v.t_s + 10.0)
    assert reached_seqs(v, m)[:2] == [0, 1]


def test_bad_mission_is_refused_and_auto_not_entered():
    v = make()
    bad = [MavItem(seq=0, frame=3, command=22, z=-5.0)]  # takeoff below home
    result = MissionBridge(v).load(bad, 0.0)
    assert not result.ok and v.plan is None
    assert any("not flyable" in t for t in texts(v))
    assert not v.set_mode(Mode.AUTO, 0.0).ok
