"""The vehicle's behaviour settings (SI units); the MAVLink parameter table maps onto them."""

from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.flight.navigator import NavSettings
from autopilot.vehicle.modes import Mode


@dataclass(frozen=True)
class BatterySettings:
    """The simulated battery's pack and warning thresholds (ArduPilot's BATT_* units).

    ``capacity_mah``: full charge (mAh), the base of the remaining percentage.  A
    threshold of 0 is off.  Below ``low_volt_v`` (V) or with less than ``low_mah``
    (mAh) left the battery reports itself low; below ``crt_volt_v`` / ``crt_mah``
    critical (BATTERY_STATUS charge_state).
    """

    capacity_mah: float = 5000.0
    low_volt_v: float = 10.5
    crt_volt_v: float = 0.0
    low_mah: float = 0.0
    crt_mah: float = 0.0


@dataclass(frozen=True)
class VehicleSettings:
    """Behaviour settings (SI units).

    ``fs_gcs_enable``: 0 off; otherwise ArduCopter's FS_GCS_ENABLE values, where 4
    (SmartRTL or Land) and 5 (Land) land, 6 (Auto DO_LAND_START or RTL) flies the plan's
    landing sequence (AUTO_RTL; RTL without one) and every other value returns to launch.
    ``arming_check``: 0 skips the pre-arm checks of the vehicle's state (landed, still,
    level), as ArduPilot's ARMING_CHECK 0; the mode checks stay.
    ``cruise_speed_m_s`` and ``acceptance_radius_m`` apply to plans that set none.
    ``rtl_loiter_s``: RTL holds this long above its destination before it descends
    (ArduCopter's RTL_LOIT_TIME, whose default is 5 s; 0 here, so RTL lands at once).
    ``fs_ekf_thresh``, ``fs_ekf_action``: the EKF failsafe (``vehicle.ekf_check``;
    ArduCopter's FS_EKF_THRESH, 0 off, and FS_EKF_ACTION: 0 report only, 1 and 3 land,
    2 ALT_HOLD, which here lands too: without a position there is nothing to hold).
    """

    cruise_speed_m_s: float = 1.0
    acceptance_radius_m: float = 0.2
    climb_speed_m_s: float = 1.0
    descent_speed_m_s: float = 0.5
    rtl_alt_m: float = 5.0
    rtl_loiter_s: float = 0.0
    fs_gcs_enable: int = 1
    fs_gcs_timeout_s: float = 5.0
    disarm_delay_s: float = 10.0
    target_timeout_s: float = 1.0
    arming_check: int = 1
    fs_ekf_thresh: float = 0.8
    fs_ekf_action: int = 1
    battery: BatterySettings = field(default_factory=BatterySettings)

    @property
    def nav(self) -> NavSettings:
        """The navigator's settings."""
        return NavSettings(climb_speed_m_s=self.climb_speed_m_s,
                           descent_speed_m_s=self.descent_speed_m_s,
                           rtl_alt_m=self.rtl_alt_m, rtl_loiter_s=self.rtl_loiter_s)

    @property
    def gcs_failsafe_action(self) -> Mode:
        """The mode the GCS failsafe switches to."""
        if self.fs_gcs_enable in (4, 5):
            return Mode.LAND
        return Mode.AUTO_RTL if self.fs_gcs_enable == 6 else Mode.RTL
