"""Telemetry messages built from the vehicle's state (I/O-free, no clock).

``Telemetry.build(name)`` returns the stream message ``name`` (a StreamScheduler name)
for the vehicle as it is now, or None if it cannot build it.  Timestamps are the
vehicle's simulated time since start; SYSTEM_TIME's UNIX time is ``unix_start_s`` plus
simulated time.  Global positions come from the local position and home
(``autopilot.mission.geo``).  SERVO_OUTPUT_RAW follows ArduPilot's tri frame: outputs 1, 2 and 4
are the front-right, front-left and tail motors (PWM 1000 + 1000 * speed / max speed),
output 7 the tail servo (1500 +/- 500 over the servo's range); the other outputs are
0 until a mission's DO_SET_SERVO sets them (``vehicle.servo_pwm``).  The battery is
``autopilot.mavlink.battery.Battery``.

While the vehicle boots (``vehicle.booting``: its flight kernels load, or its filter has
not yet fused its first GPS fix), HEARTBEAT says ``MAV_STATE_BOOT``, EKF_STATUS_REPORT
has only ``EKF_UNINITIALIZED`` set and LOCAL_POSITION_NED is not sent (ArduPilot sends
none before its EKF has an origin).

What each message carries, and why (ArduPilot's EKF_STATUS_REPORT, RC_CHANNELS,
VIBRATION, PROTOCOL_VERSION and FENCE_STATUS conventions; with realistic sensing the
estimate and the sensor models, ``sensor_messages``), is in docs/vehicle/messages.md.
"""

from __future__ import annotations

import math

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.flight.filter_health import WITH_GPS, filter_health
from autopilot.mavlink.battery import BATTERY_CELLS, Battery
from autopilot.mavlink.extra_messages import ProtocolVersionMessage
from autopilot.mavlink.mission_bridge import MissionBridge
from autopilot.mavlink.sensor_messages import (
    gps_raw_int_sensed,
    raw_imu,
    scaled_pressure,
    simstate,
    vibration_levels,
)
from autopilot.mavlink.vehicle_identity import (
    CAPABILITIES,
    CONTROL_BITS,
    FLIGHT_SW_VERSION,
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_TYPE_TRICOPTER,
    MAVLINK_MAX_VERSION,
    MAVLINK_MIN_VERSION,
    MAVLINK_VERSION,
    SENSORS,
)
from autopilot.mission.geo import deg_to_e7, local_to_global
from autopilot.mission.model import Home
from autopilot.vehicle.mission import MissionState
from autopilot.vehicle.modes import MISSION_MODES
from autopilot.vehicle.vehicle import Vehicle
from sim.params import P_SERVO_LIM, P_WMAX

Message = mavlink2.MAVLink_message

UINT16_MAX = 65535
INT16_MAX = 32767

EKF_VARIANCES = (0.03, 0.02, 0.04, 0.02)
"""Velocity, horizontal and vertical position and compass "variances" (ArduPilot sends
innovation test ratios: below 0.5 is good, FS_EKF_THRESH 0.8 the failsafe)."""

RC_IDLE_PWM = (1500, 1500, 1000, 1500, 1800, 1000, 1000, 1800)
"""ArduPilot SITL's RC input with no transmitter (us): roll, pitch, throttle, yaw, 5-8."""
RC_CHANNELS_MAX = 18
RSSI_UNKNOWN = 255

VIBE_FLOOR_M_S2 = (0.02, 0.02, 0.03)
"""Ideal sensing's VIBRATION x, y, z on the ground, motors stopped (sensor noise), m/s/s."""
VIBE_IDLE_M_S2 = (0.3, 0.3, 0.5)
"""Added with the motors at their armed idle, m/s/s."""
VIBE_HOVER_M_S2 = (1.5, 1.5, 2.5)
"""Added in flight at hover thrust (scales with thrust / hover thrust, up to 2x), m/s/s."""


def heading_cdeg(yaw_rad: float) -> int:
    """Heading 0..35999 cdeg from a yaw in rad."""
    return int(round(math.degrees(yaw_rad) * 100.0)) % 36000


def _i32(v: float) -> int:
    return int(max(min(round(v), 2**31 - 1), -(2**31)))


def _i16(v: float) -> int:
    return int(max(min(round(v), 32767), -32768))


class Telemetry:
    """Builds the vehicle's telemetry messages (see the module docstring).

    ``mission`` numbers the vehicle's plan in MAVLink seqs (MISSION_CURRENT).
    """

    def __init__(self, vehicle: Vehicle, home: Home, sysid: int = 1, compid: int = 1,
                 unix_start_s: float = 0.0, mission: MissionBridge | None = None) -> None:
        self.vehicle = vehicle
        self.home = home
        self.mission = mission or MissionBridge(vehicle)
        self.sysid, self.compid = sysid, compid
        self.unix_start_s = unix_start_s
        self.battery = Battery(vehicle)
        self._global_key: tuple[float, float, float, Home] | None = None
        self._global_value = (0, 0, 0, 0)
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._builders = {
            "HEARTBEAT": self.heartbeat, "SYS_STATUS": self.sys_status,
            "SYSTEM_TIME": self.system_time, "ATTITUDE": self.attitude,
            "ATTITUDE_QUATERNION": self.attitude_quaternion,
            "LOCAL_POSITION_NED": self.local_position_ned,
            "GLOBAL_POSITION_INT": self.global_position_int, "GPS_RAW_INT": self.gps_raw_int,
            "VFR_HUD": self.vfr_hud, "BATTERY_STATUS": self.battery_status,
            "EXTENDED_SYS_STATE": self.extended_sys_state,
            "HOME_POSITION": self.home_position, "MISSION_CURRENT": self.mission_current,
            "POSITION_TARGET_LOCAL_NED": self.position_target_local_ned,
            "SERVO_OUTPUT_RAW": self.servo_output_raw,
            "EKF_STATUS_REPORT": self.ekf_status_report, "VIBRATION": self.vibration,
            "RC_CHANNELS": self.rc_channels,
            "FENCE_STATUS": self.fence_status,
            "RAW_IMU": self.raw_imu, "SCALED_PRESSURE": self.scaled_pressure,
            "SIMSTATE": self.simstate,
            "AUTOPILOT_VERSION": self.autopilot_version,
            "PROTOCOL_VERSION": self.protocol_version,
        }

    @property
    def names(self) -> tuple[str, ...]:
        """Messages this builder can make (streams plus on-request ones)."""
        return tuple(self._builders)

    def build(self, name: str) -> Message | None:
        """The message ``name`` for the vehicle now, or None if unknown."""
        builder = self._builders.get(name)
        return None if builder is None else builder()

    # -- time -----------------------------------------------------------------------

    @property
    def time_boot_ms(self) -> int:
        return int(round(self.vehicle.t_s * 1000.0)) & 0xFFFFFFFF

    @property
    def time_usec(self) -> int:
        return int(round(self.vehicle.t_s * 1e6))

    # -- messages -------------------------------------------------------------------

    def heartbeat(self) -> Message:
        v = self.vehicle
        base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if v.armed:
            base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        if v.booting:
            status = mavlink2.MAV_STATE_BOOT
        elif v.flying and v.gcs_failsafe:
            status = mavlink2.MAV_STATE_CRITICAL
        elif v.flying:
            status = mavlink2.MAV_STATE_ACTIVE
        else:
            status = mavlink2.MAV_STATE_STANDBY
        return self.mav.heartbeat_encode(MAV_TYPE_TRICOPTER, MAV_AUTOPILOT_ARDUPILOTMEGA, base,
                                         int(v.mode), status, 3)

    def sys_status(self) -> Message:
        v = self.vehicle
        enabled = SENSORS if v.armed else SENSORS & ~CONTROL_BITS
        health = SENSORS | mavlink2.MAV_SYS_STATUS_GEOFENCE  # no fence, never breached
        if not v.armed and v.prearm_failure():
            health &= ~mavlink2.MAV_SYS_STATUS_PREARM_CHECK
        b = self.battery
        return self.mav.sys_status_encode(
            SENSORS, enabled, health, 100, int(round(b.voltage_v * 1000)),
            int(round(b.current_a * 100)), int(round(b.remaining * 100)), 0, 0, 0, 0, 0, 0)

    def system_time(self) -> Message:
        unix_us = int(round((self.unix_start_s + self.vehicle.t_s) * 1e6))
        return self.mav.system_time_encode(unix_us, self.time_boot_ms)

    def attitude(self) -> Message:
        f = self.vehicle.flight
        roll, pitch, yaw = f.est_euler_rad
        p, q, r = f.est_body_rates_rad_s
        return self.mav.attitude_encode(self.time_boot_ms, roll, pitch, yaw, p, q, r)

    def attitude_quaternion(self) -> Message:
        f = self.vehicle.flight
        w, x, y, z = f.est_quaternion
        p, q, r = f.est_body_rates_rad_s
        return self.mav.attitude_quaternion_encode(self.time_boot_ms, w, x, y, z, p, q, r)

    def local_position_ned(self) -> Message | None:
        if self.vehicle.booting:
            return None  # as ArduPilot: no local position before the EKF has its origin
        f = self.vehicle.flight
        x, y, z = f.est_pos_ned.tolist()
        vx, vy, vz = f.est_vel_ned.tolist()
        return self.mav.local_position_ned_encode(self.time_boot_ms, x, y, z, vx, vy, vz)

    def _global(self) -> tuple[int, int, int, int]:
        """(lat degE7, lon degE7, alt mm AMSL, relative alt mm) of the vehicle.

        Kept for the last position and home (GPS_RAW_INT's slots are GLOBAL_POSITION_INT's
        too): the geodesy is the dearest part of either message."""
        n, e, d = self.vehicle.flight.est_pos_ned.tolist()
        key = (n, e, d, self.home)
        if key != self._global_key:
            lat, lon = local_to_global(n, e, self.home)
            self._global_key = key
            self._global_value = (deg_to_e7(lat), deg_to_e7(lon),
                                  _i32((self.home.alt_m - d) * 1000.0), _i32(-d * 1000.0))
        return self._global_value

    def global_position_int(self) -> Message:
        f = self.vehicle.flight
        lat, lon, alt, rel = self._global()
        vx, vy, vz = f.est_vel_ned.tolist()
        return self.mav.global_position_int_encode(
            self.time_boot_ms, lat, lon, alt, rel, _i16(vx * 100), _i16(vy * 100),
            _i16(vz * 100), heading_cdeg(f.est_euler_rad[2]))

    def gps_raw_int(self) -> Message:
        f = self.vehicle.flight
        if f.sensing is not None:
            return gps_raw_int_sensed(self.mav, self.time_usec, f.sensing, self.home)
        lat, lon, alt, _rel = self._global()
        vn, ve, _vd = f.vel_ned.tolist()
        speed = math.hypot(vn, ve)
        cog = heading_cdeg(math.atan2(ve, vn)) if speed > 0.05 else UINT16_MAX
        return self.mav.gps_raw_int_encode(
            self.time_usec, mavlink2.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120,
            int(round(speed * 100)), cog, 12, alt, 300, 500, 100, 0, 0)

    def vfr_hud(self) -> Message:
        v = self.vehicle
        f = v.flight
        vel = f.est_vel_ned
        wind = np.asarray(f.params.environment.wind_ned_m_s, dtype=float)
        air = float(np.linalg.norm((vel - wind)[0:2]))
        ground = float(np.linalg.norm(vel[0:2]))
        throttle = 0
        if v.flying:
            frac = float(f.last_u[0]) / f.params.limits.thrust_max_n
            throttle = int(round(min(max(frac, 0.0), 1.0) * 100))
        heading = int(math.degrees(f.est_euler_rad[2]) % 360.0) % 360
        return self.mav.vfr_hud_encode(air, ground, heading, throttle,
                                       self.home.alt_m - float(f.est_pos_ned[2]),
                                       float(-vel[2]))

    def battery_status(self) -> Message:
        b = self.battery
        cell_mv = int(round(b.voltage_v / BATTERY_CELLS * 1000))
        cells = [cell_mv] * BATTERY_CELLS + [UINT16_MAX] * (10 - BATTERY_CELLS)
        return self.mav.battery_status_encode(
            0, mavlink2.MAV_BATTERY_FUNCTION_ALL, mavlink2.MAV_BATTERY_TYPE_LIPO, INT16_MAX,
            cells, int(round(b.current_a * 100)), int(round(b.consumed_mah)), -1,
            int(round(b.remaining * 100)), 0, b.charge_state)

    def extended_sys_state(self) -> Message:
        return self.mav.extended_sys_state_encode(mavlink2.MAV_VTOL_STATE_UNDEFINED,
                                                  int(self.vehicle.landed_state))

    def home_position(self) -> Message:
        h = self.home
        return self.mav.home_position_encode(
            deg_to_e7(h.lat_deg), deg_to_e7(h.lon_deg), _i32(h.alt_m * 1000.0), 0.0, 0.0, 0.0,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, self.time_usec)

    def mission_current_fields(self) -> tuple[int, int, int, int]:
        """(seq, total, mission_state, mission_mode) as MISSION_CURRENT carries them."""
        v = self.vehicle
        state = MissionState.NO_MISSION if v.plan is None else v.mission_state
        mode = 1 if v.mode in MISSION_MODES else 2  # AUTO_RTL flies the mission too
        return self.mission.current_seq, self.mission.total, int(state), mode

    def mission_current(self) -> Message:
        return self.mav.mission_current_encode(*self.mission_current_fields())

    def position_target_local_ned(self) -> Message:
        r = self.vehicle.last_ref
        return self.mav.position_target_local_ned_encode(
            self.time_boot_ms, mavlink2.MAV_FRAME_LOCAL_NED, 0, *r[0:11].tolist())

    def servo_output_raw(self) -> Message:
        v = self.vehicle
        f = v.flight
        motors = [1000, 1000, 1000]
        servo = 1500
        if v.flying:
            rotors, tilt = f.actuator_outputs()
            w_max, tilt_max = float(f.pp[P_WMAX]), float(f.pp[P_SERVO_LIM])
            motors = [1000 + int(round(1000 * min(max(w / w_max, 0.0), 1.0)))
                      for w in rotors.tolist()]
            servo = 1500 + int(round(500 * min(max(tilt / tilt_max, -1.0), 1.0)))
        elif v.armed:
            motors = [1100, 1100, 1100]  # spin-when-armed idle
        out = [0] * 16
        for channel, pwm in v.servo_pwm.items():
            out[channel - 1] = pwm
        out[0], out[1], out[3], out[6] = motors[0], motors[1], motors[2], servo
        return self.mav.servo_output_raw_encode(self.time_usec & 0xFFFFFFFF, 0, *out)

    def ekf_status_report(self) -> Message:
        if self.vehicle.booting:
            return self.mav.ekf_status_report_encode(mavlink2.EKF_UNINITIALIZED, 0.0, 0.0,
                                                     0.0, 0.0, 0.0, 0.0)
        if self.vehicle.flight.sensing is not None:
            h = filter_health(self.vehicle.flight.sensing)
            return self.mav.ekf_status_report_encode(h.flags, h.velocity, h.pos_horiz,
                                                     h.pos_vert, h.compass, 0.0, 0.0)
        vel, pos_h, pos_v, compass = EKF_VARIANCES
        return self.mav.ekf_status_report_encode(WITH_GPS, vel, pos_h, pos_v, compass,
                                                 0.0, 0.0)

    def raw_imu(self) -> Message | None:
        s = self.vehicle.flight.sensing
        return None if s is None else raw_imu(self.mav, self.time_usec, s)

    def scaled_pressure(self) -> Message | None:
        s = self.vehicle.flight.sensing
        return None if s is None else scaled_pressure(self.mav, self.time_boot_ms, s,
                                                      self.home)

    def simstate(self) -> Message | None:
        f = self.vehicle.flight
        if f.sensing is None:
            return None
        return simstate(self.mav, f.euler_rad, f.sensing.true_specific_force(),
                        f.body_rates_rad_s, tuple(f.pos_ned.tolist()), self.home)

    def rc_channels(self) -> Message:
        unused = [UINT16_MAX] * (RC_CHANNELS_MAX - len(RC_IDLE_PWM))
        return self.mav.rc_channels_encode(self.time_boot_ms, len(RC_IDLE_PWM), *RC_IDLE_PWM,
                                           *unused, RSSI_UNKNOWN)

    def fence_status(self) -> Message | None:
        """FENCE_STATUS while FENCE_ENABLE is on (None otherwise, as ArduPilot): breached
        now, breach count, type of the breach (FENCE_BREACH) and boot time (ms) it began."""
        v = self.vehicle
        if not v.fence_settings.enable:
            return None
        m = v.fence_monitor
        breach_ms = int(round(m.last_breach_s * 1000.0)) & 0xFFFFFFFF
        return self.mav.fence_status_encode(int(m.breached != 0), m.count, m.breach_type,
                                            breach_ms)

    def vibration_levels(self) -> tuple[float, float, float]:
        """VIBRATION x, y, z (m/s/s): with realistic sensing the accelerometer model's
        (``sensor_messages``); else the floor plus idle or thrust-scaled flight levels."""
        v = self.vehicle
        if v.flight.sensing is not None:
            return vibration_levels(v.flight.sensing)
        levels, scale = VIBE_IDLE_M_S2, (1.0 if v.armed else 0.0)
        if v.flying:
            u1 = max(float(v.flight.last_u[0]), 0.0)
            levels, scale = VIBE_HOVER_M_S2, min(u1 / v.flight.hover_thrust_n, 2.0)
        x, y, z = (f + scale * e for f, e in zip(VIBE_FLOOR_M_S2, levels, strict=True))
        return x, y, z

    def vibration(self) -> Message:
        return self.mav.vibration_encode(self.time_usec, *self.vibration_levels(), 0, 0, 0)

    def protocol_version(self) -> Message:
        return ProtocolVersionMessage(MAVLINK_VERSION, MAVLINK_MIN_VERSION, MAVLINK_MAX_VERSION)

    def autopilot_version(self) -> Message:
        uid = 0x7A1C0000 + self.sysid
        return self.mav.autopilot_version_encode(
            CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, uid)

    # -- events ---------------------------------------------------------------------

    def statustext(self, text: str, severity: int, chunk_id: int) -> list[Message]:
        """STATUSTEXT messages for ``text``; longer than 50 bytes it is sent in chunks
        sharing ``chunk_id`` (MAVLink 2 STATUSTEXT id/chunk_seq)."""
        data = text.encode("ascii", errors="replace")
        if len(data) <= 50:
            return [self.mav.statustext_encode(severity, data)]
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)]
        if len(chunks[-1]) == 50:
            chunks.append(b"")
        return [self.mav.statustext_encode(severity, c, chunk_id, k)
                for k, c in enumerate(chunks)]

    def mission_item_reached(self, step: int) -> Message:
        """MISSION_ITEM_REACHED for plan step ``step`` (sent with its seq)."""
        return self.mav.mission_item_reached_encode(self.mission.seq_of(step))

