"""DroneKit-Python (2.9.2) flies the real `autopilot` process as its documentation's
scripts fly an ArduCopter: connect and wait until ready, wait for ``is_armable``,
GUIDED, arm, ``simple_takeoff``, ``simple_goto`` 10 m north, RTL home and disarm."""

from __future__ import annotations

import math
import time

import pytest

from tests.support.gcs_vehicle import free_udp_port
from tests.support.interop import require_dronekit, start_autopilot, stop

pytestmark = [pytest.mark.interop, pytest.mark.timeout(400)]
M_PER_DEG = 111_111.0


def until(what: str, cond, timeout_s: float) -> None:
    """Wait (wall clock, as DroneKit scripts do) until ``cond()``; fail naming ``what``."""
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"DroneKit: no {what} within {timeout_s} s")
        time.sleep(0.05)


def north_east_m(loc, origin) -> tuple[float, float]:
    return ((loc.lat - origin.lat) * M_PER_DEG,
            (loc.lon - origin.lon) * M_PER_DEG * math.cos(math.radians(origin.lat)))


def test_dronekit_arms_takes_off_goes_to_a_point_and_returns():
    require_dronekit()
    from dronekit import LocationGlobalRelative, VehicleMode, connect

    port = free_udp_port()
    proc = start_autopilot(port, speedup=5.0)
    vehicle = None
    try:
        vehicle = connect(f"udpin:127.0.0.1:{port}", wait_ready=True, timeout=300,
                          heartbeat_timeout=300)
        until("is_armable", lambda: vehicle.is_armable, 120.0)
        assert vehicle.gps_0.fix_type >= 3 and vehicle.ekf_ok
        home = vehicle.location.global_frame
        vehicle.mode = VehicleMode("GUIDED")
        until("GUIDED", lambda: vehicle.mode.name == "GUIDED", 30.0)
        vehicle.armed = True
        until("armed", lambda: vehicle.armed, 30.0)
        vehicle.simple_takeoff(5.0)
        until("95 % of 5 m", lambda: vehicle.location.global_relative_frame.alt >= 4.75,
              120.0)
        target = LocationGlobalRelative(home.lat + 10.0 / M_PER_DEG, home.lon, 5.0)
        vehicle.simple_goto(target)
        until("the point 10 m north", lambda: math.hypot(*north_east_m(
            vehicle.location.global_relative_frame, target)) < 0.5, 120.0)
        assert vehicle.ekf_ok
        vehicle.mode = VehicleMode("RTL")
        until("RTL", lambda: vehicle.mode.name == "RTL", 30.0)
        until("landed and disarmed", lambda: not vehicle.armed, 180.0)
        n, e = north_east_m(vehicle.location.global_frame, home)
        assert math.hypot(n, e) < 1.0                     # home, within the estimate's error
        assert abs(vehicle.location.global_relative_frame.alt) < 0.5
    finally:
        if vehicle is not None:
            vehicle.close()
        assert stop(proc) == 0
