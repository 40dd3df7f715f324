"""Mission <-> MAVLink items (the .plan / QGC WPL files: test_interchange)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.mission.codec import (
    home_item,
    is_home_item,
    mav_items_to_mission,
    mission_to_mav_items,
)
from autopilot.mission.geo import deg_to_e7, e7_to_deg
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.land import Land
from autopilot.mission.items.lissajous import Lissajous, sample_lissajous
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.mav_frames import INT32_MAX, MissionCodecError
from autopilot.mission.mav_item import MavItem
from autopilot.mission.yaml_file import load_mission
from tests.support.mission_cases import (
    ALL_ITEMS,
    HOME,
    MISSIONS,
    close_missions,
    latlon_from_home,
    same_items,
)

# --------------------------------------------------------------------------- geodesy
# (conversions against pymap3d, round trips and radii: tests/test_geo.py)


def test_deg_e7() -> None:
    assert deg_to_e7(47.397742) == 473977420
    assert deg_to_e7(-0.00000005) in (0, -1)
    assert e7_to_deg(473977420) == 47.397742


# --------------------------------------------------------------------------- encoding


def test_encoding_commands_and_params() -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME)
    cmds = [i.command for i in items]
    assert cmds == [178, 178, 22, 16, 16, 93, 16, 21, 22, 20, 21]
    assert [i.seq for i in items] == list(range(len(items)))
    lead = items[0]
    assert (lead.frame, lead.param1, lead.param2, lead.param3) == (2, 1.0, 2.0, -1.0)
    assert (items[1].param1, items[1].param2) == (1.0, 1.5)
    takeoff = items[2]
    assert (takeoff.frame, takeoff.z, takeoff.x, takeoff.y) == (3, 5.0, 0, 0)
    wp = items[3]
    assert (wp.frame, wp.param1, wp.param2) == (3, 0.0, 0.5) and math.isnan(wp.param4)
    assert (wp.x, wp.y, wp.z) == (deg_to_e7(latlon_from_home(5.0, 0.0, HOME)[0]),
                                  deg_to_e7(HOME.lon_deg), 5.0)
    held = items[4]
    assert (held.param1, held.param4, held.z) == (2.0, 90.0, 6.5)
    delay = items[5]
    assert (delay.frame, delay.param1, delay.param2, delay.param3, delay.param4) == (
        2, 3.0, -1.0, -1.0, -1.0)
    assert (items[7].x, items[7].y) != (0, 0)  # land at a point
    assert (items[9].frame, items[10].x, items[10].y) == (2, 0, 0)  # rtl; land here


def test_encoding_global_amsl_and_local_frames() -> None:
    amsl = mission_to_mav_items(ALL_ITEMS, HOME, "global")
    assert amsl[3].frame == 0 and amsl[3].z == 493.0
    local = mission_to_mav_items(ALL_ITEMS, HOME, "local")
    wp = local[6]
    assert (wp.frame, wp.x, wp.y, wp.z) == (1, -1202500, 3105000, -10.0)
    assert (local[2].x, local[2].y, local[2].z) == (INT32_MAX, INT32_MAX, -5.0)
    assert (local[10].x, local[10].y) == (INT32_MAX, INT32_MAX)
    with pytest.raises(ValueError, match="frame must be one of"):
        mission_to_mav_items(ALL_ITEMS, HOME, "ned")


def test_with_home_item_prepends_home() -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME, with_home_item=True)
    assert items[0] == home_item(HOME)
    assert (items[0].frame, items[0].command, items[0].z) == (0, 16, 488.0)
    assert is_home_item(items[0]) and [i.seq for i in items] == list(range(len(items)))
    assert same_items(items[1:], [replace(i, seq=i.seq + 1)
                                  for i in mission_to_mav_items(ALL_ITEMS, HOME)])


def test_lissajous_needs_sampling() -> None:
    m = load_mission(MISSIONS / "figure_eight_pid.yaml")
    with pytest.raises(MissionCodecError, match=r"item 2 \(lissajous\).*lissajous='sample'"):
        mission_to_mav_items(m, HOME)


def test_lissajous_sampled_as_waypoints_at_its_mean_speed() -> None:
    m = load_mission(MISSIONS / "figure_eight_pid.yaml")
    items = mission_to_mav_items(m, HOME, "local", lissajous="sample", sample_spacing_m=0.5)
    eight = m.items[1]
    points = sample_lissajous(eight, 0.5)
    assert points[0] == pytest.approx((3.0, 0.0)) and points[-1] == pytest.approx((3.0, 0.0))
    gaps = [math.dist(a, b) for a, b in zip(points, points[1:], strict=False)]
    assert max(gaps) <= 0.5 and min(gaps) > 0.45
    cmds = [i.command for i in items]
    # cruise speed, takeoff, transit to (3, 0), curve speed, samples, cruise speed, land
    assert cmds[:4] == [178, 22, 16, 178] and cmds[-2:] == [178, 21]
    samples = items[4:-2]
    assert len(samples) == len(points) - 1 and all(i.command == 16 for i in samples)
    assert (items[2].x, items[2].y, items[2].z) == (30000, 0, -3.0)
    length = sum(gaps)
    assert 25.0 < length < 32.0
    assert items[3].param2 == pytest.approx(length / 80.0, rel=0.01)
    assert items[-2].param2 == 1.0
    back = mav_items_to_mission(items, HOME)
    assert sum(isinstance(i, Waypoint) for i in back.items) == len(points)


# --------------------------------------------------------------------------- round trips


def test_round_trip_local_frame_is_exact() -> None:
    back = mav_items_to_mission(mission_to_mav_items(ALL_ITEMS, HOME, "local"), HOME, "all")
    assert back == replace(ALL_ITEMS, home=HOME)


@pytest.mark.parametrize("frame", ["global_relative", "global"])
def test_round_trip_global_frames_within_degE7_resolution(frame: str) -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME, frame, with_home_item=True)
    back = mav_items_to_mission(items, HOME, "all")
    assert close_missions(back, ALL_ITEMS, tol_m=0.006)  # degE7 is 1.1 cm of latitude
    assert back.items[1] == Takeoff(5.0) and back.items[-1] == Land()


def test_paper_missions_round_trip() -> None:
    for name in ("point_to_point", "square"):
        m = load_mission(MISSIONS / f"{name}.yaml")
        back = mav_items_to_mission(mission_to_mav_items(m, HOME), HOME, name)
        assert close_missions(back, m, tol_m=0.006), name


def test_float32_noise_is_removed() -> None:
    items = mission_to_mav_items(ALL_ITEMS, HOME, "local")
    wire = [replace(i, param1=float(np.float32(i.param1)), param2=float(np.float32(i.param2)),
                    z=float(np.float32(i.z))) for i in items]
    wire[0] = replace(wire[0], param2=float(np.float32(1.1)))
    back = mav_items_to_mission(wire, HOME)
    assert back.speed_m_s == 1.1 and back.acceptance_radius_m == 0.5


# --------------------------------------------------------------------------- decoding


def wp(seq: int, frame: int, x: int, y: int, z: float, command: int = 16, **kw: float) -> MavItem:
    return MavItem(seq=seq, frame=frame, command=command, x=x, y=y, z=z, **kw)


def test_decoding_frames() -> None:
    lat, lon = latlon_from_home(10.0, -4.0, HOME)
    x, y = deg_to_e7(lat), deg_to_e7(lon)
    items = [
        wp(0, 3, x, y, 7.0),                      # relative: flown, not home
        wp(1, 6, x, y, 7.0),                      # relative INT
        wp(2, 0, x, y, 495.0),                    # AMSL
        wp(3, 5, x, y, 495.0),                    # AMSL INT
        wp(4, 1, 100000, -40000, -7.0),           # local NED, metres * 1e4, z down
        MavItem(seq=5, frame=2, command=93, param1=4.0),
        wp(6, 3, x, y, 7.0, command=19, param1=6.0, param4=1.0),   # NAV_LOITER_TIME
    ]
    m = mav_items_to_mission(items, HOME)
    for item in m.items[:5]:
        assert isinstance(item, Waypoint)
        assert (item.north_m, item.east_m, item.alt_m) == pytest.approx((10.0, -4.0, 7.0),
                                                                       abs=0.006)
    assert m.items[4] == Waypoint(10.0, -4.0, 7.0, yaw_deg=0.0)  # param4 0 is north
    assert m.items[0].yaw_deg == 0.0
    assert m.items[5] == Delay(4.0)
    loiter = m.items[6]
    assert isinstance(loiter, Waypoint) and loiter.hold_s == 6.0 and loiter.yaw_deg is None


def test_seq0_home_rule() -> None:
    lat, lon = latlon_from_home(3.0, 0.0, HOME)
    first = wp(0, 0, deg_to_e7(lat), deg_to_e7(lon), 488.0)
    rest = [MavItem(seq=1, frame=3, command=22, z=4.0)]
    assert is_home_item(first)
    assert mav_items_to_mission([first, *rest], HOME).items == (Takeoff(4.0),)
    kept = mav_items_to_mission([first, *rest], HOME, seq0_is_home=False).items
    assert isinstance(kept[0], Waypoint) and kept[0].alt_m == 0.0 and len(kept) == 2
    # MAVSDK sends its first waypoint at seq 0 in a relative frame: it is flown.
    mavsdk = wp(0, 6, deg_to_e7(lat), deg_to_e7(lon), 4.0)
    assert not is_home_item(mavsdk)
    assert len(mav_items_to_mission([mavsdk, *rest], HOME).items) == 2
    # Only seq 0 can be home; a takeoff at seq 0 is flown.
    assert not is_home_item(replace(first, seq=1))
    assert mav_items_to_mission(rest, HOME).items == (Takeoff(4.0),)


@pytest.mark.parametrize(
    ("item", "message"),
    [
        (MavItem(seq=2, frame=3, command=31), r"seq 2 \(MAV_CMD_NAV_LOITER_TO_ALT\): command 31 "
                                              r"is not supported \(supported: NAV_WAYPOINT 16"),
        (wp(2, 10, 1, 1, 5.0), r"seq 2 \(NAV_WAYPOINT\): frame 10 \(MAV_FRAME_GLOBAL_TERRAIN_ALT\)"
                               r": terrain-relative altitude is not supported"),
        (wp(2, 2, 0, 0, 5.0), r"seq 2 \(NAV_WAYPOINT\): frame 2 .*needs a position"),
        (wp(2, 3, 1, 1, 5.0, param1=-1.0), r"hold time param1 must be >= 0 s, got -1"),
        (MavItem(seq=2, frame=2, command=178, param1=1, param2=0.0), r"speed param2 must be > 0"),
        (MavItem(seq=2, frame=2, command=178, param1=2, param2=1.0), r"speed type param1 = 2"),
        (MavItem(seq=2, frame=2, command=93, param1=-1.0), r"time-of-day delays"),
        (MavItem(seq=2, frame=3, command=22, z=0.0), r"takeoff altitude must be > 0 m"),
        (wp(2, 3, 1, 1, math.nan), r"altitude z must be a finite number"),
    ],
)
def test_decoding_errors_name_the_seq(item: MavItem, message: str) -> None:
    with pytest.raises(MissionCodecError, match=message) as info:
        mav_items_to_mission([MavItem(seq=0, frame=3, command=22, z=3.0),
                              MavItem(seq=1, frame=2, command=20), item], HOME)
    assert info.value.seq == 2


def test_lissajous_sample_spacing_must_be_positive() -> None:
    with pytest.raises(ValueError, match="spacing"):
        sample_lissajous(Lissajous(3, 3, 0.1, 0.2, 3, 10), 0.0)
