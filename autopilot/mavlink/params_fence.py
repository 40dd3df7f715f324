"""The FENCE_* and RALLY_* parameters (ArduCopter's names, units and defaults).

- FENCE_ENABLE 0/1 (default 0); FENCE_TYPE bitmask: 1 altitude max, 2 circle of
  FENCE_RADIUS around home, 4 the uploaded polygons and circles (default 7);
  FENCE_ACTION 0 report only, 1 RTL or land, 2 always land, 3 SmartRTL or RTL or land
  (flies RTL), 4 brake or land and 5 SmartRTL or land (both land) (default 1).
- FENCE_ALT_MAX (m above home, default 100), FENCE_RADIUS (m, default 300),
  FENCE_MARGIN (m, default 2: how far below FENCE_ALT_MAX an RTL stays).
- RALLY_LIMIT_KM (km, default 0.3, 0 no limit), RALLY_INCL_HOME 0/1 (default 1): which
  of the rally points or home an RTL goes to (``autopilot.mission.areas.rtl_destination``).

The ranges are wider than ArduPilot's documented ones (FENCE_ALT_MAX from 10 m,
FENCE_RADIUS from 30 m) so that a small simulated field can be fenced; ArduPilot does
not enforce those either.  ``fence_param_specs`` declares them with the vehicle's
settings as defaults; ``apply_fence_param`` carries one change into the vehicle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import ParamSpec
from autopilot.mission.areas import FenceSettings, RallySettings
from autopilot.vehicle.vehicle import Vehicle

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8

# parameter -> FenceSettings / RallySettings field
FENCE_PARAMS: Mapping[str, str] = {
    "FENCE_ENABLE": "enable", "FENCE_TYPE": "types", "FENCE_ACTION": "action",
    "FENCE_ALT_MAX": "alt_max_m", "FENCE_RADIUS": "radius_m", "FENCE_MARGIN": "margin_m",
}
RALLY_PARAMS: Mapping[str, str] = {
    "RALLY_LIMIT_KM": "limit_km", "RALLY_INCL_HOME": "include_home",
}


def fence_param_specs(fence: FenceSettings | None = None,
                      rally: RallySettings | None = None) -> tuple[ParamSpec, ...]:
    """The FENCE_* and RALLY_* parameters, defaults from the given settings."""
    f = fence or FenceSettings()
    r = rally or RallySettings()
    return (
        ParamSpec("FENCE_ENABLE", INT8, float(f.enable), 0, 1, "geofence: 0 off, 1 on"),
        ParamSpec("FENCE_TYPE", INT8, float(f.types), 0, 7,
                  "fence types (bitmask): 1 altitude max, 2 circle around home, "
                  "4 polygons and uploaded circles"),
        ParamSpec("FENCE_ACTION", INT8, float(f.action), 0, 5,
                  "breach action: 0 report only, 1 RTL or land, 2 land, 3 SmartRTL or RTL "
                  "(RTL), 4 brake or land (land), 5 SmartRTL or land (land)"),
        ParamSpec("FENCE_ALT_MAX", REAL32, float(f.alt_max_m), 1.0, 1000.0,
                  "altitude fence ceiling above home, m"),
        ParamSpec("FENCE_RADIUS", REAL32, float(f.radius_m), 1.0, 10000.0,
                  "circle fence radius around home, m"),
        ParamSpec("FENCE_MARGIN", REAL32, float(f.margin_m), 0.0, 100.0,
                  "distance RTL keeps below the altitude ceiling, m"),
        ParamSpec("RALLY_LIMIT_KM", REAL32, float(r.limit_km), 0.0, 100.0,
                  "rally point beyond this distance: home instead if nearer, km (0 no limit)"),
        ParamSpec("RALLY_INCL_HOME", INT8, float(int(r.include_home)), 0, 1,
                  "RTL may choose home when nearer than every rally point: 0 no, 1 yes"),
    )


def apply_fence_param(vehicle: Vehicle, name: str, value: float) -> bool:
    """Carry FENCE_* / RALLY_* ``name`` = ``value`` into the vehicle; False if ``name``
    is not one of them.  Raises ValueError for a non-finite value."""
    if name not in FENCE_PARAMS and name not in RALLY_PARAMS:
        return False
    if not math.isfinite(value):
        raise ValueError(f"{name}: value must be finite")
    if name in FENCE_PARAMS:
        field = FENCE_PARAMS[name]
        current = getattr(vehicle.fence_settings, field)
        new = int(value) if isinstance(current, int) else float(value)
        vehicle.apply_fence_settings(fence=replace(vehicle.fence_settings, **{field: new}))
    else:
        field = RALLY_PARAMS[name]
        new = bool(value) if field == "include_home" else float(value)
        vehicle.apply_fence_settings(rally=replace(vehicle.rally_settings, **{field: new}))
    return True
