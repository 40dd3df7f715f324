"""ArduPilot's BATT_* parameters onto the simulated battery (``VehicleSettings.battery``).

Units are ArduPilot's (mAh, V, s).  BATT_CAPACITY is the pack the remaining percentage
of SYS_STATUS and BATTERY_STATUS counts from; BATT_LOW_VOLT / BATT_LOW_MAH and
BATT_CRT_VOLT / BATT_CRT_MAH (0 off) set BATTERY_STATUS's charge_state LOW / CRITICAL
(``battery.Battery``).  BATT_MONITOR is 4 ("Analog Voltage and Current", what the
model reports) and takes no other value; ArduCopter's default is 0, no monitor, and
QGroundControl's power and safety pages hide the battery settings then.  The failsafe
actions (BATT_FS_LOW_ACT, BATT_FS_CRT_ACT), BATT_ARM_VOLT / BATT_ARM_MAH and
BATT_LOW_TIMER are stored only: this vehicle has no battery failsafe or arming check
yet.  Defaults: ArduCopter's (LOW_VOLT 10.5 V, the rest 0, LOW_TIMER 10 s) except the
capacity, the simulated 3S pack's 5000 mAh (ArduPilot's default is 3300 mAh).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.mavlink.param_spec import ParamSpec
from autopilot.vehicle.settings import BatterySettings
from autopilot.vehicle.vehicle import Vehicle

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT8 = mavlink2.MAV_PARAM_TYPE_INT8
INT32 = mavlink2.MAV_PARAM_TYPE_INT32

BATT_MONITOR_ANALOG_VOLT_CURR = 4
FIELDS: Mapping[str, str] = {
    "BATT_CAPACITY": "capacity_mah",
    "BATT_LOW_VOLT": "low_volt_v",
    "BATT_CRT_VOLT": "crt_volt_v",
    "BATT_LOW_MAH": "low_mah",
    "BATT_CRT_MAH": "crt_mah",
}
"""Parameter -> ``BatterySettings`` field (same units)."""
FS_ACTIONS = "0 none, 1 land, 2 RTL, 3 SmartRTL or RTL, 4 SmartRTL or land, 5 terminate"


def specs(battery: BatterySettings | None = None) -> list[ParamSpec]:
    """The BATT_* table; defaults from ``battery`` (the vehicle's settings)."""
    b = battery or BatterySettings()
    return [
        ParamSpec("BATT_MONITOR", INT8, BATT_MONITOR_ANALOG_VOLT_CURR,
                  BATT_MONITOR_ANALOG_VOLT_CURR, BATT_MONITOR_ANALOG_VOLT_CURR,
                  "battery monitor: 4 analog voltage and current (fixed)"),
        ParamSpec("BATT_CAPACITY", INT32, float(round(b.capacity_mah)), 50.0, 1_000_000.0,
                  "full pack capacity, mAh (remaining % counts from it)"),
        ParamSpec("BATT_LOW_VOLT", REAL32, b.low_volt_v, 0.0, 100.0,
                  "low battery below this voltage, V (0 off)"),
        ParamSpec("BATT_CRT_VOLT", REAL32, b.crt_volt_v, 0.0, 100.0,
                  "critical battery below this voltage, V (0 off)"),
        ParamSpec("BATT_LOW_MAH", REAL32, b.low_mah, 0.0, 1_000_000.0,
                  "low battery below this charge left, mAh (0 off)"),
        ParamSpec("BATT_CRT_MAH", REAL32, b.crt_mah, 0.0, 1_000_000.0,
                  "critical battery below this charge left, mAh (0 off)"),
        ParamSpec("BATT_FS_LOW_ACT", INT8, 0.0, 0.0, 6.0,
                  f"low battery failsafe action: {FS_ACTIONS} (stored only)"),
        ParamSpec("BATT_FS_CRT_ACT", INT8, 0.0, 0.0, 6.0,
                  f"critical battery failsafe action: {FS_ACTIONS} (stored only)"),
        ParamSpec("BATT_ARM_VOLT", REAL32, 0.0, 0.0, 100.0,
                  "voltage needed to arm, V, 0 any (stored only)"),
        ParamSpec("BATT_ARM_MAH", REAL32, 0.0, 0.0, 1_000_000.0,
                  "charge needed to arm, mAh, 0 any (stored only)"),
        ParamSpec("BATT_LOW_TIMER", INT8, 10.0, 0.0, 120.0,
                  "low-voltage time before the failsafe, s (stored only)"),
    ]


NAMES = frozenset(s.name for s in specs())


def apply(vehicle: Vehicle, name: str, value: float) -> bool:
    """True if ``name`` is a BATT_* parameter; carries the mapped ones into the vehicle."""
    if name not in NAMES:
        return False
    if name in FIELDS:
        battery = replace(vehicle.settings.battery, **{FIELDS[name]: float(value)})
        vehicle.apply_settings(replace(vehicle.settings, battery=battery))
    return True
