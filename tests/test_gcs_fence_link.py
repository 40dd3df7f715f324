"""VehicleLink uploading and downloading a mission with its fence and rally points to the
real vehicle (in-process, fake time), and to vehicles that lack the capability, send no
AUTOPILOT_VERSION, refuse the fence or never tell their home (the real vehicle with
those faults: ``tests.support.gcs_real_vehicle.FaultyVehicle``)."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.vehicle_identity import CAPABILITIES
from autopilot.mission.areas import FencePolygon, Geofence, RallyPoint
from autopilot.mission.fence import fence_to_mav_items, rally_to_mav_items
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Mission
from autopilot.mission.wire import FENCE as FENCE_TYPE
from autopilot.mission.wire import MISSION as MISSION_TYPE
from autopilot.mission.wire import RALLY as RALLY_TYPE
from gcs.files.mission_plan import build_plan
from gcs.link.events import TransferEvent
from tests.support.gcs_fenced_mission import FENCE, MISSION, RALLY_POINTS, key
from tests.support.gcs_real_vehicle import FaultyVehicle, LinkVehicle
from tests.support.gcs_real_vehicle import Rig as VehicleRig

R = mavlink2
NO_AREAS = CAPABILITIES & ~(R.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                            | R.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
"""The vehicle's capabilities less the fence and rally bits."""


class Rig(VehicleRig):
    """The real-vehicle rig (``tests.support.gcs_real_vehicle``), 0.2 s in, and what the
    GCS sent."""

    def __init__(self, vehicle: LinkVehicle | None = None) -> None:
        super().__init__(vehicle)
        self.run(0.2)

    def fence(self) -> tuple:
        return self.vehicle.stored(FENCE_TYPE)

    def rally(self) -> tuple:
        return self.vehicle.stored(RALLY_TYPE)

    def mission(self) -> tuple:
        return self.vehicle.stored(MISSION_TYPE)

    def counts_sent(self) -> list[int]:
        """mission_type of every MISSION_COUNT the GCS sent."""
        return [m.mission_type for m in self.transport.sent if m.get_type() == "MISSION_COUNT"]


def test_upload_sends_mission_then_fence_then_rally_and_download_reads_them_back():
    r = Rig()
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok, h.error
    assert r.counts_sent() == [0, 1, 2]  # QGC's order
    assert r.link.plan is not None and r.link.plan.mission == MISSION
    home = r.vehicle.vehicle.home
    assert list(map(key, r.fence())) == list(map(key, fence_to_mav_items(FENCE, home)))
    assert list(map(key, r.rally())) == list(map(key, rally_to_mav_items(RALLY_POINTS, home)))
    flying = r.vehicle.vehicle  # the vehicle flies by them, not only stores them
    assert len(flying.fence.polygons) == 2 and len(flying.rally) == 2
    assert h.counts == {"mission": len(build_plan(MISSION).items), "fence": 9, "rally": 2}
    assert h.notes == []
    assert ("info", f"mission upload: done ({h.progress[1]} items; fence 9 items; "
                    "rally 2 points)") in r.logs_with_levels()
    kinds = {e.kind for e in r.events if isinstance(e, TransferEvent)}
    assert {"upload", "fence upload", "rally upload"} <= kinds

    d = r.link.download()
    r.until(lambda: d.done)
    assert d.ok, d.error
    got = d.mission
    assert got.items == MISSION.items and len(got.rally) == 2
    for a, b in zip(got.rally, RALLY_POINTS, strict=True):  # degE7 is about 1 cm
        assert (a.north_m, a.east_m, a.alt_m) == pytest.approx(
            (b.north_m, b.east_m, b.alt_m), abs=0.02)
    assert got.fence is not None and len(got.fence.polygons) == 2
    for a, b in zip(got.fence.polygons, FENCE.polygons, strict=True):
        assert a.inclusion == b.inclusion
        for va, vb in zip(a.vertices, b.vertices, strict=True):
            assert va == pytest.approx(vb, abs=0.02)
    assert got.fence.circles[0].radius_m == 3.0 and not got.fence.circles[0].inclusion
    assert [m.mission_type for m in r.transport.sent
            if m.get_type() == "MISSION_REQUEST_LIST"] == [0, 1, 2]
    assert d.counts == {"mission": len(d.items), "fence": 9, "rally": 2}


def test_vehicle_without_the_capability_gets_the_mission_only():
    r = Rig(FaultyVehicle(capabilities=NO_AREAS))
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0]
    assert r.mission() and r.fence() == ()
    assert len(h.notes) == 2
    assert h.notes[0] == ("the vehicle does not support fences (no "
                          "MAV_PROTOCOL_CAPABILITY_MISSION_FENCE in its AUTOPILOT_VERSION): "
                          "uploaded the mission only")
    assert "rally points" in h.notes[1] and "MISSION_RALLY" in h.notes[1]
    assert ("warning", f"mission upload: {h.notes[0]}") in r.logs_with_levels()
    asked = [c for c in r.vehicle.commands if c.command == R.MAV_CMD_REQUEST_MESSAGE]
    assert [int(c.param1) for c in asked] == [R.MAVLINK_MSG_ID_AUTOPILOT_VERSION]
    assert r.link.capabilities == NO_AREAS

    d = r.link.download()  # downloads the mission; does not ask for fence or rally
    r.until(lambda: d.done)
    assert d.ok and d.mission.fence is None and d.mission.rally == ()
    assert [m.mission_type for m in r.transport.sent
            if m.get_type() == "MISSION_REQUEST_LIST"] == [0]


def test_vehicle_that_sends_no_autopilot_version_gets_the_mission_only():
    r = Rig(FaultyVehicle(drop=frozenset({"AUTOPILOT_VERSION"})))  # ACKs, never sends it
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0] and r.link.capabilities is None
    assert "sent no AUTOPILOT_VERSION" in h.notes[0] and "fence not uploaded" in h.notes[0]


def test_a_mission_without_fence_or_rally_clears_the_vehicles_old_ones():
    # As QGroundControl: the plan replaces all three stores, so an old fence goes.
    r = Rig()
    first = r.link.upload_mission(MISSION)
    r.until(lambda: first.done)
    assert first.ok and r.fence() and r.rally()
    h = r.link.upload_mission(Mission("plain", (Takeoff(3.0), Land())))
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent()[-3:] == [0, 1, 2] and h.notes == []
    assert r.fence() == () and r.rally() == ()
    assert r.vehicle.vehicle.fence is None and r.vehicle.vehicle.rally == ()
    assert h.counts == {"mission": 3, "fence": 0, "rally": 0}


def test_a_plain_mission_to_a_vehicle_without_fences_asks_nothing_more():
    r = Rig(FaultyVehicle(drop=frozenset({"AUTOPILOT_VERSION"})))  # nothing to say
    h = r.link.upload_mission(Mission("plain", (Takeoff(3.0), Land())))
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0] and h.notes == []


def test_bad_fence_is_refused_before_anything_is_sent():
    bad = Geofence(polygons=(FencePolygon(((0.0, 0.0), (0.0, 5.0))),))  # 2 vertices
    r = Rig()
    with pytest.raises(ValueError, match="bad fence: polygon 1: needs 3 to 100 vertices"):
        r.link.upload_mission(Mission("bad fence", (Takeoff(3.0), Land()), fence=bad))
    with pytest.raises(ValueError, match="rally point 1 is not finite"):
        r.link.upload_mission(Mission("bad rally", (Takeoff(3.0), Land()),
                                      rally=(RallyPoint(float("nan"), 0.0, 5.0),)))
    marker = r.link.disarm()  # sent after anything those could have sent, and answered
    r.until(lambda: marker.done)
    assert marker.accepted
    assert r.counts_sent() == [] and r.mission() == () and r.link.plan is None


def test_refused_fence_is_an_error_but_the_mission_stays_uploaded():
    r = Rig(FaultyVehicle(refuse={FENCE_TYPE: R.MAV_MISSION_NO_SPACE}))
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.error == ("fence upload: vehicle answered MAV_MISSION_NO_SPACE (the mission "
                       "itself was uploaded)")
    assert r.link.plan is not None and r.mission()  # the mission went
    assert r.fence() == () and r.counts_sent() == [0, 1]  # no rally after it
    assert ("error", f"mission upload: {h.error}") in r.logs_with_levels()
    again = r.link.download()  # and the link is free again
    r.until(lambda: again.done)
    assert again.ok


def test_fence_waits_for_the_vehicles_home_and_fails_clearly_without_it():
    r = Rig(FaultyVehicle(drop=frozenset({"HOME_POSITION"})))  # never tells its home
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert not h.ok and "home position is unknown" in h.error and "fence upload" in h.error
    assert r.counts_sent() == [0] and r.fence() == ()
    assert any(c.command == R.MAV_CMD_GET_HOME_POSITION for c in r.vehicle.commands)
