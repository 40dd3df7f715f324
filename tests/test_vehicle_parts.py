"""The vehicle's pure parts on their own: mode entries, failsafe timers, pre-arm checks."""

from __future__ import annotations

import itertools

import pytest

from autopilot.flight.flight import Flight
from autopilot.mission.items.land import Land
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.vehicle.failsafes import Failsafes, Watch
from autopilot.vehicle.modes import HOLD_MODES, MISSION_MODES, UNARMABLE_MODES, Mode, entry
from autopilot.vehicle.prearm import prearm_failure
from autopilot.vehicle.settings import VehicleSettings


@pytest.mark.parametrize(("old", "new"), list(itertools.permutations(Mode, 2)))
@pytest.mark.parametrize(("armed", "flying"), [(False, False), (True, False), (True, True)])
def test_mode_entries_follow_the_mode_table(old, new, armed, flying):
    e = entry(old, new, armed, flying, cruise_speed_m_s=2.0)
    assert e.pause_mission == (old in MISSION_MODES)
    assert e.start_mission == (new == Mode.AUTO and armed)
    assert e.land_start == (new == Mode.AUTO_RTL and flying)
    assert e.disarm == (armed and not flying and new in UNARMABLE_MODES)
    assert e.hold == (flying and new in HOLD_MODES)
    if flying and new == Mode.RTL:
        assert e.fly.items == (ReturnToLaunch(),) and e.fly.speed_m_s == 2.0
    elif flying and new == Mode.LAND:
        assert e.fly.items == (Land(),)
    else:
        assert e.fly is None


def watch(mode: Mode = Mode.GUIDED, armed: bool = True, flying: bool = True,
          **settings: float) -> Watch:
    """The timers' view of a vehicle; the link clock runs at half simulated speed."""
    return Watch(VehicleSettings(**settings), 2.0, armed, flying, mode)


def test_gcs_failsafe_needs_a_heartbeat_fires_once_and_ends_with_the_next():
    f = Failsafes()
    w = watch(fs_gcs_timeout_s=5.0)  # link scale 2: 10 s of simulated time
    assert f.deadlines(w) == [] and not f.gcs_lost_at(100.0, w)  # never heard a GCS
    f.heartbeat(1.0)
    assert f.deadlines(w) == [11.0]
    assert not f.gcs_lost_at(11.0, w) and f.gcs_lost_at(11.01, w) and f.gcs_lost
    assert not f.gcs_lost_at(50.0, w) and f.deadlines(w) == []  # once
    assert f.heartbeat(60.0) and not f.gcs_lost and not f.heartbeat(61.0)


@pytest.mark.parametrize("w", [watch(Mode.AUTO), watch(armed=False), watch(flying=False),
                               watch(fs_gcs_enable=0)])
def test_gcs_failsafe_watches_only_an_armed_flying_guided_vehicle(w):
    f = Failsafes()
    f.heartbeat(0.0)
    assert f.deadlines(w) == [] and not f.gcs_lost_at(1e6, w)


def test_idle_disarm_after_the_delay_only_on_the_ground():
    f = Failsafes()
    ground = watch(flying=False, disarm_delay_s=3.0)
    assert f.deadlines(ground) == [] and not f.idle_expired(1e6, ground)  # not idling
    f.idle_since_s = 2.0
    assert f.deadlines(ground) == [5.0]
    assert not f.idle_expired(4.99, ground) and f.idle_expired(5.0, ground)
    assert not f.idle_expired(9.0, watch(disarm_delay_s=3.0))  # flying
    assert not f.idle_expired(9.0, watch(flying=False, disarm_delay_s=0.0))  # never


def test_prearm_reasons_in_order():
    f = Flight()
    assert prearm_failure(f, Mode.STABILIZE, False, "", 1) == ""
    assert prearm_failure(f, Mode.LAND, False, "", 1) == "mode LAND is not armable"
    assert prearm_failure(f, Mode.LAND, False, "", 1, force=True) == ""
    assert prearm_failure(f, Mode.AUTO, False, "no mission", 1) == \
        "AUTO needs a mission (no mission)"
    assert prearm_failure(f, Mode.GUIDED, True, "", 1) == "not landed"
    assert prearm_failure(f, Mode.GUIDED, True, "", 0) == ""  # ARMING_CHECK 0
    f.x[0] = float("nan")
    assert prearm_failure(f, Mode.GUIDED, False, "", 0, force=True) == \
        "vehicle state is not finite"
