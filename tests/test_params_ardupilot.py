"""ArduPilot-compatible parameters: what QGroundControl's APM pages read, the battery,
the attitude shaping and SYSID_THISMAV / MAV_SYSID, through the parameter protocol on
fake time (no sockets)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from autopilot.cli.run_app import build_app
from autopilot.cli.run_options import build_parser, given_params
from autopilot.control.layout import (
    C_G,
    C_GROUND_IDLE,
    C_LEASH_XY,
    C_MASS,
    C_TILT_ACC_MAX,
    C_TILT_RATE_MAX,
    C_TILT_TC,
)
from autopilot.flight.closed_loop import LOG_U
from autopilot.flight.flight import Flight
from autopilot.flight.reference import HoldSegment
from autopilot.mavlink.param_server import ParamServer
from autopilot.mavlink.param_spec import is_integer_type
from autopilot.mavlink.params_shaping import RATE_NO_LIMIT_RAD_S
from autopilot.mavlink.params_table import apply_param, param_specs
from autopilot.mavlink.telemetry import Telemetry
from autopilot.mission.model import Home
from autopilot.vehicle.vehicle import Vehicle

M = mavlink2
GCS = M.MAVLink(None, srcSystem=255, srcComponent=190)
RX = M.MAVLink(None, srcSystem=9, srcComponent=9)

# What QGroundControl's ArduPilot plugin reads, with the value each must have: the
# ArduCopter default, or (marked) the value a calibrated vehicle has so that the setup
# checks pass.  Written from QGroundControl's APM components and pages: the radio
# component (RCMAP_*, RCn_MIN/MAX/TRIM), its radio calibration (RCn_REVERSED) and RC
# mapping (RCn_OPTION), the sensors component and sensor params page (COMPASS_*,
# INS_ACCOFFS_*, AHRS_ORIENTATION), the airframe component (FRAME_CLASS, FRAME_TYPE),
# the flight modes summary (FLTMODE1..6), the power and safety summaries (BATT_*,
# FS_THR_ENABLE, FS_OPTIONS, FS_THR_VALUE); values from ArduCopter's parameter tables.
CALIBRATED = "setup"
QGC_REQUIRED: dict[str, float] = {
    "RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4,
    **{f"RC{ch}_MIN": 1000 for ch in range(1, 9)},        # setup (default 1100)
    **{f"RC{ch}_MAX": 2000 for ch in range(1, 9)},        # setup (default 1900)
    **{f"RC{ch}_TRIM": 1000 if ch == 3 else 1500 for ch in range(1, 9)},
    **{f"RC{ch}_REVERSED": 0 for ch in range(1, 9)},
    **{f"RC{ch}_OPTION": 0 for ch in range(1, 9)},
    "RC1_DZ": 20, "RC2_DZ": 20, "RC3_DZ": 30, "RC4_DZ": 20,
    "COMPASS_USE": 1, "COMPASS_USE2": 1, "COMPASS_USE3": 1,
    "COMPASS_ORIENT": 0, "COMPASS_ORIENT2": 0, "COMPASS_ORIENT3": 0,
    "COMPASS_EXTERNAL": 0, "COMPASS_EXTERN2": 0, "COMPASS_EXTERN3": 0,
    "COMPASS_ENABLE": 1, "COMPASS_PRIMARY": 0, "COMPASS_DEC": 0.0,
    "AHRS_ORIENTATION": 0,
    **{f"INS_ACCSCAL_{a}": 1.0 for a in "XYZ"},
    **{f"INS_GYROFFS_{a}": 0.0 for a in "XYZ"},
    "FRAME_CLASS": 7,                                      # Tri (ArduCopter default 0)
    "FRAME_TYPE": 1,
    **{f"FLTMODE{i}": 0 for i in range(1, 7)}, "FLTMODE_CH": 5,
    "FS_THR_ENABLE": 1, "FS_THR_VALUE": 975, "FS_OPTIONS": 16,
    "BATT_MONITOR": 4,                                     # setup (default 0, none)
    "BATT_CAPACITY": 5000,                                 # the pack (default 3300)
    "BATT_LOW_VOLT": 10.5, "BATT_CRT_VOLT": 0.0, "BATT_LOW_MAH": 0.0, "BATT_CRT_MAH": 0.0,
    "BATT_FS_LOW_ACT": 0, "BATT_FS_CRT_ACT": 0, "BATT_ARM_VOLT": 0.0, "BATT_ARM_MAH": 0.0,
    "SYSID_THISMAV": 1, "MAV_SYSID": 1,
    "ATC_INPUT_TC": 0.15,
    # already in the table before: read by the safety page
    "FS_GCS_ENABLE": 1, "RTL_ALT": 500, "LAND_SPEED": 50, "ARMING_CHECK": 1,
    "RTL_LOIT_TIME": 0,                                    # ArduCopter 5000 ms; no hold here
    "RTL_ALT_FINAL": 0,                                    # RTL lands (fixed)
}
NONZERO = [f"COMPASS_DEV_ID{k}" for k in ("", "2", "3")] + [
    f"COMPASS_OFS{k}_{a}" for k in ("", "2", "3") for a in "XYZ"] + [
    f"INS_ACCOFFS_{a}" for a in "XYZ"] + [f"INS_ACC2OFFS_{a}" for a in "XYZ"]
"""Present, non-zero (as after a calibration), any value."""


class Rig:
    """A vehicle, its parameter server (changes applied as ``autopilot run`` does) and
    its telemetry, on fake time."""

    def __init__(self, sysid: int = 1) -> None:
        self.vehicle = Vehicle(Flight(), Home())
        f = self.vehicle.flight
        self.specs = param_specs(f.gains, f.controller, self.vehicle.settings, sysid=sysid,
                                 control=f.settings)
        self.server = ParamServer(self.specs, on_change=self._changed, sysid=sysid)
        self.telemetry = Telemetry(self.vehicle, Home(), sysid)
        self.now = 0.0

    def _changed(self, name: str, value: float) -> None:
        apply_param(self.vehicle, name, value, self.server.values)

    def send(self, msg) -> list:
        (decoded,) = RX.parse_buffer(msg.pack(GCS))
        self.now += 0.01
        return self.server.handle(decoded, self.now)

    def set(self, name: str, value: float) -> list:
        return self.send(GCS.param_set_encode(self.server.sysid, 1, name.encode(), value,
                                              M.MAV_PARAM_TYPE_REAL32))


def values_of(replies, kind: str = "PARAM_VALUE") -> dict[str, float]:
    return {m.param_id: m.param_value for m in replies if m.get_type() == kind}


@pytest.fixture(scope="module")
def rig() -> Rig:
    return Rig()


def test_qgc_parameters_are_present_with_ardupilot_defaults(rig):
    table = {s.name: s for s in rig.specs}
    missing = sorted(set(QGC_REQUIRED) - set(table))
    assert not missing, missing
    for name, want in QGC_REQUIRED.items():
        assert table[name].default == pytest.approx(want), name
    for name in NONZERO:
        assert table[name].default != 0.0, name
    # integer settings travel as ArduPilot's integer types, offsets as floats
    for name in ("RCMAP_ROLL", "RC1_MIN", "COMPASS_DEV_ID", "FRAME_CLASS", "FS_OPTIONS",
                 "BATT_CAPACITY", "SYSID_THISMAV"):
        assert is_integer_type(table[name].param_type), name
    for name in ("COMPASS_OFS_X", "INS_ACCOFFS_X", "BATT_LOW_VOLT", "ATC_ACCEL_R_MAX"):
        assert table[name].param_type == M.MAV_PARAM_TYPE_REAL32, name


def _other_value(spec) -> float:
    """A valid value different from the default (the nearer bound's side)."""
    if spec.minimum == spec.maximum:
        return math.nan
    if is_integer_type(spec.param_type):
        return spec.default + 1 if spec.default < spec.maximum else spec.default - 1
    step = (spec.maximum - spec.minimum) / 7
    return spec.default + step if spec.default + step <= spec.maximum else spec.default - step


def test_every_new_parameter_is_settable_and_refuses_bad_values():
    rig = Rig()
    names = sorted(set(QGC_REQUIRED) | set(NONZERO) | {
        "ATC_ACCEL_P_MAX", "ATC_RATE_R_MAX", "PSC_LEASH_XY", "PSC_LEASH_Z",
        "BATT_LOW_TIMER"})
    for name in names:
        spec = rig.server.spec(name)
        before = rig.server.values
        margin = max(1.0, 0.01 * max(abs(spec.minimum), abs(spec.maximum)))  # float32 wire
        for bad in (math.nan, math.inf, spec.maximum + margin, spec.minimum - margin):
            replies = rig.set(name, bad)
            assert values_of(replies)[name] == before[name], (name, bad)
            (err,) = [m for m in replies if m.get_type() == "PARAM_ERROR"]
            assert err.error == M.MAV_PARAM_ERROR_VALUE_OUT_OF_RANGE
            assert rig.server.values == before, (name, bad)
        new = _other_value(spec)
        if math.isnan(new):  # fixed: FRAME_CLASS 7 (Tri), BATT_MONITOR 4
            continue
        replies = rig.set(name, new)
        got = values_of(replies)
        assert got[name] == pytest.approx(new, rel=1e-6), name
        assert rig.server.value(name) == pytest.approx(new, rel=1e-6)
        (read,) = rig.send(GCS.param_request_read_encode(1, 1, name.encode(), -1))
        assert read.param_value == pytest.approx(new, rel=1e-6)


def test_fixed_frame_class_and_battery_monitor_refuse_other_values(rig):
    for name, value in (("FRAME_CLASS", 1), ("BATT_MONITOR", 0)):
        kept = rig.server.value(name)
        assert values_of(rig.set(name, value))[name] == kept
        assert rig.server.value(name) == kept


# ---- QGroundControl's setup checks, as its APM components evaluate them ---------------

def qgc_radio_setup_complete(p: dict[str, float]) -> bool:
    """The APM radio component: every attitude control mapped (> 0), and some mapped
    channel's RCn_MIN / MAX / TRIM not at the 1100 / 1900 / 1500 defaults."""
    maps = [int(p[n]) for n in ("RCMAP_ROLL", "RCMAP_PITCH", "RCMAP_YAW", "RCMAP_THROTTLE")]
    if any(ch <= 0 for ch in maps):
        return False
    return any(int(p[f"RC{ch}_MIN"]) != 1100 or int(p[f"RC{ch}_MAX"]) != 1900
               or int(p[f"RC{ch}_TRIM"]) != 1500 for ch in maps)


def qgc_compass_setup_needed(p: dict[str, float]) -> bool:
    """The APM sensors component: a compass with a non-zero DEV_ID and USE needs all
    three offsets non-zero."""
    for k in ("", "2", "3"):
        if int(p[f"COMPASS_DEV_ID{k}"]) != 0 and int(p[f"COMPASS_USE{k}"]) != 0:
            if any(np.float32(p[f"COMPASS_OFS{k}_{a}"]) == 0.0 for a in "XYZ"):
                return True
    return False


def qgc_accel_setup_needed(p: dict[str, float]) -> bool:
    """The APM sensors component: all three INS_ACCOFFS_* zero means uncalibrated."""
    return all(np.float32(p[f"INS_ACCOFFS_{a}"]) == 0.0 for a in "XYZ")


def qgc_airframe_setup_complete(p: dict[str, float]) -> bool:
    """The APM airframe component (not a helicopter): FRAME_CLASS not 0."""
    return int(p["FRAME_CLASS"]) != 0


def qgc_power_setup_complete(p: dict[str, float]) -> bool:
    """The APM power component of older QGroundControl releases: BATT_CAPACITY not 0."""
    return int(p["BATT_CAPACITY"]) != 0


def test_qgc_setup_checks_pass_on_the_table(rig):
    p = {s.name: s.default for s in rig.specs}
    assert qgc_airframe_setup_complete(p)
    assert qgc_radio_setup_complete(p)
    assert not qgc_compass_setup_needed(p)
    assert not qgc_accel_setup_needed(p)
    assert qgc_power_setup_complete(p)
    # and they do fail on ArduCopter's uncalibrated values (the checks are not vacuous)
    raw = dict(p, **{f"RC{ch}_{k}": v for ch in range(1, 9)
                     for k, v in (("MIN", 1100), ("MAX", 1900), ("TRIM", 1500))})
    assert not qgc_radio_setup_complete(raw)
    assert qgc_compass_setup_needed(dict(p, COMPASS_OFS2_Y=0.0))
    assert not qgc_compass_setup_needed(dict(p, COMPASS_OFS2_Y=0.0, COMPASS_USE2=0))
    assert qgc_accel_setup_needed(dict(p, INS_ACCOFFS_X=0, INS_ACCOFFS_Y=0, INS_ACCOFFS_Z=0))
    assert not qgc_airframe_setup_complete(dict(p, FRAME_CLASS=0))


# ---- behaviour -------------------------------------------------------------------------

def test_batt_capacity_sets_the_remaining_charge_reported():
    rig = Rig()
    rig.telemetry.battery.consumed_mah = 1000.0
    t = rig.telemetry
    assert t.sys_status().battery_remaining == 80
    assert t.battery_status().battery_remaining == 80
    rig.set("BATT_CAPACITY", 2000)
    assert rig.vehicle.settings.battery.capacity_mah == 2000.0
    assert t.sys_status().battery_remaining == 50
    status = t.battery_status()
    assert status.battery_remaining == 50 and status.current_consumed == 1000
    assert status.charge_state == M.MAV_BATTERY_CHARGE_STATE_OK
    rig.set("BATT_LOW_MAH", 1500)  # 1000 mAh left
    assert t.battery_status().charge_state == M.MAV_BATTERY_CHARGE_STATE_LOW
    rig.set("BATT_CRT_MAH", 1200)
    assert t.battery_status().charge_state == M.MAV_BATTERY_CHARGE_STATE_CRITICAL


def test_shaping_parameters_set_the_control_settings_array():
    rig = Rig()
    cs = rig.vehicle.flight.cs
    rig.set("ATC_INPUT_TC", 0.3)
    assert cs[C_TILT_TC] == pytest.approx(0.3)
    replies = rig.set("ATC_ACCEL_R_MAX", 18000.0)
    assert values_of(replies) == {"ATC_ACCEL_R_MAX": 18000.0, "ATC_ACCEL_P_MAX": 18000.0}
    assert cs[C_TILT_ACC_MAX] == pytest.approx(math.radians(180.0))
    assert rig.vehicle.flight.settings.tilt_accel_max_rad_s2 == pytest.approx(math.pi)
    rig.set("ATC_RATE_P_MAX", 90.0)
    assert rig.server.value("ATC_RATE_R_MAX") == 90.0
    assert cs[C_TILT_RATE_MAX] == pytest.approx(math.pi / 2)
    rig.set("ATC_RATE_R_MAX", 0.0)  # ArduPilot's 0: no limit
    assert cs[C_TILT_RATE_MAX] == RATE_NO_LIMIT_RAD_S
    rig.set("PSC_LEASH_XY", 350.0)
    assert cs[C_LEASH_XY] == pytest.approx(3.5)
    rig.set("LAND_IDLE_THR", 0.8)
    assert cs[C_GROUND_IDLE] == pytest.approx(0.8)
    assert cs is rig.vehicle.flight.cs  # repacked in place


def _thrust_on_the_ground(idle_fraction: float) -> np.ndarray:
    """U1 (N) of 0.2 s resting on the ground with the target 2 cm below it."""
    rig = Rig()
    rig.set("LAND_IDLE_THR", idle_fraction)
    f = rig.vehicle.flight
    f.place(0.0, 0.0, 0.0, 0.0)
    ref = HoldSegment((0.0, 0.0, 0.02)).sample(np.arange(100) * f.dt_s)
    return f.advance(ref).log[:, LOG_U]


def test_land_idle_thr_decides_when_the_rotors_idle_on_the_ground():
    # The control law asks for about 0.8-0.9 of the hover thrust: below a 0.95 threshold
    # the rotors idle (U1 = 0), above a 0.5 one they keep that thrust.
    cs = Rig().vehicle.flight.cs
    hover_n = cs[C_MASS] * cs[C_G]
    busy = _thrust_on_the_ground(0.5)
    assert np.all(busy > 0.5 * hover_n) and np.all(busy < 0.95 * hover_n)
    assert np.all(_thrust_on_the_ground(0.95) == 0.0)


def _pitch_after_step(accel_cdeg_s2: float, steps: int = 40) -> float:
    """|pitch| (rad) after a 2 m north step from a hover at 5 m, ``steps`` periods."""
    rig = Rig()
    rig.set("ATC_ACCEL_R_MAX", accel_cdeg_s2)
    f = rig.vehicle.flight
    f.place(0.0, 0.0, 5.0, 0.0)
    f.advance(HoldSegment((2.0, 0.0, -5.0)).sample(np.arange(steps) * f.dt_s))
    return abs(f.euler_rad[1])


def test_a_smaller_acceleration_limit_tilts_more_slowly():
    fast = _pitch_after_step(110000.0)  # ArduPilot's default
    slow = _pitch_after_step(3000.0)
    assert fast > 0.02
    assert slow < 0.5 * fast


def test_sysid_names_stay_equal_and_take_effect_at_the_next_start():
    rig = Rig(sysid=3)
    assert rig.server.value("SYSID_THISMAV") == rig.server.value("MAV_SYSID") == 3
    replies = rig.set("SYSID_THISMAV", 7)
    assert values_of(replies) == {"SYSID_THISMAV": 7.0, "MAV_SYSID": 7.0}
    assert [m.param_id for m in replies] == ["SYSID_THISMAV", "MAV_SYSID"]
    assert rig.server.value("MAV_SYSID") == 7
    assert any("next start" in e.text for e in rig.vehicle.take_events()
               if hasattr(e, "text"))
    rig.set("MAV_SYSID", 9)
    assert rig.server.value("SYSID_THISMAV") == 9
    rig.set("MAV_SYSID", 300)
    assert rig.server.value("SYSID_THISMAV") == rig.server.value("MAV_SYSID") == 9
    assert rig.server.sysid == 3  # the running id is unchanged
    assert {"SYSID_THISMAV", "MAV_SYSID"} <= given_params(["--sysid", "4"])


def test_the_whole_list_is_served_with_contiguous_indices(rig):
    rig.send(GCS.param_request_list_encode(1, 1))
    out = rig.server.poll(rig.now + 1e6)
    assert len(out) == rig.server.count == len(rig.specs)
    assert [m.param_index for m in out] == list(range(rig.server.count))
    assert {m.param_count for m in out} == {rig.server.count}
    names = [m.param_id for m in out]
    assert len(set(names)) == len(names)
    assert set(QGC_REQUIRED) <= set(names)


def test_a_saved_sysid_is_the_next_starts_unless_the_command_line_gives_one(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("SYSID_THISMAV: 6\nMAV_SYSID: 6\nBATT_CAPACITY: 2200\n")
    base = ["--params", str(path), "--out", "udpout:127.0.0.1:45999", "--listen", "none",
            "--background-warmup", "none"]
    for extra, want in (([], 6), (["--sysid", "2"], 2)):
        argv = base + extra
        app = build_app(build_parser().parse_args(argv), argv)
        try:
            params = app.protocol.params
            assert params.sysid == app.protocol.sysid == want
            assert params.value("SYSID_THISMAV") == params.value("MAV_SYSID") == want
            assert app.vehicle.settings.battery.capacity_mah == 2200.0
            assert f"sysid {want} " in app.banner
        finally:
            readiness = getattr(app, "readiness", None)
            if readiness is not None:
                readiness.stop()
            app.links.close()
