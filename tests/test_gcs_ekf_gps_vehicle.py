"""The Vehicle panel's GPS and EKF lines against the real vehicle (in-process: the real
VehicleProtocol, realistic sensing, driven by a VehicleLink over an in-memory pipe):
a hover shows a 3D fix and a healthy filter; SIM_GPS1_ENABLE 0 sent as a PARAM_SET
through the link, the panel shows no GPS and the filter without a position."""

from __future__ import annotations

import pytest

from autopilot.mavlink.sensor_messages import HDOP_X100
from autopilot.vehicle.modes import Mode
from gcs.link.vehicle_link import VehicleLink
from gcs.protocol.nav_health import LEVEL_BAD
from gcs.ui.app import GcsApp
from sim.sensor_params import SensorParams
from tests.support.gcs_app_pilot import MISSIONS, SIZE, START_S, WAIT_S, text_of, wait_until
from tests.support.gcs_fake_links import LiveTransport
from tests.support.gcs_panel_rows import panel_rows
from tests.support.gcs_protocol_vehicle import ProtocolVehicle
from tests.support.sensed_vehicle import hovering

pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop
NAV_CLASSES = {"gps-warning", "gps-bad", "ekf-warning", "ekf-bad"}


async def test_panel_shows_the_real_vehicles_fix_and_filter_then_the_gps_lost():
    real = ProtocolVehicle(hovering(), speedup=5.0)
    link = VehicleLink(transport=LiveTransport(real))
    link.start()
    try:
        app = GcsApp(link, MISSIONS)
        async with app.run_test(size=SIZE) as pilot:
            panel = app.flight.vehicle_panel
            sats = int(SensorParams().gps_satellites)
            healthy_gps = f"3D fix, {sats} sats, hdop {HDOP_X100 / 100:.1f}"

            def healthy() -> bool:
                rows = panel_rows(panel)
                return (rows.get("GPS") == healthy_gps and rows.get("EKF") == "ok"
                        and not panel.classes & NAV_CLASSES)

            # The variances are the filter's test ratios, sample by sample: a report
            # may touch 0.5 now and then in a healthy hover, so wait for an ok one.
            await wait_until(pilot, healthy, f"'GPS {healthy_gps}' and 'EKF ok'",
                             timeout_s=START_S, detail=lambda: text_of(panel))
            assert real.vehicle.armed and real.vehicle.mode == Mode.GUIDED

            off = link.set_param("SIM_GPS1_ENABLE", 0)
            await wait_until(pilot, lambda: off.done, "the vehicle to echo SIM_GPS1_ENABLE")
            assert off.accepted, off.message

            def lost() -> bool:
                rows = panel_rows(panel)
                return (rows.get("GPS") == "No GPS"
                        and rows.get("EKF", "").startswith("bad:")
                        and "no position" in rows.get("EKF", "")
                        and panel.has_class("gps-bad") and panel.has_class("ekf-bad"))

            await wait_until(pilot, lost, "'GPS No GPS' and 'EKF bad: ... no position'",
                             timeout_s=WAIT_S, detail=lambda: text_of(panel))
            snap = link.snapshot()
            assert snap.gps.fix_type == 0 and not snap.gps.stale
            assert snap.ekf.position == "none" and snap.ekf.level == LEVEL_BAD
    finally:
        link.stop()
