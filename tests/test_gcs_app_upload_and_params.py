"""The Textual ground station's mission panel and parameters screen against a fake link:
a broken mission file is not uploaded, upload progress and the items flown are
marked, parameters are validated before they are sent and their echo is shown."""

from __future__ import annotations

import pytest
from textual.widgets import DataTable, Input, Label

from gcs.files.mission_plan import build_plan
from gcs.link.events import ParamEvent, PlanEvent, SnapshotEvent, TransferEvent
from gcs.protocol.param_client import ParamEntry
from gcs.ui.app import GcsApp
from gcs.ui.screens.params import ParamsScreen
from tests.support.gcs_app_pilot import (
    MISSIONS,
    REAL32,
    SIZE,
    connected,
    table_column,
    text_of,
    wait_until,
)
from tests.support.gcs_fake_links import FakeLink


@pytest.fixture
def link() -> FakeLink:
    return FakeLink()


async def test_broken_mission_file_is_not_uploaded(link, tmp_path):
    (tmp_path / "a_good.yaml").write_text((MISSIONS / "square.yaml").read_text())
    (tmp_path / "b_bad.yaml").write_text(
        "name: bad\nitems:\n  - takeoff: {z: 5}\n  - waypoint: {x: 1, y: 2, zz: 5}\n")
    app = GcsApp(link, tmp_path)
    async with app.run_test(size=SIZE) as pilot:
        panel = app.flight.mission_panel
        assert panel.selected_mission is not None and panel.selected_mission.name == "square"
        assert len(panel.query_one(DataTable).rows) == 6
        panel.query_one("#mission-files").highlighted = 1
        await wait_until(pilot, lambda: "b_bad.yaml" in text_of(panel.query_one(
            "#mission-status", Label)), "the mission status to show b_bad.yaml's error")
        status = text_of(panel.query_one("#mission-status", Label))
        assert "b_bad.yaml: item 2 (waypoint): key 'zz' is not allowed" in status
        assert panel.selected_mission is None and len(panel.query_one(DataTable).rows) == 0
        await pilot.press("u")
        log = app.flight.log_panel
        await wait_until(pilot, lambda: any(t.startswith("not uploaded: ") for t in log.texts),
                         "'not uploaded: ...' in the log", detail=lambda: log.texts)
        assert link.calls == []
        assert app.flight.log_panel.texts[-1].startswith("not uploaded: ")


async def test_upload_progress_and_items_marked(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        panel = app.flight.mission_panel
        names = [p.name for p in panel.files]
        panel.query_one("#mission-files").highlighted = names.index("square.yaml")
        await wait_until(pilot, lambda: panel.selected_path is not None
                         and panel.selected_path.name == "square.yaml",
                         "square.yaml to be selected")
        await pilot.press("u")
        await wait_until(pilot, lambda: link.calls, "the upload call")
        (call,) = link.calls
        assert call[0] == "upload" and call[1].name == "square"
        plan = build_plan(call[1])
        n = len(plan.items)
        status = panel.query_one("#mission-status", Label)
        link.emit(TransferEvent("upload", 3, n))
        await wait_until(pilot, lambda: "upload: 3/7" in text_of(status),
                         "the status to show 'upload: 3/7'", detail=lambda: text_of(status))
        assert "upload: 3/7" in text_of(status)
        link.emit(TransferEvent("upload", n, n, finished=True))
        link.emit(PlanEvent(plan, plan.mission))
        await wait_until(pilot, lambda: panel.plan is plan and "upload done" in text_of(status),
                         "the uploaded plan and 'upload done'", detail=lambda: text_of(status))
        assert "upload done (7 items)" in text_of(status)
        # flying the third waypoint (file item 4 = seq 4), seqs 1-3 reached
        link.emit(SnapshotEvent(connected(mode="AUTO", armed=True, mission_seq=4,
                                          reached=frozenset({1, 2, 3}))))
        table = panel.query_one(DataTable)
        await wait_until(pilot, lambda: "▶" in table_column(table, "state"),
                         "an item marked as being flown", detail=lambda: table_column(table,
                                                                                     "state"))
        states = table_column(panel.query_one(DataTable), "state")
        assert states == ["✓", "✓", "✓", "▶", "", ""]
        link.emit(SnapshotEvent(connected(mode="LAND", armed=False, mission_seq=6,
                                          reached=frozenset(range(1, 7)))))
        await wait_until(pilot, lambda: table_column(table, "state") == ["✓"] * 6,
                         "every item marked done", detail=lambda: table_column(table, "state"))
        assert table_column(panel.query_one(DataTable), "state") == ["✓"] * 6


async def test_parameters_screen_validates_and_shows_echo(link):
    link.table = {
        "CTRL_TYPE": ParamEntry("CTRL_TYPE", 0.0, 2, 0),
        "PID_X_KP": ParamEntry("PID_X_KP", 0.5, REAL32, 1),
        "PID_X_KD": ParamEntry("PID_X_KD", 0.2, REAL32, 2),
    }
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("p")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen),
                         "the parameters screen")
        screen = app.screen
        assert isinstance(screen, ParamsScreen) and ("fetch_params",) in link.calls
        table = screen.query_one(DataTable)
        assert table_column(table, "name") == ["CTRL_TYPE", "PID_X_KP", "PID_X_KD"]
        link.emit(ParamEvent(ParamEntry("WIND_SPD", 0.0, REAL32, 3), 4))
        await wait_until(pilot, lambda: "WIND_SPD" in screen.entries, "WIND_SPD to arrive")
        assert len(table.rows) == 4
        await pilot.click("#param-filter")
        await pilot.press("K", "P")
        await wait_until(pilot, lambda: table_column(table, "name") == ["PID_X_KP"],
                         "the 'KP' filter to leave only PID_X_KP",
                         detail=lambda: table_column(table, "name"))
        assert table_column(table, "name") == ["PID_X_KP"]
        table.focus()
        await pilot.press("enter")
        value = screen.query_one("#param-value", Input)
        await wait_until(pilot, lambda: value.has_focus, "the value input to take the focus")
        assert value.value == "0.5" and value.has_focus
        value.value = "abc"
        await pilot.press("enter")
        await wait_until(pilot, lambda: "not sent" in screen.status_text,
                         "the value to be refused", detail=lambda: screen.status_text)
        assert "not sent: 'abc' is not a number" in screen.status_text
        assert not any(c[0] == "set_param" for c in link.calls)
        value.value = "0.8"
        value.focus()
        await pilot.press("enter")
        await wait_until(pilot, lambda: "waiting for the echo" in screen.status_text,
                         "the value to be sent", detail=lambda: screen.status_text)
        assert link.calls[-1] == ("set_param", "PID_X_KP", 0.8)
        assert "waiting for the echo" in screen.status_text
        link.emit(ParamEvent(ParamEntry("PID_X_KP", 0.8, REAL32, 1), 4, echo=True))
        await wait_until(pilot, lambda: "echoed by the vehicle" in screen.status_text,
                         "the echo to be shown", detail=lambda: screen.status_text)
        assert "PID_X_KP = 0.8 (echoed by the vehicle)" in screen.status_text
        assert table_column(table, "value") == ["0.8"]
        await pilot.press("escape")
        await wait_until(pilot, lambda: app.screen is app.flight, "the flight screen again")
        assert app.screen is app.flight


async def test_integer_parameter_rejects_fraction(link):
    link.table = {"CTRL_TYPE": ParamEntry("CTRL_TYPE", 0.0, 2, 0)}
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        await pilot.press("p")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen),
                         "the parameters screen")
        screen = app.screen
        screen.query_one(DataTable).focus()
        await pilot.press("enter")
        value = screen.query_one("#param-value", Input)
        await wait_until(pilot, lambda: value.has_focus, "the value input to take the focus")
        value.value = "0.5"
        await pilot.press("enter")
        await wait_until(pilot, lambda: "not sent" in screen.status_text,
                         "the value to be refused", detail=lambda: screen.status_text)
        assert "CTRL_TYPE is an integer parameter" in screen.status_text
