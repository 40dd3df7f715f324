"""The Textual ground station driven with a pilot against a fake link: the panels, the
keys and the Footer, the log, a snapshot flood, the plot's canvas, and the
pytest-textual-snapshot pictures. Start (s), uploads and parameters, and a real
vehicle: tests/test_gcs_app_start.py, test_gcs_app_upload_and_params.py,
test_gcs_app_real.py."""

from __future__ import annotations

import threading

import pytest
from textual.widgets import Button, DataTable, Footer, Label
from textual.widgets._footer import FooterKey

from autopilot.mission.interchange import load_any_mission
from gcs.files.mission_plan import build_plan
from gcs.link.events import LogEvent, PlanEvent, SnapshotEvent, TransferEvent
from gcs.protocol.param_client import ParamEntry
from gcs.ui.app import GcsApp
from gcs.ui.widgets.braille import BrailleCanvas, Viewport
from gcs.ui.widgets.mission_panel import item_states
from tests.support.gcs_app_pilot import (
    MISSIONS,
    REAL32,
    SIZE,
    confirm_shown,
    connected,
    press,
    table_column,
    text_of,
    wait_until,
)
from tests.support.gcs_fake_links import FakeLink


@pytest.fixture
def link() -> FakeLink:
    return FakeLink()


async def test_shows_link_and_vehicle_state(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        assert "WAITING" in text_of(app.flight.link_panel)
        link.emit(SnapshotEvent(connected(mode="AUTO", armed=True, landed_state="IN_AIR",
                                          pos_ned=(1.0, 2.0, -3.0), servo_us=(1500, 1510,
                                                                             1490, 1600))))
        await wait_until(pilot, lambda: "CONNECTED" in text_of(app.flight.link_panel)
                         and "AUTO" in text_of(app.flight.vehicle_panel)
                         and "1500 1510 1490" in text_of(app.flight.telemetry_panel),
                         "the link, vehicle and telemetry panels to show the AUTO snapshot")
        assert "CONNECTED" in text_of(app.flight.link_panel)
        vehicle = text_of(app.flight.vehicle_panel)
        assert "AUTO" in vehicle and "ARMED" in vehicle and "in air" in vehicle
        assert "CTRL_TYPE 0" in vehicle  # no announcement heard yet: the number
        telemetry = text_of(app.flight.telemetry_panel)
        assert "1.00" in telemetry and "3.00" in telemetry and "1500 1510 1490" in telemetry
        link.emit(SnapshotEvent(connected(ctrl_type=2, controller_label="SE3")))
        await wait_until(pilot, lambda: "SE3" in text_of(app.flight.vehicle_panel),
                         "the vehicle panel to show the SE3 controller")
        vehicle = text_of(app.flight.vehicle_panel)
        assert "SE3" in vehicle and "CTRL_TYPE" not in vehicle


async def test_lost_link_is_shown_and_clears(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        panel = app.flight.link_panel
        link.emit(SnapshotEvent(connected()))
        await wait_until(pilot, lambda: "CONNECTED" in text_of(panel),
                         "the link panel to show CONNECTED")
        link.emit(SnapshotEvent(connected(connected=False, heartbeat_age_s=2.4)))
        await wait_until(pilot, lambda: "LOST" in text_of(panel), "the link panel to show LOST")
        assert "LOST" in text_of(panel) and "2.4 s ago" in text_of(panel)
        assert panel.has_class("lost")
        link.emit(SnapshotEvent(connected()))
        await wait_until(pilot, lambda: "CONNECTED" in text_of(panel),
                         "the link panel to show CONNECTED again")
        assert "CONNECTED" in text_of(panel) and not panel.has_class("lost")


def footer_key(app, action: str) -> FooterKey:
    """The Footer's key for ``action`` on the current screen."""
    return next(k for k in app.screen.query(FooterKey) if k.action == action)


async def test_keys_and_footer_clicks_send_commands(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        # armed, so that Start sends MISSION_START at once (disarmed it asks first)
        link.emit(SnapshotEvent(connected(ctrl_type=0, armed=True)))
        await wait_until(pilot, lambda: "CONNECTED" in text_of(app.flight.link_panel)
                         and app.flight.link.snapshot().armed,
                         "the link panel to show CONNECTED")
        for key in "adtshlrc":
            await pilot.press(key)
        await pilot.click(footer_key(app, "arm"))
        await wait_until(pilot, lambda: len(link.calls) >= 9,
                         "nine commands (eight keys and a click on the Footer's Arm)",
                         detail=lambda: link.calls)
        assert link.calls == [("arm",), ("disarm",), ("takeoff", 3.0), ("start",), ("hold",),
                              ("land",), ("rtl",), ("cycle_controller",), ("arm",)]
        assert "> controller: CTRL_TYPE 1 (or back to 0)" in app.flight.log_panel.texts


async def test_refused_command_and_statustext_in_log(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        link.emit(LogEvent("error", "vehicle: PreArm: vehicle not at rest", 0.0))
        link.emit(LogEvent("error", "arm: refused (FAILED)", 0.0))
        await wait_until(pilot, lambda: "arm: refused (FAILED)" in app.flight.log_panel.texts,
                         "the refusal in the log", detail=lambda: app.flight.log_panel.texts)
        assert app.flight.log_panel.texts[-2:] == ["vehicle: PreArm: vehicle not at rest",
                                                   "arm: refused (FAILED)"]


def screen_lines(app) -> list[str]:
    """The current screen as rendered, one string per terminal row."""
    return ["".join(segment.text for segment in strip)
            for strip in app.screen._compositor.render_strips()]


async def test_footer_shows_each_key_once(link):
    """One key bar (Textual's Footer): every shown binding once, with its description."""
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        expected = [(b.key, b.description) for b in f.BINDINGS if b.show]
        expected += [("q", "Quit"), ("ctrl+p", "palette")]
        await wait_until(pilot, lambda: len(f.query(FooterKey)) == len(expected),
                         "the Footer's keys", detail=lambda: list(f.query(FooterKey)))
        assert len(f.query(Footer)) == 1 and not f.query(Button)  # no second key bar
        shown = [(k.key, k.description) for k in f.query(FooterKey)]
        assert shown == expected
        await wait_until(pilot, lambda: "a Arm" in screen_lines(app)[-1],
                         "the Footer painted", detail=lambda: screen_lines(app)[-3:])
        lines = screen_lines(app)
        screen, footer = "\n".join(lines), lines[-1]
        for k in f.query(FooterKey):  # as painted: "a Arm", ..., "^p palette"
            shown_as = f"{k.key_display} {k.description}"
            assert footer.count(shown_as) == 1 and screen.count(shown_as) == 1, shown_as
        assert "Arm (a)" not in screen and "(s)" not in screen  # the old button bar


async def test_snapshot_flood_is_coalesced(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        def flood() -> None:
            for k in range(3000):
                link.emit(SnapshotEvent(connected(vehicle_time_s=float(k),
                                                  pos_ned=(k * 1e-3, 0.0, -1.0))))

        thread = threading.Thread(target=flood)
        thread.start()
        thread.join()
        panel = app.flight.telemetry_panel
        await wait_until(pilot, lambda: panel.snapshot.vehicle_time_s == 2999.0
                         and "2999.0 s" in text_of(panel),
                         "the telemetry panel to show the flood's last snapshot",
                         detail=lambda: panel.snapshot.vehicle_time_s)
        assert panel.snapshot.vehicle_time_s == 2999.0
        assert panel.updates < 1500  # stale updates were dropped, not all handled
        assert "2999.0 s" in text_of(panel)


def test_planned_mission_file_loads():
    assert load_any_mission(MISSIONS / "square.yaml").name == "square"


def test_braille_canvas_dots_lines_and_layers():
    c = BrailleCanvas(2, 1)
    assert (c.width, c.height) == (4, 4)
    c.dot(0, 0, "a")
    c.dot(1, 3, "a")
    c.dot(9, 9, "a")  # outside: ignored
    assert c.char_at(0, 0) == chr(0x2800 + 0x01 + 0x80) and c.char_at(1, 0) == " "
    c.line(0, 0, 3, 3, "b")
    (row,) = c.lines()
    assert row.plain == chr(0x2800 + 0x01 + 0x80 + 0x10) + chr(0x2800 + 0x04 + 0x80)
    assert [str(span.style) for span in row.spans] == ["b"]  # the top layer's style wins
    c.clear("b")
    assert c.lines()[0].plain == chr(0x2800 + 0x81) + " "


def test_viewport_keeps_metres_square():
    v = Viewport.fit([0.0, 10.0], [0.0, 1.0], 100, 40, margin=0.0, equal=True)
    assert (v.x1 - v.x0) / 99 == pytest.approx((v.y1 - v.y0) / 39)
    assert v.to_dot(v.x0, v.y1) == (0, 0) and v.to_dot(v.x1, v.y0) == (99, 39)


def test_item_states_map_vehicle_seqs_to_file_items():
    plan = build_plan(load_any_mission(MISSIONS / "figure_eight_pid.yaml"))
    # seq 0 speed, 1 takeoff, 2 transit + 3 hold (file item 2: the curve), 4 land
    flying = connected(armed=True, mission_seq=3, reached=frozenset({0, 1, 2}))
    assert item_states(plan, flying) == {0: "✓", 1: "▶"}  # the curve is not done yet
    after = connected(armed=True, mission_seq=4, reached=frozenset({0, 1, 2}))
    assert item_states(plan, after) == {0: "✓", 1: "✓", 2: "▶"}
    assert item_states(plan, connected(mission_seq=0)) == {}
    assert item_states(None, flying) == {}
    # landed and disarmed, the land's MISSION_ITEM_REACHED lost: MISSION_CURRENT says done
    done = connected(armed=False, mission_seq=4, reached=frozenset({0, 1, 2}),
                     mission_state=5)            # MISSION_STATE_COMPLETE
    assert item_states(plan, done) == {0: "✓", 1: "✓", 2: "✓"}
    lost = connected(armed=False, mission_seq=4, reached=frozenset({0, 1, 2}),
                     mission_state=3)            # ACTIVE: not everything is known reached
    assert item_states(plan, lost) == {0: "✓", 1: "✓"}


# ---- snapshots (pytest-textual-snapshot) ----------------------------------------------


def _square_flight(link: FakeLink) -> None:
    corners = [(0.0, 0.0), (5.0, 0.0), (5.0, 5.0), (0.0, 5.0)]
    k = 0
    for (n0, e0), (n1, e1) in zip(corners, corners[1:], strict=False):
        for s in range(20):
            f = s / 20
            pos = (n0 + f * (n1 - n0), e0 + f * (e1 - e0), -5.0)
            link.emit(SnapshotEvent(connected(
                mode="AUTO", armed=True, landed_state="IN_AIR", system_status="ACTIVE",
                vehicle_time_s=10.0 + 0.5 * k, pos_ned=pos, vel_ned=(0.5, 0.5, 0.0),
                attitude_deg=(1.5, -2.0, 0.0), target_ned=(pos[0] + 0.05, pos[1], -5.0),
                servo_us=(1650, 1648, 1655, 1620), battery_v=11.9, battery_pct=80,
                mission_seq=4, reached=frozenset({1, 2, 3}))))
            k += 1


def test_snapshot_main_screen(snap_compare):
    link = FakeLink()
    app = GcsApp(link, MISSIONS)

    async def run_before(pilot) -> None:
        f = app.flight
        panel = f.mission_panel
        panel.query_one("#mission-files").highlighted = [p.name for p in panel.files].index(
            "square.yaml")
        await wait_until(pilot, lambda: panel.selected_path is not None
                         and panel.selected_path.name == "square.yaml" and f.plot.plan,
                         "square.yaml selected and its path on the plot")
        plan = build_plan(panel.selected_mission)
        link.emit(PlanEvent(plan, plan.mission))
        link.emit(TransferEvent("upload", 7, 7, finished=True))
        _square_flight(link)
        last = link.snapshot()
        status = panel.query_one("#mission-status", Label)
        table = panel.query_one(DataTable)

        def painted() -> bool:
            """Every widget has handled the last event and painted it (no deferred paint
            waits for the repaint tick)."""
            panels = (f.link_panel, f.vehicle_panel, f.telemetry_panel)
            return (all(p.snapshot is last and not p.throttle.dirty for p in panels)
                    and panel.plan is plan and not panel.throttle.dirty
                    and table_column(table, "state") == ["✓", "✓", "✓", "▶", "", ""]
                    and "upload done (7 items)" in text_of(status)
                    and f.plot.snapshot is last and not f.plot._dirty)

        await wait_until(pilot, painted, "the flown square painted on every widget")

    assert snap_compare(app, terminal_size=SIZE, run_before=run_before)


def test_snapshot_parameters_screen(snap_compare):
    link = FakeLink()
    link.params.complete = True
    link.table = {name: ParamEntry(name, value, REAL32, i) for i, (name, value) in enumerate(
        [("PID_X_KP", 4.0), ("PID_X_KI", 0.5), ("PID_X_KD", 3.5), ("IBSM_X_LAM", 1.44)])}
    link.table["CTRL_TYPE"] = ParamEntry("CTRL_TYPE", 1.0, 2, 4)
    app = GcsApp(link, MISSIONS)
    assert snap_compare(app, terminal_size=SIZE, press=["p"])


def test_snapshot_start_confirmation(snap_compare):
    link = FakeLink()
    app = GcsApp(link, MISSIONS)

    async def run_before(pilot) -> None:
        plan = build_plan(load_any_mission(MISSIONS / "square.yaml"))
        link.emit(PlanEvent(plan, plan.mission))
        link.emit(SnapshotEvent(connected()))
        f = app.flight
        await wait_until(pilot, lambda: f.mission_panel.plan is plan
                         and f.vehicle_panel.snapshot is link.snapshot()
                         and not f.vehicle_panel.throttle.dirty
                         and f.plot.plan and not f.plot._dirty,
                         "the plan (on the panel and the plot) and the snapshot")
        await press(app, pilot, "s")
        await wait_until(pilot, lambda: confirm_shown(app)
                         and len(app.screen.query(FooterKey)) == 3, "the question")

    assert snap_compare(app, terminal_size=SIZE, run_before=run_before)
