"""The simulated battery that telemetry reports: a 3S pack whose current follows thrust,
its charge integrated on simulated time; its capacity and low/critical thresholds are the
BATT_* parameters (``params_battery``)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.vehicle.settings import BatterySettings
from autopilot.vehicle.vehicle import Vehicle

BATTERY_CAPACITY_MAH = BatterySettings().capacity_mah  # the default BATT_CAPACITY
BATTERY_CELLS = 3
CELL_FULL_V, CELL_EMPTY_V = 4.2, 3.5
HOVER_CURRENT_A, IDLE_CURRENT_A, BASE_CURRENT_A = 8.0, 1.0, 0.3
SAG_OHM = 0.015


class Battery:
    """Charge used by a current that follows thrust, integrated on simulated time.

    The pack's capacity and warning thresholds are the vehicle's
    ``settings.battery`` (the BATT_* parameters, ``params_battery``), read when asked, so
    a BATT_CAPACITY change rescales the remaining charge at once.
    """

    def __init__(self, vehicle: Vehicle | None = None) -> None:
        self._vehicle = vehicle
        self.consumed_mah = 0.0
        self.current_a = BASE_CURRENT_A
        self._t_s: float | None = None

    def update(self, t_s: float, vehicle: Vehicle) -> None:
        """Integrate up to ``t_s`` at the present current, then take the new current."""
        if self._t_s is not None and t_s > self._t_s:
            self.consumed_mah += self.current_a * (t_s - self._t_s) / 3.6
        self._t_s = t_s
        if vehicle.flying:
            u1 = max(float(vehicle.flight.last_u[0]), 0.0)
            frac = u1 / vehicle.flight.hover_thrust_n
            self.current_a = IDLE_CURRENT_A + (HOVER_CURRENT_A - IDLE_CURRENT_A) * frac ** 1.5
        else:
            self.current_a = IDLE_CURRENT_A if vehicle.armed else BASE_CURRENT_A

    @property
    def settings(self) -> BatterySettings:
        """The pack and its thresholds (the vehicle's, or the defaults without one)."""
        return BatterySettings() if self._vehicle is None else self._vehicle.settings.battery

    @property
    def remaining(self) -> float:
        """State of charge, 0..1."""
        capacity = self.settings.capacity_mah
        return min(max(1.0 - self.consumed_mah / capacity, 0.0), 1.0)

    @property
    def charge_state(self) -> int:
        """MAV_BATTERY_CHARGE_STATE: CRITICAL or LOW past a BATT_* threshold, else OK."""
        b, volts = self.settings, self.voltage_v
        left = b.capacity_mah - self.consumed_mah
        if (0 < volts < b.crt_volt_v) or (b.crt_mah > 0 and left < b.crt_mah):
            return mavlink2.MAV_BATTERY_CHARGE_STATE_CRITICAL
        if (0 < volts < b.low_volt_v) or (b.low_mah > 0 and left < b.low_mah):
            return mavlink2.MAV_BATTERY_CHARGE_STATE_LOW
        return mavlink2.MAV_BATTERY_CHARGE_STATE_OK

    @property
    def voltage_v(self) -> float:
        """Pack voltage under load (V)."""
        cell = CELL_EMPTY_V + (CELL_FULL_V - CELL_EMPTY_V) * self.remaining
        return BATTERY_CELLS * cell - SAG_OHM * self.current_a
