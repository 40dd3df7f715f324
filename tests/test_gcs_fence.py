"""The ground station's geofence and rally points: the mission_type 1/2 transfer state
machines (scripted replies, fake time), the link uploading and downloading all three
types to a fake ArduCopter (and not to one that lacks the capability), headless
`gcs upload`/`download`, and the mission panel and track plot showing them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from textual.widgets import DataTable, Label

from autopilot.mission.areas import (
    FenceCircle,
    FencePolygon,
    FenceReturnPoint,
    Geofence,
    RallyPoint,
)
from autopilot.mission.fence import fence_to_mav_items, rally_to_mav_items
from autopilot.mission.items.command import Command
from autopilot.mission.items.condition_yaw import ConditionYaw
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.land import Land
from autopilot.mission.items.land_start import LandStart
from autopilot.mission.items.loiter_turns import LoiterTurns
from autopilot.mission.items.roi import SetRoi
from autopilot.mission.items.spline_waypoint import SplineWaypoint
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_item import MavItem
from autopilot.mission.model import Home, Mission
from gcs import headless
from gcs.app import GcsApp
from gcs.cli import main
from gcs.events import LogEvent, PlanEvent, TransferEvent
from gcs.link import VehicleLink
from gcs.mission_plan import build_plan, fence_summary, item_summary, planned_path
from gcs.mission_transfer import MissionDownload, MissionUpload
from gcs.widgets.mission_panel import fence_line
from gcs.widgets.track_plot import FENCE_IN, FENCE_OUT, RALLY, fence_outlines
from tests.gcs_fakes import FENCE_AND_RALLY, FakeLink, FakeTransport, FakeVehicle, LiveTransport
from tests.test_gcs_app import press, text_of, wait_until

R = mavlink2
HOME = Home(47.397742, 8.545594, 488.0)
MISSIONS = Path(__file__).resolve().parent.parent / "missions"
FENCE = Geofence(
    polygons=(FencePolygon(((-20.0, -20.0), (-20.0, 20.0), (20.0, 20.0), (20.0, -20.0))),
              FencePolygon(((5.0, 5.0), (5.0, 8.0), (8.0, 8.0)), inclusion=False)),
    circles=(FenceCircle(0.0, 10.0, 3.0, inclusion=False),),
    return_point=FenceReturnPoint(1.0, 1.0, 5.0))
RALLY_POINTS = (RallyPoint(10.0, -10.0, 8.0), RallyPoint(-10.0, 12.0, 6.0))
ITEMS = (Takeoff(3.0), Waypoint(5.0, 0.0, 3.0), LoiterTurns(5.0, 0.0, 3.0, 2.0, 4.0),
         SplineWaypoint(5.0, 5.0, 3.0), ConditionYaw(90.0), SetRoi(0.0, 10.0, 1.0),
         Jump(1, 2), LandStart(), Command(183, (9.0, 1900.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
         Land())
MISSION = Mission("fenced", ITEMS, fence=FENCE, rally=RALLY_POINTS)


# ---- the state machines, scripted ------------------------------------------------------


class Vehicle:
    """Scripted vehicle replies, packed and parsed as the wire would deliver them."""

    def __init__(self) -> None:
        self.mav = R.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = R.MAVLink(None)

    def wire(self, msg):
        (decoded,) = self.parser.parse_buffer(msg.pack(self.mav))
        return decoded

    def __call__(self, name: str, *args):
        return self.wire(getattr(self.mav, f"{name}_encode")(*args))

    def item(self, item: MavItem, mission_type: int):
        msg = self.mav.mission_item_int_encode(
            255, 190, item.seq, item.frame, item.command, 0, 1, item.param1, item.param2,
            item.param3, item.param4, item.x, item.y, item.z, mission_type)
        return self.wire(msg)


def only(msgs: list, kind: str):
    assert [m.get_type() for m in msgs] == [kind], msgs
    return msgs[0]


@pytest.mark.parametrize("mission_type, items", [
    (1, fence_to_mav_items(FENCE, HOME)), (2, rally_to_mav_items(RALLY_POINTS, HOME))])
def test_upload_of_fence_and_rally_carries_the_mission_type(mission_type, items):
    v = Vehicle()
    up = MissionUpload(items, 1, 1, now_s=0.0, mission_type=mission_type)
    count = only(up.start(0.0), "MISSION_COUNT")
    assert (count.count, count.mission_type) == (len(items), mission_type)
    # a request for the flight plan (type 0) is not ours
    assert up.handle(v("mission_request_int", 255, 190, 0, 0), 0.1) == []
    for seq in range(len(items)):
        sent = only(up.handle(v("mission_request_int", 255, 190, seq, mission_type), 0.1),
                    "MISSION_ITEM_INT")
        assert (sent.seq, sent.mission_type, sent.command, sent.x, sent.y) == (
            seq, mission_type, items[seq].command, items[seq].x, items[seq].y)
    # an ACK about the mission (type 0) does not end a fence upload
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, 0), 0.2)
    assert not up.done
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_ACCEPTED, mission_type), 0.2)
    assert up.done and up.error is None and up.progress == (len(items), len(items))


def test_fence_upload_refused_and_timed_out():
    v = Vehicle()
    up = MissionUpload(fence_to_mav_items(FENCE, HOME), 1, 1, now_s=0.0, mission_type=1)
    up.start(0.0)
    up.handle(v("mission_ack", 255, 190, R.MAV_MISSION_INVALID, 1), 0.1)
    assert up.done and up.error == "vehicle answered MAV_MISSION_INVALID"

    up = MissionUpload(rally_to_mav_items(RALLY_POINTS, HOME), 1, 1, now_s=0.0,
                       timeout_s=1.0, max_retries=1, mission_type=2)
    count = up.start(0.0)[0]
    assert up.poll(1.0) == [count]
    cancel = only(up.poll(2.0), "MISSION_ACK")
    assert (cancel.type, cancel.mission_type) == (R.MAV_MISSION_OPERATION_CANCELLED, 2)
    assert up.error == "timeout"


def test_download_of_rally_points_and_an_empty_fence():
    v = Vehicle()
    items = rally_to_mav_items(RALLY_POINTS, HOME)
    dl = MissionDownload(1, 1, now_s=0.0, mission_type=2)
    assert only(dl.start(0.0), "MISSION_REQUEST_LIST").mission_type == 2
    assert dl.handle(v("mission_count", 255, 190, 5, 0), 0.1) == []  # the mission's count
    req = only(dl.handle(v("mission_count", 255, 190, 2, 2), 0.1), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (0, 2)
    assert dl.handle(v.item(items[0], 0), 0.2) == []  # a mission item: not ours
    req = only(dl.handle(v.item(items[0], 2), 0.2), "MISSION_REQUEST_INT")
    assert (req.seq, req.mission_type) == (1, 2)
    ack = only(dl.handle(v.item(items[1], 2), 0.3), "MISSION_ACK")
    assert (ack.type, ack.mission_type) == (R.MAV_MISSION_ACCEPTED, 2)
    assert dl.done and dl.error is None and dl.items == items

    dl = MissionDownload(1, 1, now_s=0.0, mission_type=1)
    dl.start(0.0)
    ack = only(dl.handle(v("mission_count", 255, 190, 0, 1), 0.1), "MISSION_ACK")
    assert ack.mission_type == 1 and dl.done and dl.items == []


def test_unknown_mission_type_is_refused():
    with pytest.raises(ValueError, match="mission_type must be 0 .* got 3"):
        MissionUpload([], 1, 1, now_s=0.0, mission_type=3)
    with pytest.raises(ValueError, match="mission_type"):
        MissionDownload(1, 1, now_s=0.0, mission_type=255)


# ---- the link against a fake ArduCopter, fake time ------------------------------------


class Rig:
    """A link and a FakeVehicle on one fake clock."""

    def __init__(self, **vehicle_kw) -> None:
        self.vehicle = FakeVehicle(**vehicle_kw)
        self.transport = FakeTransport(self.vehicle)
        self.now = 0.0
        self.link = VehicleLink(transport=self.transport, clock=lambda: self.now,
                                wall_clock=lambda: 1.7e9 + self.now)
        self.events: list = []
        self.link.subscribe(self.events.append)
        self.run(0.2)

    def run(self, seconds: float, dt: float = 0.01) -> None:
        end = self.now + seconds
        while self.now < end - 1e-9:
            self.now = round(self.now + dt, 9)
            self.transport.now = self.now
            self.vehicle.step(self.now)
            self.link.step()

    def until(self, predicate, limit_s: float = 20.0) -> None:
        """Run (fake time) until ``predicate()``; fail after ``limit_s`` of it."""
        end = self.now + limit_s
        while not predicate():
            assert self.now < end, "never happened"
            self.run(0.01)

    def logs(self) -> list[tuple[str, str]]:
        return [(e.level, e.text) for e in self.events if isinstance(e, LogEvent)]

    def counts_sent(self) -> list[int]:
        """mission_type of every MISSION_COUNT the GCS sent."""
        return [m.mission_type for m in self.transport.sent if m.get_type() == "MISSION_COUNT"]


def key(item: MavItem) -> tuple:
    return (item.seq, item.command, item.frame, item.x, item.y, item.param1)


def test_upload_sends_mission_then_fence_then_rally_and_download_reads_them_back():
    r = Rig(capabilities=FENCE_AND_RALLY)
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok, h.error
    assert r.counts_sent() == [0, 1, 2]  # QGC's order
    assert r.link.plan is not None and r.link.plan.mission == MISSION
    home = Home(*r.vehicle.home)
    assert list(map(key, r.vehicle.fence.items)) == list(map(key, fence_to_mav_items(FENCE, home)))
    assert list(map(key, r.vehicle.rally.items)) == list(
        map(key, rally_to_mav_items(RALLY_POINTS, home)))
    assert h.counts == {"mission": len(build_plan(MISSION).items), "fence": 9, "rally": 2}
    assert h.notes == []
    assert ("info", f"mission upload: done ({h.progress[1]} items; fence 9 items; "
                    "rally 2 points)") in r.logs()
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
    r = Rig(capabilities=R.MAV_PROTOCOL_CAPABILITY_MISSION_INT)  # no FENCE / RALLY bits
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0]
    assert r.vehicle.missions.items and r.vehicle.fence.items == ()
    assert len(h.notes) == 2
    assert h.notes[0] == ("the vehicle does not support fences (no "
                          "MAV_PROTOCOL_CAPABILITY_MISSION_FENCE in its AUTOPILOT_VERSION): "
                          "uploaded the mission only")
    assert "rally points" in h.notes[1] and "MISSION_RALLY" in h.notes[1]
    assert ("warning", f"mission upload: {h.notes[0]}") in r.logs()
    asked = [c for c in r.vehicle.commands if c.command == R.MAV_CMD_REQUEST_MESSAGE]
    assert [int(c.param1) for c in asked] == [R.MAVLINK_MSG_ID_AUTOPILOT_VERSION]
    assert r.link.capabilities == R.MAV_PROTOCOL_CAPABILITY_MISSION_INT

    d = r.link.download()  # downloads the mission; does not ask for fence or rally
    r.until(lambda: d.done)
    assert d.ok and d.mission.fence is None and d.mission.rally == ()
    assert [m.mission_type for m in r.transport.sent
            if m.get_type() == "MISSION_REQUEST_LIST"] == [0]


def test_vehicle_that_sends_no_autopilot_version_gets_the_mission_only():
    r = Rig()  # ACKs REQUEST_MESSAGE but never sends AUTOPILOT_VERSION
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0] and r.link.capabilities is None
    assert "sent no AUTOPILOT_VERSION" in h.notes[0] and "fence not uploaded" in h.notes[0]


def test_a_mission_without_fence_or_rally_clears_the_vehicles_old_ones():
    # As QGroundControl: the plan replaces all three stores, so an old fence goes.
    r = Rig(capabilities=FENCE_AND_RALLY)
    first = r.link.upload_mission(MISSION)
    r.until(lambda: first.done)
    assert first.ok and r.vehicle.fence.items and r.vehicle.rally.items
    h = r.link.upload_mission(Mission("plain", (Takeoff(3.0), Land())))
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent()[-3:] == [0, 1, 2] and h.notes == []
    assert r.vehicle.fence.items == () and r.vehicle.rally.items == ()
    assert h.counts == {"mission": 3, "fence": 0, "rally": 0}


def test_a_plain_mission_to_a_vehicle_without_fences_asks_nothing_more():
    r = Rig()  # no AUTOPILOT_VERSION at all: nothing to say about an empty fence
    h = r.link.upload_mission(Mission("plain", (Takeoff(3.0), Land())))
    r.until(lambda: h.done)
    assert h.ok and r.counts_sent() == [0] and h.notes == []


def test_bad_fence_is_refused_before_anything_is_sent():
    bad = Geofence(polygons=(FencePolygon(((0.0, 0.0), (0.0, 5.0))),))  # 2 vertices
    r = Rig(capabilities=FENCE_AND_RALLY)
    with pytest.raises(ValueError, match="bad fence: polygon 1: needs 3 to 100 vertices"):
        r.link.upload_mission(Mission("bad fence", (Takeoff(3.0), Land()), fence=bad))
    with pytest.raises(ValueError, match="rally point 1 is not finite"):
        r.link.upload_mission(Mission("bad rally", (Takeoff(3.0), Land()),
                                      rally=(RallyPoint(float("nan"), 0.0, 5.0),)))
    r.run(0.1)
    assert r.counts_sent() == [] and r.vehicle.missions.items == () and r.link.plan is None


def test_refused_fence_is_an_error_but_the_mission_stays_uploaded():
    r = Rig(capabilities=FENCE_AND_RALLY)
    r.vehicle.fence.refuse = R.MAV_MISSION_NO_SPACE
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert h.error == ("fence upload: vehicle answered MAV_MISSION_NO_SPACE (the mission "
                       "itself was uploaded)")
    assert r.link.plan is not None and r.vehicle.missions.items  # the mission went
    assert r.vehicle.fence.items == () and r.counts_sent() == [0, 1]  # no rally after it
    assert ("error", f"mission upload: {h.error}") in r.logs()
    again = r.link.download()  # and the link is free again
    r.until(lambda: again.done)
    assert again.ok


def test_fence_waits_for_the_vehicles_home_and_fails_clearly_without_it():
    r = Rig(capabilities=FENCE_AND_RALLY, home=None)
    h = r.link.upload_mission(MISSION)
    r.until(lambda: h.done)
    assert not h.ok and "home position is unknown" in h.error and "fence upload" in h.error
    assert r.counts_sent() == [0] and r.vehicle.fence.items == ()
    assert any(c.command == R.MAV_CMD_GET_HOME_POSITION for c in r.vehicle.commands)


# ---- headless gcs upload / download ----------------------------------------------------


@pytest.fixture
def fake_vehicle_link(monkeypatch):
    """`gcs` subcommands against a FakeVehicle (on its own clock, stepped by a real link
    thread) instead of UDP; the mission file reader returns MISSION."""
    vehicle = FakeVehicle(capabilities=FENCE_AND_RALLY)
    links: list[VehicleLink] = []

    def open_link(url, tlog, timeout_s=10.0, key=None):
        link = VehicleLink(transport=LiveTransport(vehicle))
        link.start()
        links.append(link)
        assert link.wait_connected(30.0)
        return link

    monkeypatch.setattr(headless, "open_link", open_link)
    # until the YAML/.plan readers fill Mission.fence and Mission.rally
    monkeypatch.setattr(headless, "load_any_mission", lambda path: MISSION)
    yield vehicle
    for link in links:
        link.stop()


def test_headless_upload_sends_all_three_types(fake_vehicle_link, capsys, tmp_path):
    vehicle = fake_vehicle_link
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    out = capsys.readouterr().out
    assert vehicle.missions.items and len(vehicle.fence.items) == 9 and len(
        vehicle.rally.items) == 2
    assert (f"uploaded fenced: {len(build_plan(MISSION).items)} MAVLink items from "
            f"{len(ITEMS)} file items; fence: 9 items (1 inclusion polygon, 1 exclusion "
            "polygon, 1 exclusion circle, return point); rally: 2 points") in out


def test_headless_upload_to_a_vehicle_without_fences_says_so(fake_vehicle_link, capsys,
                                                             tmp_path):
    vehicle = fake_vehicle_link
    vehicle.capabilities = R.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    captured = capsys.readouterr()
    assert vehicle.missions.items and vehicle.fence.items == ()
    assert "gcs: warning: the vehicle does not support fences" in captured.err
    assert "uploaded the mission only" in captured.err
    assert "fence:" not in captured.out


def test_headless_download_saves_fence_and_rally(fake_vehicle_link, capsys, tmp_path):
    assert main(["upload", str(tmp_path / "fenced.yaml")]) == 0
    out = tmp_path / "back.plan"
    assert main(["download", "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "fence 9 items (1 inclusion polygon, 1 exclusion polygon, 1 exclusion circle, " \
           "return point), rally 2 points to" in captured.out
    doc = json.loads(out.read_text())  # QGroundControl's geoFence and rallyPoints
    assert len(doc["geoFence"]["polygons"]) == 2 and len(doc["geoFence"]["circles"]) == 1
    assert len(doc["rallyPoints"]["points"]) == 2
    wpl = tmp_path / "back.waypoints"
    assert main(["download", "--out", str(wpl)]) == 0
    assert "QGC WPL files hold no fence or rally points" in capsys.readouterr().err


# ---- what the panel and the plot show --------------------------------------------------


def test_item_labels_and_fence_summary():
    labels = [item_summary(i)[0] + ": " + item_summary(i)[4] for i in ITEMS]
    assert labels[2:9] == ["loiter_turns: 2 x 4 m", "spline: ", "yaw: yaw to 90 deg",
                           "roi: ROI at 0, 10 m, alt 1 m", "jump: jump to 2 (x2)",
                           "land_start: land start", "servo: servo 9 = 1900 us"]
    assert item_summary(ConditionYaw(30.0, 10.0, -1, relative=True))[4] == \
        "yaw by 30 deg ccw at 10 deg/s"
    assert item_summary(Command(206, (5.0, 0, 0, 0, 0, 0, 0)))[:1] == ("camera",)
    assert item_summary(Command(31000, (1.0, 0, 0, 0, 0, 0, 0)))[4] == \
        "WAYPOINT_USER_1 (1, 0, 0, 0, 0, 0, 0)"

    from dataclasses import dataclass

    @dataclass(frozen=True)
    class PrecisionHover:  # a kind the GCS has never heard of
        north_m: float
        east_m: float
        alt_m: float
        seconds: float

    row = item_summary(PrecisionHover(1.0, 2.0, 3.0, 4.0))
    assert row == ("precision_hover", "1", "2", "3", "seconds 4")
    assert planned_path(Mission("x", (PrecisionHover(1.0, 2.0, 3.0, 4.0),)))[-1] == (
        1.0, 2.0, 3.0)
    assert fence_summary(FENCE) == ("1 inclusion polygon, 1 exclusion polygon, "
                                    "1 exclusion circle, return point")
    assert fence_summary(None) == "none"
    assert fence_line(MISSION) == f"fence: {fence_summary(FENCE)}; rally: 2 points"
    assert fence_line(Mission("plain", ITEMS)) == ""


def test_jump_targets_the_first_mavlink_item_of_its_target():
    plan = build_plan(MISSION)
    (jump,) = [it for it in plan.items if it.command == 177]
    target_seq = plan.item_of_seq.index(1)  # file item 2 (the waypoint)
    assert (jump.param1, jump.param2) == (float(target_seq), 2.0)
    with pytest.raises(ValueError, match=r"jump to item 9, but the mission has 2 items"):
        build_plan(Mission("bad", (Takeoff(3.0), Jump(8, 1))))


def rendered(widget) -> list:
    """The Rich Text lines of a widget's render()."""
    group = widget.render()
    return list(group.renderables)


def styles_in(lines) -> set[str]:
    return {str(span.style) for line in lines for span in line.spans}


async def test_panel_and_plot_show_fence_rally_and_new_items():
    link = FakeLink()
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=(170, 48)) as pilot:
        f = app.flight
        plan = build_plan(MISSION)
        link.emit(PlanEvent(plan, plan.mission))
        panel = f.mission_panel
        table = panel.query_one(DataTable)
        fence = panel.query_one("#mission-fence", Label)

        await wait_until(pilot, lambda: panel.shown == MISSION and f.plot.fence == FENCE
                         and f.plot.rally == RALLY_POINTS and fence.display,
                         "the fenced mission on the panel and the plot")
        kinds = [str(table.get_cell(row, "kind")) for row in table.rows]
        assert kinds == ["takeoff", "waypoint", "loiter_turns", "spline", "yaw", "roi", "jump",
                         "land_start", "servo", "land"]
        details = [str(table.get_cell(row, "detail")) for row in table.rows]
        assert "2 x 4 m" in details and "jump to 2 (x2)" in details
        assert text_of(fence) == ("fence: 1 inclusion polygon, 1 exclusion polygon, 1 exclusion "
                                  "circle, return point; rally: 2 points")
        status = text_of(panel.query_one("#mission-status", Label))
        assert "fence: 1 inclusion polygon" in status  # a downloaded plan says so too

        lines = rendered(f.plot)
        assert {FENCE_IN, FENCE_OUT, RALLY} <= styles_in(lines)
        head = lines[0].plain
        assert "fence" in head and "no-fly" in head and "+ rally" in head
        view = f.plot._view
        for r in RALLY_POINTS:  # the view holds the fence and the rally points
            assert view.contains(r.east_m, r.north_m)
        assert len(fence_outlines(FENCE)) == 3

        link.emit(PlanEvent(None, None))
        plain_plan = build_plan(Mission("plain", (Takeoff(3.0), Land())))
        link.emit(PlanEvent(plain_plan, plain_plan.mission))
        await wait_until(pilot, lambda: panel.shown == plain_plan.mission
                         and f.plot.fence is None, "the plain mission replacing it")
        assert not fence.display and f.plot.rally == ()
        assert not {FENCE_IN, FENCE_OUT, RALLY} & styles_in(rendered(f.plot))


async def test_fenced_plan_file_selected_shown_and_uploaded_with_u(tmp_path):
    """A .plan with a geofence and rally points, picked in the panel: shown on the panel
    and the plot, and `u` uploads mission, fence and rally to a vehicle that takes them."""
    from autopilot.mission.codec import mission_to_mav_items
    from autopilot.mission.plan_file import write_plan

    mission = Mission("fenced", tuple(i for i in ITEMS if not isinstance(i, Jump)),
                      fence=FENCE, rally=RALLY_POINTS)
    write_plan(tmp_path / "fenced.plan", mission_to_mav_items(mission, HOME, "global"),
               HOME, fence=FENCE, rally=RALLY_POINTS)
    vehicle = FakeVehicle(capabilities=FENCE_AND_RALLY)
    link = VehicleLink(transport=LiveTransport(vehicle))
    link.start()
    try:
        app = GcsApp(link, tmp_path)
        async with app.run_test(size=(170, 48)) as pilot:
            f = app.flight
            panel = f.mission_panel
            await wait_until(pilot, lambda: "CONNECTED" in text_of(f.link_panel)
                             and panel.selected_mission is not None
                             and f.plot.fence is not None, "the link and the file loaded")
            fence = panel.query_one("#mission-fence", Label)
            assert fence.display and "1 inclusion polygon" in text_of(fence)
            assert {FENCE_IN, FENCE_OUT, RALLY} <= styles_in(rendered(f.plot))
            await press(app, pilot, "u")
            status = panel.query_one("#mission-status", Label)
            await wait_until(pilot, lambda: "upload done" in text_of(status)
                             and len(vehicle.rally.items) == 2,
                             "mission, fence and rally uploaded",
                             detail=lambda: (text_of(status), f.log_panel.texts))
            assert len(vehicle.fence.items) == 9 and vehicle.missions.items
            assert any("fence 9 items; rally 2 points" in t for t in f.log_panel.texts)
    finally:
        link.stop()


# ---- against the vehicle's own mission server, over a lossy link ----------------------


@pytest.mark.parametrize("seed", range(3))
def test_fence_and_rally_round_trip_with_the_vehicles_server_over_loss(seed):
    """GCS state machines against ``autopilot.mavlink.mission_server`` (mission_type 1
    and 2 stored per type): 30 % loss, duplicates, reordering."""
    from autopilot.mavlink.mission_server import MissionServer
    from tests.test_mission_transfer import LossyLink, run

    server = MissionServer(home=HOME)
    if not hasattr(server, "stored"):
        pytest.skip("the vehicle's mission server does not store fences yet")
    link = LossyLink(seed, loss=0.3, dup=0.1)
    fence_items = fence_to_mav_items(FENCE, HOME)
    rally_items = rally_to_mav_items(RALLY_POINTS, HOME)
    now = 0.0
    for mtype, items in ((1, fence_items), (2, rally_items)):
        up = MissionUpload(items, 1, 1, now_s=now, mission_type=mtype)
        now = run(link, server, up, now)
        assert up.error is None and up.progress == (len(items), len(items))
        assert list(map(key, server.stored[mtype])) == list(map(key, items))
    assert len(server.rally) == 2 and server.rally[0].north_m == pytest.approx(10.0, abs=0.02)
    assert server.fence is not None and len(server.fence.polygons) == 2
    for mtype, items in ((1, fence_items), (2, rally_items)):
        dl = MissionDownload(1, 1, now_s=now, mission_type=mtype)
        now = run(link, server, dl, now)
        assert dl.error is None and list(map(key, dl.items)) == list(map(key, items))
        assert {it.mission_type for it in dl.items} == {mtype}
    assert server.items == ()  # the flight plan untouched
