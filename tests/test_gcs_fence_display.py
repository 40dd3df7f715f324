"""What the ground station shows of a fenced mission: the item labels and the fence
summary, the mission panel and the track plot (fence, no-fly zones, rally points),
and a fenced .plan file picked in the panel and uploaded with `u`."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from textual.widgets import DataTable, Label

from autopilot.mission.items.command import Command
from autopilot.mission.items.condition_yaw import ConditionYaw
from autopilot.mission.items.jump import Jump
from autopilot.mission.items.land import Land
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Mission
from autopilot.mission.wire import FENCE as FENCE_TYPE
from autopilot.mission.wire import MISSION as MISSION_TYPE
from autopilot.mission.wire import RALLY as RALLY_TYPE
from gcs.files.mission_plan import build_plan, fence_summary, item_summary, planned_path
from gcs.link.events import PlanEvent
from gcs.link.vehicle_link import VehicleLink
from gcs.ui.app import GcsApp
from gcs.ui.widgets.mission_panel import fence_line
from gcs.ui.widgets.track_plot import FENCE_IN, FENCE_OUT, RALLY, fence_outlines
from tests.support.gcs_app_pilot import press, text_of, wait_until
from tests.support.gcs_fake_links import FakeLink, LiveTransport
from tests.support.gcs_fenced_mission import FENCE, HOME, ITEMS, MISSION, MISSIONS, RALLY_POINTS
from tests.support.gcs_real_vehicle import LinkVehicle

R = mavlink2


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
    """The app alone on link events: FakeLink plays each PlanEvent by itself (the real
    link follows one with its transfer's TransferEvent, whose "download done" then
    takes the status line, so the plan's own status could not be read)."""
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
    and the plot, and `u` uploads mission, fence and rally to the real vehicle
    (in-process, on the wall clock), which takes them."""
    from autopilot.mission.codec import mission_to_mav_items
    from autopilot.mission.plan_file import write_plan

    mission = Mission("fenced", tuple(i for i in ITEMS if not isinstance(i, Jump)),
                      fence=FENCE, rally=RALLY_POINTS)
    write_plan(tmp_path / "fenced.plan", mission_to_mav_items(mission, HOME, "global"),
               HOME, fence=FENCE, rally=RALLY_POINTS)
    vehicle = LinkVehicle()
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
                             and len(vehicle.stored(RALLY_TYPE)) == 2,
                             "mission, fence and rally uploaded",
                             detail=lambda: (text_of(status), f.log_panel.texts))
            assert len(vehicle.stored(FENCE_TYPE)) == 9 and vehicle.stored(MISSION_TYPE)
            assert any("fence 9 items; rally 2 points" in t for t in f.log_panel.texts)
    finally:
        link.stop()
