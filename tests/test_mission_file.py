"""Mission file loader: the paper's missions, dump/load round trips, every error message."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import is_fleet_file
from autopilot.mission.items.change_speed import ChangeSpeed
from autopilot.mission.items.delay import Delay
from autopilot.mission.items.land import Land
from autopilot.mission.items.lissajous import Lissajous
from autopilot.mission.items.rtl import ReturnToLaunch
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.items.waypoint import Waypoint
from autopilot.mission.model import Home, Mission
from autopilot.mission.yaml_dump import dump_mission
from autopilot.mission.yaml_file import load_mission, parse_mission

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
HOME = Home(lat_deg=47.397742, lon_deg=8.545594, alt_m=488.0)

HEAD = "name: t\nitems:\n"


def write(tmp_path: Path, text: str, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(tmp_path: Path, text: str) -> tuple[str, MissionFileError]:
    """(file name, error) of loading ``text`` from a file."""
    path = write(tmp_path, text)
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    return str(path), info.value


# --------------------------------------------------------------------------- paper missions


def test_point_to_point_is_table_2() -> None:
    m = load_mission(MISSIONS / "point_to_point.yaml")
    assert m.name == "point_to_point"
    assert m.items == (Takeoff(5.0), Waypoint(5.0, 5.0, 5.0), Land())
    assert (m.speed_m_s, m.acceptance_radius_m, m.home) == (1.0, 0.2, HOME)
    assert m.source.endswith("point_to_point.yaml")


def test_square_is_table_3() -> None:
    m = load_mission(MISSIONS / "square.yaml")
    assert m.items == (
        Takeoff(5.0),
        Waypoint(5.0, 0.0, 5.0),
        Waypoint(5.0, 5.0, 5.0),
        Waypoint(0.0, 5.0, 5.0),
        Waypoint(0.0, 0.0, 5.0),
        Land(),
    )
    assert (m.speed_m_s, m.acceptance_radius_m, m.home) == (1.0, 0.2, HOME)


@pytest.mark.parametrize(
    ("name", "omega", "duration"),
    [("figure_eight_pid", 0.025 * math.pi, 80.0), ("figure_eight_ibsm", 0.004 * math.pi, 500.0)],
)
def test_figure_eights_are_eqs_41_42(name: str, omega: float, duration: float) -> None:
    m = load_mission(MISSIONS / f"{name}.yaml")
    takeoff, eight, land = m.items
    assert takeoff == Takeoff(3.0)
    assert land == Land()
    assert isinstance(eight, Lissajous)
    assert (eight.ax_m, eight.ay_m, eight.alt_m, eight.yaw_deg) == (3.0, 3.0, 3.0, 0.0)
    assert eight.wx_rad_s == pytest.approx(omega, rel=1e-15)
    assert eight.wy_rad_s == pytest.approx(2.0 * omega, rel=1e-15)
    assert eight.duration_s == duration
    assert eight.wx_rad_s * eight.duration_s == pytest.approx(2.0 * math.pi)  # one period
    assert (eight.x0_m, eight.y0_m, eight.px_rad, eight.py_rad) == (0.0, 0.0, 0.0, 0.0)
    assert m.home == HOME


# --------------------------------------------------------------------------- dump / load


@pytest.mark.parametrize("path", sorted(p for p in MISSIONS.glob("*.yaml") if not is_fleet_file(p)),
                         ids=lambda p: p.stem)
def test_paper_missions_dump_and_load_back_equal(path: Path, tmp_path: Path) -> None:
    m = load_mission(path)
    again = load_mission(write(tmp_path, dump_mission(m), "again.yaml"))
    assert again == m


def test_dump_round_trips_every_field(tmp_path: Path) -> None:
    m = Mission(
        name="yes",  # a YAML 1.1 boolean word: must be quoted
        description='multi\nline "quoted": text',
        speed_m_s=2.5,
        acceptance_radius_m=1e-5,
        home=Home(-33.8688197, 151.2092955, 12.25),
        items=(
            Takeoff(2.0),
            Waypoint(-1.25, 3.0e-7, 0.0, hold_s=1.5, yaw_deg=-90.0, step=True),
            Waypoint(1.0 / 3.0, 2.0, 4.0),
            Lissajous(3, -2, 0.1, 0.2, 3, 80, x0_m=1, y0_m=-1, px_rad=0.5, py_rad=-0.5,
                      yaw_deg=45),
            ChangeSpeed(0.75),
            Delay(0.0),
            ReturnToLaunch(),
            Land(1e20, -2.0),
            Land(),
        ),
    )
    text = dump_mission(m)
    again = load_mission(write(tmp_path, text, "all.yaml"))
    assert again == m
    assert again.items[1].east_m == 3.0e-7 and again.acceptance_radius_m == 1e-5
    assert again.items[2].north_m == 1.0 / 3.0


def test_yaml_1_2_exponent_floats_are_numbers(tmp_path: Path) -> None:
    m = load_mission(write(tmp_path, HEAD + "  - delay: {seconds: 1e-3}\n  - rtl:\n"))
    assert m.items == (Delay(0.001), ReturnToLaunch())


def test_parse_mission_from_dict_names_the_source() -> None:
    m = parse_mission({"name": "d", "items": [{"land": {"x": 1, "y": 2}}]}, "from-gcs")
    assert m.items == (Land(1.0, 2.0),) and m.source == "from-gcs"
    with pytest.raises(MissionFileError, match=r"^from-gcs: item 1 \(land\): key 'y'"):
        parse_mission({"name": "d", "items": [{"land": {"x": 1}}]}, "from-gcs")


# --------------------------------------------------------------------------- errors


def test_unknown_item_key_message_is_exact(tmp_path: Path) -> None:
    text = HEAD + "  - takeoff: {z: 5}\n  - waypoint: {x: 1, y: 2, z: 3, zz: 4}\n"
    src, e = error_of(tmp_path, text)
    assert str(e).startswith(
        f"{src}: item 2 (waypoint): key 'zz' is not allowed "
        "(allowed: x, y, z, hold_s, yaw_deg, step)"
    )
    assert (e.source, e.item, e.key) == (src, 2, "zz")


def test_unknown_top_level_key(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: t\nspeed: 2\nitems:\n  - rtl: {}\n")
    assert str(e).startswith(f"{src}: top-level key 'speed' is not allowed (allowed: version,")
    assert e.item is None and e.key == "speed"


def test_unknown_key_in_an_item_without_keys(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - rtl: {z: 3}\n")
    assert str(e).startswith(f"{src}: item 1 (rtl): key 'z' is not allowed (allowed: none)")


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        ("waypoint: {x: '5m', y: 0, z: 5}", "key 'x' must be a number, got string '5m'"),
        ("waypoint: {x: true, y: 0, z: 5}", "key 'x' must be a number, got boolean true"),
        ("waypoint: {x: [1], y: 0, z: 5}", "key 'x' must be a number, got a list"),
        ("waypoint: {x: 1, y: 0, z: 5, step: 1}", "key 'step' must be true or false, got number 1"),
    ],
)
def test_wrong_types(tmp_path: Path, item: str, expected: str) -> None:
    src, e = error_of(tmp_path, HEAD + "  - takeoff: {z: 5}\n  - " + item + "\n")
    assert str(e) == f"{src}: item 2 (waypoint): {expected}"


def test_missing_required_value(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - waypoint: {x: 1, y: 2}\n")
    assert str(e) == f"{src}: item 1 (waypoint): key 'z' is missing (it is required)"
    assert e.key == "z"


def test_required_key_without_value(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - takeoff: {z: }\n")
    assert str(e) == f"{src}: item 1 (takeoff): key 'z' has no value (expected a number)"


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf"])
def test_non_finite_numbers(tmp_path: Path, value: str) -> None:
    src, e = error_of(tmp_path, HEAD + f"  - waypoint: {{x: 1, y: {value}, z: 2}}\n")
    assert str(e).startswith(f"{src}: item 1 (waypoint): key 'y' must be a finite number, got")


@pytest.mark.parametrize("value", ["0", "-1.5"])
def test_speed_must_be_positive(tmp_path: Path, value: str) -> None:
    src, e = error_of(tmp_path, HEAD + f"  - change_speed: {{speed_m_s: {value}}}\n")
    assert str(e) == f"{src}: item 1 (change_speed): key 'speed_m_s' must be > 0 m/s, got {value}"
    src, e = error_of(tmp_path, f"name: t\nspeed_m_s: {value}\nitems:\n  - rtl: {{}}\n")
    assert str(e) == f"{src}: key 'speed_m_s' must be > 0 m/s, got {value}"


@pytest.mark.parametrize(
    ("item", "expected"),
    [
        ("waypoint: {x: 1, y: 2, z: 3, hold_s: -1}", "key 'hold_s' must be >= 0 s, got -1"),
        ("delay: {seconds: -2}", "key 'seconds' must be >= 0 s, got -2"),
        ("lissajous: {ax_m: 3, ay_m: 3, wx_rad_s: 0.1, wy_rad_s: 0.2, z: 3, duration_s: -80}",
         "key 'duration_s' must be > 0 s, got -80"),
        ("lissajous: {ax_m: 3, ay_m: 3, wx_rad_s: 0.1, wy_rad_s: 0.2, z: 3, duration_s: 0}",
         "key 'duration_s' must be > 0 s, got 0"),
        ("takeoff: {z: 0}", "key 'z' must be > 0 m, got 0"),
        ("waypoint: {x: 1, y: 2, z: -3}", "key 'z' must be >= 0 m, got -3"),
    ],
)
def test_negative_durations_and_altitudes(tmp_path: Path, item: str, expected: str) -> None:
    src, e = error_of(tmp_path, HEAD + "  - " + item + "\n")
    kind = item.split(":")[0]
    assert str(e) == f"{src}: item 1 ({kind}): {expected}"


def test_unknown_item_kind_suggests(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - rtl: {}\n  - waypont: {x: 1, y: 2, z: 3}\n")
    assert str(e) == (
        f"{src}: item 2: unknown item kind 'waypont' (known: takeoff, waypoint, lissajous, "
        "land, rtl, delay, change_speed, loiter_unlimited, loiter_turns, spline_waypoint, "
            "condition_yaw, roi, roi_none, jump, land_start, command); did you mean 'waypoint'?"
    )


def test_empty_item_list(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: t\nitems: []\n")
    assert str(e) == f"{src}: key 'items' is empty: a mission needs at least one item"


def test_items_missing_or_not_a_list(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: t\n")
    assert str(e) == f"{src}: key 'items' is missing (it is required)"
    src, e = error_of(tmp_path, "name: t\nitems: {rtl: {}}\n")
    assert str(e) == f"{src}: key 'items' must be a list, got a mapping"


@pytest.mark.parametrize(
    ("item", "got"),
    [
        ("{takeoff: {z: 5}, land: {}}", "got 2 keys (takeoff, land)"),
        ("rtl", "got string 'rtl' (write 'rtl: {}')"),
        ("[1, 2]", "got a list"),
        ("{}", "got 0 keys (no keys)"),
    ],
)
def test_item_not_a_single_key_mapping(tmp_path: Path, item: str, got: str) -> None:
    src, e = error_of(tmp_path, HEAD + "  - takeoff: {z: 5}\n  - " + item + "\n")
    assert str(e).startswith(f"{src}: item 2: must be a mapping with exactly one key naming")
    assert str(e).endswith(got)


def test_item_value_not_a_mapping(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - takeoff: 5\n")
    assert str(e) == (
        f"{src}: item 1 (takeoff): the value must be a mapping of keys, e.g. "
        "'takeoff: {z: 5}', got number 5"
    )


def test_land_needs_both_coordinates(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - land: {x: 1}\n")
    assert str(e).startswith(f"{src}: item 1 (land): key 'y' is missing (give both x and y")


def test_file_not_found(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(MissionFileError) as info:
        load_mission(path)
    assert str(info.value) == f"{path}: file not found"


def test_invalid_yaml_names_line_and_column(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: t\nitems:\n  - takeoff: {z: 5\n  - land: {}\n")
    assert str(e).startswith(f"{src}: invalid YAML at line ")
    assert "column" in str(e)


def test_duplicate_keys_are_errors(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - waypoint: {x: 1, x: 2, y: 2, z: 3}\n")
    assert str(e).startswith(f"{src}: invalid YAML at line 3")
    assert "duplicate key 'x'" in str(e)


@pytest.mark.parametrize(("text", "got"), [("- a\n- b\n", "a list"), ("just text\n", "string")])
def test_top_level_not_a_mapping(tmp_path: Path, text: str, got: str) -> None:
    src, e = error_of(tmp_path, text)
    assert str(e).startswith(
        f"{src}: the top level must be a mapping with 'name' and 'items' keys, got {got}"
    )


def test_empty_file(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "# nothing\n")
    assert str(e) == f"{src}: the file is empty"


def test_version_must_be_1(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "version: 2\n" + HEAD + "  - rtl: {}\n")
    assert str(e) == f"{src}: key 'version' must be 1 (the only format version), got number 2"
    ok = load_mission(write(tmp_path, "version: 1\n" + HEAD + "  - rtl: {}\n", "ok.yaml"))
    assert ok.items == (ReturnToLaunch(),)


def test_name_required_and_a_string(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "items:\n  - rtl: {}\n")
    assert str(e) == f"{src}: key 'name' is missing (it is required)"
    src, e = error_of(tmp_path, "name: 3\nitems:\n  - rtl: {}\n")
    assert str(e) == f"{src}: key 'name' must be a string, got number 3"


def test_home_checks(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: t\nhome: {lat_deg: 91, lon_deg: 0, alt_m: 0}\n"
                                "items:\n  - rtl: {}\n")
    assert str(e) == f"{src}: home: key 'lat_deg' must be between -90 and 90 degrees, got 91"
    src, e = error_of(tmp_path, "name: t\nhome: {lat: 1}\nitems:\n  - rtl: {}\n")
    assert str(e).startswith(f"{src}: home: key 'lat' is not allowed (allowed: lat_deg,")
    src, e = error_of(tmp_path, "name: t\nhome: {lat_deg: 1, lon_deg: 2}\nitems:\n  - rtl: {}\n")
    assert str(e) == f"{src}: home: key 'alt_m' is missing (it is required)"


# --------------------------------------------------------------------------- YAML 1.2, writer


def test_duplicate_key_names_the_first_line(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, HEAD + "  - takeoff: {z: 5}\n  - waypoint: {x: 1, y: 2,\n"
                                       "      z: 3, x: 4}\n")
    assert str(e) == (f"{src}: invalid YAML at line 5, column 13: duplicate key 'x' "
                      "(first at line 4)")


def test_duplicate_top_level_key(tmp_path: Path) -> None:
    src, e = error_of(tmp_path, "name: a\nitems:\n  - rtl: {}\nname: b\n")
    assert str(e) == (f"{src}: invalid YAML at line 4, column 1: duplicate key 'name' "
                      "(first at line 1)")


def test_yaml_1_2_words_are_strings_not_booleans(tmp_path: Path) -> None:
    # YAML 1.1 (PyYAML) would read 'yes' and 'on' as true; YAML 1.2 reads them as words.
    m = load_mission(write(tmp_path, "name: on\n" + "items:\n  - rtl: {}\n", "on.yaml"))
    assert m.name == "on"
    src, e = error_of(tmp_path, HEAD + "  - waypoint: {x: 1, y: 0, z: 5, step: yes}\n")
    assert str(e) == f"{src}: item 1 (waypoint): key 'step' must be true or false, " \
                     "got string 'yes'"


def test_dumped_files_read_the_same_in_yaml_1_1(tmp_path: Path) -> None:
    """PyYAML (YAML 1.1) reads what dump_mission writes as our YAML 1.2 reader does."""
    import yaml

    m = Mission(name="on", description="off", speed_m_s=2.5, acceptance_radius_m=1e-5,
                items=(Waypoint(-1.25, 3.0e-7, 1e20, yaw_deg=-90.0, step=True), Land()))
    text = dump_mission(m)
    again = parse_mission(yaml.safe_load(text), "x")
    assert again.items == m.items and again.name == "on" and again.description == "off"
    assert again.acceptance_radius_m == 1e-5


def test_dump_keeps_the_shipped_layout() -> None:
    text = dump_mission(load_mission(MISSIONS / "square.yaml"))
    assert text.splitlines()[:3] == ["version: 1", "name: square",
                                     "description: Square track, Table 3 of the paper"]
    assert "home: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488}" in text
    assert "items:\n  - takeoff: {z: 5}\n  - waypoint: {x: 5, y: 0, z: 5}\n" in text
    assert text.endswith("  - land: {}\n")


def test_save_mission_is_atomic(tmp_path: Path) -> None:
    from autopilot.mission.yaml_dump import save_mission

    path = tmp_path / "m.yaml"
    path.write_text("old\n")
    with pytest.raises(TypeError, match="not a mission item"):
        save_mission(path, Mission(name="bad", items=("nope",)))  # type: ignore[arg-type]
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["m.yaml"]
    m = load_mission(MISSIONS / "square.yaml")
    save_mission(path, m)
    assert load_mission(path).items == m.items


@pytest.mark.parametrize(("text", "words"), [
    ("name: t\x07\nitems: []\n", "invalid YAML at character 8: unacceptable character"),
    ("name: " + "[" * 3000 + "]" * 3000 + "\n", "invalid YAML: nested too deeply"),
])
def test_unreadable_yaml_is_one_clear_line(tmp_path: Path, text: str, words: str) -> None:
    src, e = error_of(tmp_path, text)
    assert str(e).startswith(f"{src}: {words}") and "\n" not in str(e)
