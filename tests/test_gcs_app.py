"""The Textual ground station driven with a pilot: against a fake link, against the real
VehicleLink over a scripted vehicle, and (when `autopilot` runs) against a real vehicle."""

from __future__ import annotations

import asyncio
import io
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from rich.console import Console
from textual import events
from textual.widgets import Button, DataTable, Footer, Input, Label
from textual.widgets._footer import FooterKey

from autopilot.mission.interchange import load_any_mission
from autopilot.vehicle.settings import VehicleSettings
from gcs.files.mission_plan import build_plan
from gcs.link.events import LogEvent, ParamEvent, PlanEvent, SnapshotEvent, TransferEvent
from gcs.link.vehicle_link import VehicleLink
from gcs.protocol.param_client import ParamEntry
from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.app import GcsApp
from gcs.ui.screens.confirm import ConfirmScreen
from gcs.ui.screens.params import ParamsScreen
from gcs.ui.widgets.braille import BrailleCanvas, Viewport
from gcs.ui.widgets.mission_panel import item_states
from tests.gcs_fakes import FakeLink, FakeVehicle, LiveTransport
from tests.gcs_vehicle import Autopilot, autopilot_available, free_udp_port, needs_autopilot

try:
    import pytest_textual_snapshot  # noqa: F401 - provides the snap_compare fixture
except ImportError:
    HAVE_SNAPSHOTS = False
else:
    HAVE_SNAPSHOTS = True
needs_snapshots = pytest.mark.skipif(not HAVE_SNAPSHOTS,
                                     reason="pytest-textual-snapshot is not installed")

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
SIZE = (170, 48)
REAL32 = 9
CHARS = {"enter": "\r", "escape": "\x1b", "tab": "\t"}


def text_of(widget) -> str:
    """What a Static-like widget shows, as plain text."""
    content = widget.content
    if isinstance(content, str):
        return content
    console = Console(width=200, file=io.StringIO(), color_system=None)
    with console.capture() as capture:
        console.print(content)
    return capture.get()


def table_column(table: DataTable, column: str) -> list[str]:
    return [str(table.get_cell(row, column)) for row in table.rows]


WAIT_S = 30.0
"""How long ``wait_until`` lets the app run: a generous bound for a shared, loaded
machine (a hang fails), not a timing check."""


START_S = 90.0
"""The bound for a starting ``autopilot`` process to be heard: its start-up (imports,
compiled kernels) is the slowest step on a loaded machine."""


async def wait_until(pilot, predicate: Callable[[], bool], what: str,
                     timeout_s: float = WAIT_S, detail: Callable[[], object] | None = None,
                     ) -> None:
    """Let the app run until ``predicate()`` holds; fail naming ``what`` (and showing
    ``detail()``) if it still does not after ``timeout_s``."""
    loop_time = asyncio.get_running_loop().time
    end = loop_time() + timeout_s
    while not predicate():
        if loop_time() >= end:
            extra = f"\n{detail()}" if detail is not None else ""
            pytest.fail(f"timed out after {timeout_s:g} s waiting for {what}{extra}")
        await pilot.pause(0.02)


def confirm_shown(app: GcsApp) -> bool:
    """The confirmation screen is up and composed (its question label mounted)."""
    return isinstance(app.screen, ConfirmScreen) and bool(
        app.screen.query("#confirm-question"))


async def ask_to_start(app: GcsApp, pilot) -> None:
    """Press Start and wait for the confirmation (the log shown if it never comes)."""
    await press(app, pilot, "s")
    await wait_until(pilot, lambda: confirm_shown(app), "the confirmation",
                     detail=lambda: app.flight.log_panel.texts)


@pytest.fixture
def link() -> FakeLink:
    return FakeLink()


def connected(**kw) -> Snapshot:
    base = dict(connected=True, ever_connected=True, heartbeat_age_s=0.2, sysid=1, compid=1,
                msg_rate_hz=180.0, mode="STABILIZE", custom_mode=0, ctrl_type=0,
                landed_state="ON_GROUND", system_status="STANDBY", vehicle_time_s=10.0,
                pos_ned=(0.0, 0.0, 0.0), vel_ned=(0.0, 0.0, 0.0))
    base.update(kw)
    return Snapshot(**base)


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


# ---- Start (s): arm and start from the ground, after a yes ----------------------------


@pytest.fixture
def live():
    """The real VehicleLink on its thread, over a FakeVehicle it steps (wall clock)."""
    vehicle = FakeVehicle()
    real = VehicleLink(transport=LiveTransport(vehicle))
    real.start()
    yield vehicle, real
    real.stop()


def sent_commands(vehicle: FakeVehicle, since: int = 0) -> list[int]:
    """COMMAND_LONG ids the vehicle got, from its ``since``-th on (retries left out)."""
    return [m.command for m in vehicle.commands[since:] if m.confirmation == 0]


MODE, ARM, START = (mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM,
                    mavlink2.MAV_CMD_MISSION_START)


async def connect_and_upload(app: GcsApp, pilot, vehicle: FakeVehicle) -> None:
    """Wait for the link, upload square.yaml, wait until the vehicle reports it."""
    f = app.flight
    await wait_until(pilot, lambda: "CONNECTED" in text_of(f.link_panel),
                     "the link panel to show CONNECTED")
    panel = f.mission_panel
    panel.query_one("#mission-files").highlighted = [p.name for p in panel.files].index(
        "square.yaml")
    await wait_until(pilot, lambda: panel.selected_path is not None
                     and panel.selected_path.name == "square.yaml", "square.yaml selected")
    await press(app, pilot, "u")
    status = panel.query_one("#mission-status", Label)
    await wait_until(pilot, lambda: "upload done" in text_of(status) and panel.plan is not None
                     and f.link.snapshot().mission_total == 7,
                     "the upload done and the vehicle reporting 7 items",
                     detail=lambda: (text_of(status), f.link.snapshot().mission_total))


async def test_start_on_a_disarmed_vehicle_asks_then_arms_and_flies(live):
    vehicle, real = live
    app = GcsApp(real, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await connect_and_upload(app, pilot, vehicle)
        before = len(vehicle.commands)
        await ask_to_start(app, pilot)
        question = text_of(app.screen.query_one("#confirm-question", Label))
        assert question == "Arm and start the mission? y/n"
        assert "square (6 items)" in text_of(app.screen.query_one("#confirm-detail", Label))
        keys = [("y", "Yes"), ("n", "No"), ("escape", "Cancel")]  # a modal: only its own
        await wait_until(pilot, lambda: [(k.key, k.description) for k in app.screen.query(
            FooterKey)] == keys, "the question's keys in its Footer",
                         detail=lambda: [(k.key, k.description) for k in app.screen.query(
                             FooterKey)])
        assert sent_commands(vehicle, before) == []  # asking sends nothing
        await press(app, pilot, "y")
        snap = f.vehicle_panel

        def flying() -> bool:
            s = snap.snapshot
            return (s is not None and s.armed and s.mode == "AUTO"
                    and s.landed_state == "IN_AIR"
                    and s.mission_state == mavlink2.MISSION_STATE_ACTIVE
                    and (s.altitude_m or 0.0) > 0.5)

        await wait_until(pilot, flying, "the vehicle armed, in AUTO, in the air, climbing",
                         detail=lambda: (snap.snapshot, f.log_panel.texts))
        assert app.screen is f
        assert sent_commands(vehicle, before) == [MODE, ARM, START]  # GUIDED, arm, start
        assert vehicle.flying_mission and vehicle.in_air

        def shown() -> bool:  # the panel redraws after the snapshot changes
            text = text_of(f.vehicle_panel)
            return "AUTO" in text and "ARMED" in text and "in air" in text

        await wait_until(pilot, shown, "the vehicle panel showing AUTO, ARMED, in air",
                         detail=lambda: text_of(f.vehicle_panel))
        log = f.log_panel.texts
        assert "> arm and start mission" in log
        assert log.index("mode GUIDED: accepted") < log.index("arm: accepted") \
            < log.index("start mission: accepted")


async def test_start_cancelled_sends_nothing(live):
    vehicle, real = live
    app = GcsApp(real, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await connect_and_upload(app, pilot, vehicle)
        before = len(vehicle.commands)
        for answer in ("n", "escape"):
            await ask_to_start(app, pilot)
            cancelled = f.log_panel.texts.count("start mission: cancelled (nothing sent)")
            await press(app, pilot, answer)
            await wait_until(pilot, lambda c=cancelled: app.screen is f and f.log_panel.texts
                             .count("start mission: cancelled (nothing sent)") == c + 1,
                             f"{answer} to close the question", detail=lambda: f.log_panel.texts)
        assert sent_commands(vehicle, before) == []
        assert not vehicle.armed and not real.snapshot().armed


async def test_start_without_a_mission_says_why_and_sends_nothing(live):
    vehicle, real = live
    app = GcsApp(real, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await wait_until(pilot, lambda: real.snapshot().mission_state
                         == mavlink2.MISSION_STATE_NO_MISSION,
                         "the vehicle to report no mission", detail=real.snapshot)
        before = len(vehicle.commands)
        await press(app, pilot, "s")
        why = ("start mission: no mission on the vehicle (select a mission file and upload it "
               "with u)")
        await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                         detail=lambda: f.log_panel.texts)
        assert app.screen is f  # nothing asked
        assert sent_commands(vehicle, before) == [] and not vehicle.armed


async def test_start_without_a_vehicle_says_why_and_sends_nothing(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await press(app, pilot, "s")
        why = "start mission: not connected to a vehicle (no heartbeat yet)"
        await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                         detail=lambda: f.log_panel.texts)
        link.emit(SnapshotEvent(connected(connected=False, heartbeat_age_s=3.0)))
        await wait_until(pilot, lambda: f.link_panel.snapshot is not None
                         and f.link_panel.snapshot.ever_connected, "the LOST snapshot")
        await press(app, pilot, "s")
        why = "start mission: not connected to a vehicle (link lost)"
        await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                         detail=lambda: f.log_panel.texts)
        assert app.screen is f and link.calls == []


async def test_start_when_arming_is_refused_shows_the_vehicles_reason(live):
    vehicle, real = live
    vehicle.prearm = "vehicle is not level"
    app = GcsApp(real, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        f = app.flight
        await connect_and_upload(app, pilot, vehicle)
        before = len(vehicle.commands)
        await ask_to_start(app, pilot)
        await press(app, pilot, "y")
        why = ("start mission: not started: arm refused (DENIED): PreArm: vehicle is not "
               "level")
        await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                         detail=lambda: f.log_panel.texts)
        assert "vehicle: PreArm: vehicle is not level" in f.log_panel.texts
        assert sent_commands(vehicle, before) == [MODE, ARM]  # no MISSION_START
        assert not vehicle.armed and vehicle.custom_mode == 4  # disarmed, in GUIDED


async def test_start_on_an_armed_vehicle_starts_at_once(link):
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        link.emit(SnapshotEvent(connected(armed=True, mode="GUIDED", custom_mode=4)))
        await wait_until(pilot, lambda: link.snapshot().armed, "the armed snapshot")
        await press(app, pilot, "s")
        await wait_until(pilot, lambda: link.calls, "the start call")
        assert link.calls == [("start",)] and app.screen is app.flight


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


# ---- against a real `autopilot --speedup 20` process ---------------------------------


async def press(app, pilot, *keys: str) -> None:
    """Key presses as the terminal driver delivers them. (``pilot.press`` waits for the
    process to go idle, up to 2 s a key; the link thread at 2000 msg/s never lets it.)"""
    for key in keys:
        app.post_message(events.Key(key, key if len(key) == 1 else CHARS.get(key)))
        await pilot.pause(0.01)


@pytest.fixture(scope="module")
def vehicle_port(tmp_path_factory):
    if not autopilot_available():
        pytest.skip("the autopilot vehicle is not built yet")
    port = free_udp_port()
    ap = Autopilot(port, log=tmp_path_factory.mktemp("ap") / "autopilot.log").start()
    yield port
    ap.stop()


@pytest.fixture
def real_link(vehicle_port, tmp_path):
    link = VehicleLink(f"udpin:127.0.0.1:{vehicle_port}", tlog_path=tmp_path / "app.tlog")
    link.start()
    yield link
    link.stop()


@pytest.mark.slow
@needs_autopilot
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
@needs_autopilot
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
@needs_autopilot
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


@needs_snapshots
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


@needs_snapshots
def test_snapshot_parameters_screen(snap_compare):
    link = FakeLink()
    link.params.complete = True
    link.table = {name: ParamEntry(name, value, REAL32, i) for i, (name, value) in enumerate(
        [("PID_X_KP", 4.0), ("PID_X_KI", 0.5), ("PID_X_KD", 3.5), ("IBSM_X_LAM", 1.44)])}
    link.table["CTRL_TYPE"] = ParamEntry("CTRL_TYPE", 1.0, 2, 4)
    app = GcsApp(link, MISSIONS)
    assert snap_compare(app, terminal_size=SIZE, press=["p"])


@needs_snapshots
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
