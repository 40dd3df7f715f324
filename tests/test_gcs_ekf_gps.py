"""The GPS fix and EKF health the ground station decodes from GPS_RAW_INT and
EKF_STATUS_REPORT (scripted, pymavlink-encoded, packed and parsed as a link delivers
them), when they go stale, and the Vehicle panel's GPS and EKF lines."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs.link.events import SnapshotEvent
from gcs.protocol.nav_health import LEVEL_BAD, LEVEL_NONE, LEVEL_OK, LEVEL_WARNING
from gcs.protocol.vehicle_state import VehicleState
from gcs.ui.app import GcsApp
from gcs.ui.widgets.status_panels import wrap_parts
from tests.support.gcs_app_pilot import MISSIONS, SIZE, connected, wait_until
from tests.support.gcs_fake_links import FakeLink
from tests.support.gcs_panel_rows import panel_rows

M = mavlink2
HEALTHY = 831
"""EKF_STATUS_REPORT.flags of a healthy filter with GPS: attitude, horizontal and vertical
velocity, relative and absolute horizontal position, vertical position, and both
predicted horizontal positions (1 + 2 + 4 + 8 + 16 + 32 + 256 + 512)."""
NO_GPS_FLAGS = 1 + 4 + 32
"""Attitude, vertical velocity and vertical position only."""


class Wire:
    """A vehicle (sysid 1, compid 1) whose messages reach a VehicleState packed and
    parsed, as a link delivers them."""

    def __init__(self) -> None:
        self.mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = M.MAVLink(None)
        self.state = VehicleState()

    def send(self, name: str, *args, now_s: float = 0.0) -> None:
        buf = getattr(self.mav, f"{name}_encode")(*args).pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        (msg,) = self.parser.parse_buffer(buf)
        self.state.handle(msg, now_s)

    def heartbeat(self, now_s: float = 0.0) -> None:
        self.send("heartbeat", M.MAV_TYPE_TRICOPTER, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0,
                  M.MAV_STATE_STANDBY, now_s=now_s)

    def vehicle_time(self, t_s: float, now_s: float = 0.0) -> None:
        """An ATTITUDE stamped ``t_s`` of vehicle time."""
        self.send("attitude", int(round(t_s * 1000)), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                  now_s=now_s)

    def gps(self, fix_type: int, sats: int = 10, eph: int = 80, epv: int = 120,
            h_acc_mm: int = 0, v_acc_mm: int = 0, now_s: float = 0.0) -> None:
        self.send("gps_raw_int", 0, fix_type, 0, 0, 0, eph, epv, 0, 65535, sats, 0,
                  h_acc_mm, v_acc_mm, 0, 0, 0, now_s=now_s)

    def ekf(self, flags: int = HEALTHY, velocity: float = 0.1, pos_horiz: float = 0.1,
            pos_vert: float = 0.1, compass: float = 0.1, terrain: float = 0.0,
            now_s: float = 0.0) -> None:
        self.send("ekf_status_report", flags, velocity, pos_horiz, pos_vert, compass,
                  terrain, 0.0, now_s=now_s)

    def snapshot(self, now_s: float = 0.0):
        return self.state.snapshot(now_s)


@pytest.fixture
def wire() -> Wire:
    w = Wire()
    w.heartbeat()
    w.vehicle_time(10.0)
    return w


@pytest.mark.parametrize("fix_type,name", [
    (0, "No GPS"), (1, "No Fix"), (2, "2D"), (3, "3D"), (4, "DGPS"), (5, "RTK float"),
    (6, "RTK fixed"), (7, "Static"), (8, "PPP"), (9, "fix type 9"),
])
def test_fix_types_are_named_as_mavlinks_gps_fix_type(wire, fix_type, name):
    wire.gps(fix_type)
    assert wire.snapshot().gps.fix_name == name


def test_a_3d_fix_reports_satellites_dilution_and_accuracy_in_metres(wire):
    wire.gps(M.GPS_FIX_TYPE_3D_FIX, sats=10, eph=80, epv=120, h_acc_mm=153, v_acc_mm=2250)
    gps = wire.snapshot().gps
    assert (gps.satellites, gps.hdop, gps.vdop) == (10, 0.8, 1.2)
    assert (gps.h_acc_m, gps.v_acc_m) == (0.153, 2.25)
    assert gps.summary == "3D fix, 10 sats, hdop 0.8" and gps.level == LEVEL_OK


@pytest.mark.parametrize("fix_type,sats,eph,summary,level", [
    (M.GPS_FIX_TYPE_RTK_FIXED, 22, 60, "RTK fixed, 22 sats, hdop 0.6", LEVEL_OK),
    (M.GPS_FIX_TYPE_2D_FIX, 5, 250, "2D fix, 5 sats, hdop 2.5", LEVEL_WARNING),
    (M.GPS_FIX_TYPE_NO_FIX, 3, 65535, "No Fix, 3 sats", LEVEL_BAD),
    (M.GPS_FIX_TYPE_NO_GPS, 0, 65535, "No GPS", LEVEL_BAD),
    (M.GPS_FIX_TYPE_3D_FIX, 255, 65535, "3D fix", LEVEL_OK),   # 255 / 65535: unknown
])
def test_gps_summary_and_level(wire, fix_type, sats, eph, summary, level):
    wire.gps(fix_type, sats=sats, eph=eph)
    gps = wire.snapshot().gps
    assert (gps.summary, gps.level) == (summary, level)


def test_unknown_accuracies_and_dilutions_are_none(wire):
    wire.gps(M.GPS_FIX_TYPE_3D_FIX, sats=255, eph=65535, epv=65535)
    gps = wire.snapshot().gps
    assert (gps.satellites, gps.hdop, gps.vdop, gps.h_acc_m, gps.v_acc_m) == (None,) * 5


@pytest.mark.parametrize("kw,summary,level", [
    ({}, "ok", LEVEL_OK),
    ({"pos_horiz": 0.62}, "warning: pos_horiz 0.62", LEVEL_WARNING),
    ({"compass": 0.49}, "ok", LEVEL_OK),
    ({"compass": 0.5}, "warning: compass 0.50", LEVEL_WARNING),            # 0.5: warning
    ({"pos_vert": 0.8}, "bad: pos_vert 0.80", LEVEL_BAD),                  # 0.8: bad
    ({"terrain": 0.7, "velocity": 0.55}, "warning: terrain 0.70, velocity 0.55", LEVEL_WARNING),
    ({"velocity": 1.1, "flags": NO_GPS_FLAGS}, "bad: velocity 1.1, no position", LEVEL_BAD),
    ({"flags": NO_GPS_FLAGS}, "bad: no position", LEVEL_BAD),
    ({"pos_horiz": 12.3, "compass": 0.6}, "bad: pos_horiz 12, compass 0.60", LEVEL_BAD),
    ({"flags": HEALTHY & ~16}, "warning: position predicted only", LEVEL_WARNING),
    ({"flags": HEALTHY & ~1}, "bad: no attitude", LEVEL_BAD),
    ({"flags": HEALTHY | 32768}, "warning: GPS glitching", LEVEL_WARNING),
    ({"flags": 1024, "velocity": 0.0, "pos_horiz": 0.0}, "initialising", LEVEL_WARNING),
    ({"velocity": math.nan}, "bad: velocity nan", LEVEL_BAD),
])
def test_ekf_health_is_judged_on_each_variance_and_the_position_flags(wire, kw, summary,
                                                                       level):
    wire.ekf(**kw)
    ekf = wire.snapshot().ekf
    assert (ekf.summary, ekf.level) == (summary, level)


def test_ekf_variances_and_position_are_decoded(wire):
    wire.ekf(flags=HEALTHY, velocity=0.25, pos_horiz=0.5, pos_vert=0.125, compass=0.75,
             terrain=0.0)
    ekf = wire.snapshot().ekf
    assert dict(ekf.variances) == {"velocity": 0.25, "pos_horiz": 0.5, "pos_vert": 0.125,
                                   "compass": 0.75, "terrain": 0.0}
    assert ekf.variance("compass") == 0.75 and ekf.position == "absolute"
    wire.ekf(flags=NO_GPS_FLAGS)
    assert wire.snapshot().ekf.position == "none"


def test_nothing_heard_is_none_not_a_guess():
    w = Wire()
    w.heartbeat()
    snap = w.snapshot()
    assert snap.gps is None and snap.ekf is None


def test_reports_go_stale_after_three_seconds_of_vehicle_time(wire):
    wire.gps(M.GPS_FIX_TYPE_3D_FIX)
    wire.ekf()
    wire.vehicle_time(12.9)
    snap = wire.snapshot()
    assert not snap.gps.stale and not snap.ekf.stale
    wire.vehicle_time(13.1)
    snap = wire.snapshot()
    assert snap.gps.stale and snap.ekf.stale
    assert (snap.gps.summary, snap.gps.level) == ("no data", LEVEL_NONE)
    assert (snap.ekf.summary, snap.ekf.level) == ("no data", LEVEL_NONE)
    wire.gps(M.GPS_FIX_TYPE_3D_FIX)                  # a fresh report: shown again
    snap = wire.snapshot()
    assert not snap.gps.stale and snap.ekf.stale


def test_gcs_time_does_not_age_reports_while_vehicle_time_stands(wire):
    """At a low speedup (or a paused vehicle) our clock runs ahead: vehicle time rules."""
    wire.gps(M.GPS_FIX_TYPE_3D_FIX)
    wire.heartbeat(now_s=1.5)
    wire.vehicle_time(11.0, now_s=1.5)
    assert not wire.snapshot(now_s=3.0).gps.stale     # 3 s of ours, 1 s of the vehicle's


def test_a_lost_link_or_a_restarted_vehicle_makes_reports_stale(wire):
    wire.gps(M.GPS_FIX_TYPE_3D_FIX)
    assert wire.snapshot(now_s=2.5).gps.stale         # no heartbeat for 2.5 s: lost
    wire.heartbeat(now_s=2.5)
    assert not wire.snapshot(now_s=2.5).gps.stale
    wire.vehicle_time(0.5, now_s=2.5)                  # clock back: the vehicle restarted
    assert wire.snapshot(now_s=2.5).gps.stale


def test_reports_from_another_system_are_ignored(wire):
    other = M.MAVLink(None, srcSystem=7, srcComponent=1)
    buf = other.gps_raw_int_encode(0, 3, 0, 0, 0, 80, 120, 0, 65535, 9, 0, 0, 0, 0, 0, 0
                                   ).pack(other)
    (msg,) = wire.parser.parse_buffer(buf)
    wire.state.handle(msg, 0.0)
    assert wire.snapshot().gps is None


def test_wrap_parts_breaks_between_parts():
    parts = ["velocity 1.1", "no position"]
    assert wrap_parts("bad:", parts, 30) == ["bad: velocity 1.1, no position"]
    assert wrap_parts("bad:", parts, 29) == ["bad: velocity 1.1,", "no position"]
    assert wrap_parts("bad:", ["a long part here"], 8) == ["bad:", "a long part here"]


# -- the panel --------------------------------------------------------------------------

def _decoded(**ekf_kw):
    """(gps, ekf) of a Wire fed a 3D fix and an EKF report with ``ekf_kw``."""
    w = Wire()
    w.heartbeat()
    w.vehicle_time(5.0)
    w.gps(M.GPS_FIX_TYPE_3D_FIX, sats=14, eph=80)
    w.ekf(**ekf_kw)
    snap = w.snapshot()
    return snap.gps, snap.ekf


async def test_vehicle_panel_shows_gps_and_ekf_lines_with_their_classes():
    link = FakeLink()
    app = GcsApp(link, MISSIONS)
    async with app.run_test(size=SIZE) as pilot:
        panel = app.flight.vehicle_panel

        async def show(snap, what: str) -> dict[str, str]:
            link.emit(SnapshotEvent(snap))
            await wait_until(pilot, lambda: panel.snapshot is snap
                             and not panel.throttle.dirty, what)
            return panel_rows(panel)

        rows = await show(connected(), "a snapshot without GPS or EKF reports")
        assert (rows["GPS"], rows["EKF"]) == ("\u2014", "\u2014")
        assert not panel.classes & {"gps-warning", "gps-bad", "ekf-warning", "ekf-bad"}

        gps, ekf = _decoded()
        rows = await show(connected(gps=gps, ekf=ekf), "a healthy GPS and EKF")
        assert (rows["GPS"], rows["EKF"]) == ("3D fix, 14 sats, hdop 0.8", "ok")
        assert not panel.classes & {"gps-warning", "gps-bad", "ekf-warning", "ekf-bad"}

        gps, ekf = _decoded(pos_horiz=0.62)
        rows = await show(connected(gps=gps, ekf=ekf), "an EKF warning")
        assert rows["EKF"] == "warning: pos_horiz 0.62"
        assert panel.has_class("ekf-warning") and not panel.has_class("ekf-bad")

        gps, ekf = _decoded(velocity=1.1, flags=NO_GPS_FLAGS)
        rows = await show(connected(gps=gps, ekf=ekf), "a bad EKF")
        assert rows["EKF"] == "bad: velocity 1.1, no position"   # over two rows if need be
        assert panel.has_class("ekf-bad") and not panel.has_class("ekf-warning")
        assert panel.styles.border_top[0] == "heavy"              # app.tcss: bad is heavy

        w = Wire()
        w.heartbeat()
        w.gps(M.GPS_FIX_TYPE_NO_GPS, sats=0, eph=65535)
        rows = await show(connected(gps=w.snapshot().gps), "no GPS")
        assert rows["GPS"] == "No GPS" and panel.has_class("gps-bad")
        assert not panel.has_class("ekf-bad")
