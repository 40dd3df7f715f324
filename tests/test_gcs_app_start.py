"""Start (s) in the Textual ground station, the real VehicleLink over the real vehicle
(in-process, on the wall clock): on a disarmed vehicle it asks first, then arms and
starts the mission; without a vehicle or a mission it says why, and a vehicle that
refuses to arm (standing on a slope) says why; on an armed vehicle it starts at once."""

from __future__ import annotations

import math
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2
from textual.widgets import Label
from textual.widgets._footer import FooterKey

from autopilot.vehicle.modes import Mode
from autopilot.vehicle.vehicle import Vehicle
from gcs.link.vehicle_link import VehicleLink
from gcs.ui.app import GcsApp
from tests.support.gcs_app_pilot import (
    MISSIONS,
    SIZE,
    ask_to_start,
    press,
    text_of,
    wait_until,
)
from tests.support.gcs_fake_links import FleetTransport, LiveTransport
from tests.support.gcs_real_vehicle import LinkVehicle, ideal_vehicle

SPEEDUP = 5.0
"""Simulated seconds per wall second of the vehicle (the square's takeoff is 5 s)."""


def on_a_slope(roll_deg: float = 20.0) -> Vehicle:
    """The real vehicle at rest rolled ``roll_deg`` (over the 15 deg it arms at)."""
    v = ideal_vehicle()
    v.flight.x[6] = math.radians(roll_deg)  # the paper plant's roll
    assert v.flight.euler_rad[0] == pytest.approx(math.radians(roll_deg))
    return v


def hovering(alt_m: float = 3.0) -> Vehicle:
    """The real vehicle armed, hovering at ``alt_m`` in GUIDED."""
    v = ideal_vehicle()
    assert v.set_mode(Mode.GUIDED, 0.0).ok and v.arm(0.0).ok and v.takeoff(alt_m, 0.0).ok
    v.step(alt_m / v.settings.climb_speed_m_s + 4.0)
    assert v.flying and v.flight.altitude_m == pytest.approx(alt_m, abs=0.1)
    return v


@pytest.fixture
def live(request):
    """The real VehicleLink on its thread, over the real vehicle it steps (wall clock);
    ``request.param`` (indirect): the vehicle's builder (default: at rest, disarmed)."""
    vehicle = LinkVehicle(getattr(request, "param", ideal_vehicle)(), speedup=SPEEDUP)
    real = VehicleLink(transport=LiveTransport(vehicle))
    real.start()
    yield vehicle, real
    real.stop()


def sent_commands(vehicle: LinkVehicle, since: int = 0) -> list[int]:
    """COMMAND_LONG ids the vehicle got, from its ``since``-th on (retries left out)."""
    return [m.command for m in vehicle.commands[since:] if m.confirmation == 0]


MODE, ARM, START = (mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM,
                    mavlink2.MAV_CMD_MISSION_START)


async def connect_and_upload(app: GcsApp, pilot, vehicle: LinkVehicle) -> None:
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
        assert vehicle.flying_mission and vehicle.vehicle.flying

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
        assert not vehicle.vehicle.armed and not real.snapshot().armed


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
        assert sent_commands(vehicle, before) == [] and not vehicle.vehicle.armed


async def test_start_without_a_vehicle_says_why_and_sends_nothing():
    """No vehicle on the port yet; then the real vehicle, until it is gone (powered off:
    off the port) and the link is lost."""
    port = FleetTransport([], clock=time.monotonic)
    real = VehicleLink(transport=port)
    real.start()
    try:
        app = GcsApp(real, MISSIONS)
        async with app.run_test(size=SIZE) as pilot:
            f = app.flight
            await press(app, pilot, "s")
            why = "start mission: not connected to a vehicle (no heartbeat yet)"
            await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                             detail=lambda: f.log_panel.texts)
            vehicle = LinkVehicle(speedup=SPEEDUP)
            port.add(vehicle)
            await wait_until(pilot, lambda: "CONNECTED" in text_of(f.link_panel), "CONNECTED")
            port.remove(vehicle)
            await wait_until(pilot, lambda: f.link_panel.snapshot is not None
                             and f.link_panel.snapshot.ever_connected
                             and not f.link_panel.snapshot.connected, "the LOST snapshot")
            await press(app, pilot, "s")
            why = "start mission: not connected to a vehicle (link lost)"
            await wait_until(pilot, lambda: why in f.log_panel.texts, "the reason in the log",
                             detail=lambda: f.log_panel.texts)
            assert app.screen is f
            sent = [m.command for _peer, m in port.sent if m.get_type() == "COMMAND_LONG"]
            assert not {MODE, ARM, START} & set(sent)
    finally:
        real.stop()


@pytest.mark.parametrize("live", [on_a_slope], indirect=True)
async def test_start_when_arming_is_refused_shows_the_vehicles_reason(live):
    vehicle, real = live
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
        assert not vehicle.vehicle.armed and vehicle.vehicle.mode == Mode.GUIDED


@pytest.mark.parametrize("live", [hovering], indirect=True)
async def test_start_on_an_armed_vehicle_starts_at_once(live):
    vehicle, real = live
    app = GcsApp(real, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        await connect_and_upload(app, pilot, vehicle)
        await wait_until(pilot, lambda: real.snapshot().armed, "the armed snapshot")
        before = len(vehicle.commands)
        await press(app, pilot, "s")
        await wait_until(pilot, lambda: vehicle.flying_mission, "the vehicle in the mission",
                         detail=lambda: app.flight.log_panel.texts)
        assert sent_commands(vehicle, before) == [START] and app.screen is app.flight
