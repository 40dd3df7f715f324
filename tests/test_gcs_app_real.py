"""The Textual ground station against a real `autopilot --speedup 20` process: a square
flown to completion, a parameter change echoed, the link lost and regained."""

from __future__ import annotations

import pytest
from textual.widgets import DataTable, Input, Label

from autopilot.vehicle.settings import VehicleSettings
from gcs.link.vehicle_link import VehicleLink
from gcs.ui.app import GcsApp
from gcs.ui.screens.params import ParamsScreen
from tests.support.gcs_app_pilot import (
    MISSIONS,
    SIZE,
    START_S,
    WAIT_S,
    confirm_shown,
    press,
    table_column,
    text_of,
    wait_until,
)
from tests.support.gcs_vehicle import Autopilot, free_udp_port


@pytest.fixture(scope="module")
def vehicle_port(tmp_path_factory):
    port = free_udp_port()
    ap = Autopilot(port, log=tmp_path_factory.mktemp("ap") / "autopilot.log").start_ready()
    yield port
    ap.stop()


@pytest.fixture
def real_link(vehicle_port, tmp_path):
    link = VehicleLink(f"udpin:127.0.0.1:{vehicle_port}", tlog_path=tmp_path / "app.tlog")
    link.start()
    yield link
    link.stop()


@pytest.mark.slow
async def test_real_vehicle_square_flown_to_completion(real_link):
    app = GcsApp(real_link, MISSIONS)
    try:
        await _fly_square(app, real_link)
    finally:  # the vehicle is shared by this module's tests
        real_link.set_param("DISARM_DELAY", VehicleSettings().disarm_delay_s).wait(WAIT_S)


async def _fly_square(app: GcsApp, real_link: VehicleLink) -> None:
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await wait_until(pilot, lambda: "CONNECTED" in text_of(f.link_panel),
                         "the link panel to show CONNECTED", timeout_s=START_S)
        # Armed on the ground without a takeoff, the vehicle disarms itself after
        # DISARM_DELAY (10 s vehicle time: 0.5 s at 20x). Start sends MISSION_START one
        # round trip after the arm is accepted, but a loaded machine may stall longer.
        # This test is about flying the mission: timer off.
        no_idle_disarm = real_link.set_param("DISARM_DELAY", 0)
        await wait_until(pilot, lambda: no_idle_disarm.done, "the vehicle to echo DISARM_DELAY")
        assert no_idle_disarm.accepted, no_idle_disarm.message
        await wait_until(pilot, lambda: f.vehicle_panel.snapshot.mode != "-",
                         "the vehicle's mode")
        assert f.vehicle_panel.snapshot.mode in text_of(f.vehicle_panel)
        panel = f.mission_panel
        panel.query_one("#mission-files").highlighted = [p.name for p in panel.files].index(
            "square.yaml")
        await wait_until(pilot, lambda: panel.selected_path is not None
                         and panel.selected_path.name == "square.yaml",
                         "square.yaml to be selected")
        await press(app, pilot, "u")
        status = panel.query_one("#mission-status", Label)
        await wait_until(pilot, lambda: "upload done" in text_of(status), "'upload done'",
                         detail=lambda: text_of(status))
        await press(app, pilot, "s")
        await wait_until(pilot, lambda: confirm_shown(app),
                         "the question 'Arm and start the mission?'",
                         detail=lambda: "\n".join(f.log_panel.texts))
        await press(app, pilot, "y")
        table = panel.query_one(DataTable)
        await wait_until(pilot, lambda: f.vehicle_panel.snapshot.armed, "the vehicle to arm",
                         detail=lambda: "\n".join(f.log_panel.texts))
        await wait_until(pilot, lambda: "▶" in table_column(table, "state"),
                         "an item marked as being flown",
                         detail=lambda: table_column(table, "state"))

        def finished() -> bool:
            snap = f.vehicle_panel.snapshot
            return not snap.armed and table_column(table, "state") == ["✓"] * 6

        await wait_until(pilot, finished, "the mission flown to completion and disarmed",
                         timeout_s=2 * WAIT_S, detail=lambda: table_column(table, "state"))
        assert any("Mission complete" in t for t in f.log_panel.texts)
        assert len(f.plot.track) > 20


@pytest.mark.slow
async def test_real_vehicle_parameter_change_shows_echo(real_link):
    app = GcsApp(real_link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        await wait_until(pilot, lambda: real_link.fresh_snapshot().connected,
                         "the link to connect", timeout_s=START_S)
        await press(app, pilot, "p")
        await wait_until(pilot, lambda: isinstance(app.screen, ParamsScreen),
                         "the parameters screen")
        screen = app.screen
        assert isinstance(screen, ParamsScreen)
        await wait_until(pilot, lambda: "PID_X_KP" in screen.entries, "PID_X_KP to arrive")
        old = screen.entries["PID_X_KP"].value
        new = round(old + 0.25, 2)
        screen.query_one("#param-filter", Input).value = "PID_X_KP"
        table = screen.query_one(DataTable)
        await wait_until(pilot, lambda: table_column(table, "name") == ["PID_X_KP"],
                         "the filter to leave only PID_X_KP",
                         detail=lambda: table_column(table, "name"))
        assert table_column(table, "name") == ["PID_X_KP"]
        table.focus()
        await press(app, pilot, "enter")
        value = screen.query_one("#param-value", Input)
        await wait_until(pilot, lambda: value.has_focus and value.value == f"{old:g}",
                         f"the value input focused with {old:g}", detail=lambda: value.value)
        value.value = str(new)
        await press(app, pilot, "enter")
        await wait_until(pilot, lambda: "echoed by the vehicle" in screen.status_text,
                         "the echo to be shown", detail=lambda: screen.status_text)
        assert f"PID_X_KP = {new:g}" in screen.status_text
        assert table_column(table, "value") == [f"{new:g}"]
        assert real_link.param_table()["PID_X_KP"].value == pytest.approx(new)
        real_link.set_param("PID_X_KP", old).wait(WAIT_S)


@pytest.mark.slow
async def test_real_vehicle_lost_and_regained(tmp_path):
    port = free_udp_port()
    ap = Autopilot(port, log=tmp_path / "autopilot.log").start()
    link = VehicleLink(f"udpin:127.0.0.1:{port}", tlog_path=tmp_path / "lost.tlog")
    link.start()
    try:
        app = GcsApp(link, MISSIONS)
        async with app.run_test(size=SIZE) as pilot:
            panel = app.flight.link_panel
            await wait_until(pilot, lambda: "CONNECTED" in text_of(panel),
                             "the link panel to show CONNECTED", timeout_s=START_S)
            ap.stop()
            # the behaviour, not its timing: the panel turns LOST once the link goes quiet
            await wait_until(pilot, lambda: "LOST" in text_of(panel),
                             "the link panel to show LOST after the vehicle stopped",
                             detail=lambda: text_of(panel))
            assert panel.has_class("lost")
            ap.start()
            await wait_until(pilot, lambda: "CONNECTED" in text_of(panel),
                             "the link panel to show CONNECTED after the vehicle restarted",
                             timeout_s=START_S, detail=lambda: text_of(panel))
            assert not panel.has_class("lost")
            assert any("link lost" in t for t in app.flight.log_panel.texts)
    finally:
        ap.stop()
        link.stop()
