"""Fleet files: which mission each vehicle flies, and when (autopilot.mission.fleet_file)."""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import is_fleet_file, load_fleet

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


def test_the_shipped_fleet_flies_three_squares_ten_seconds_apart():
    fleet = load_fleet(MISSIONS / "fleet_square.yaml")
    assert fleet.name == "fleet_square"
    assert fleet.sysids == (1, 2, 3)
    assert [e.start_offset_s for e in fleet.entries] == [0.0, 10.0, 20.0]
    assert all(e.mission.name == "square" for e in fleet.entries)
    assert all(e.mission_path == MISSIONS / "square.yaml" for e in fleet.entries)


def test_fleet_files_are_told_from_missions(tmp_path):
    assert is_fleet_file(MISSIONS / "fleet_square.yaml")
    assert not is_fleet_file(MISSIONS / "square.yaml")
    (tmp_path / "broken.yaml").write_text("vehicles: [")
    assert not is_fleet_file(tmp_path / "broken.yaml")
    assert not is_fleet_file(tmp_path / "missing.yaml")


def write(tmp_path: Path, body: str) -> Path:
    (tmp_path / "square.yaml").write_text((MISSIONS / "square.yaml").read_text())
    path = tmp_path / "fleet.yaml"
    path.write_text(body)
    return path


@pytest.mark.parametrize(("body", "message", "entry", "key"), [
    ("vehicles:\n  - {sysid: 1, mission: square.yaml}\n"
     "  - {sysid: 1, mission: square.yaml}\n",
     "vehicle 2: key 'sysid': sysid 1 is already vehicle 1", 2, "sysid"),
    ("vehicles:\n  - {sysid: 0, mission: square.yaml}\n",
     "vehicle 1: key 'sysid' must be a whole number 1..250, got 0", 1, "sysid"),
    ("vehicles:\n  - {sysid: 2.5, mission: square.yaml}\n",
     "vehicle 1: key 'sysid' must be a whole number 1..250, got 2.5", 1, "sysid"),
    ("vehicles:\n  - {mission: square.yaml}\n",
     "vehicle 1: key 'sysid' is missing (it is required)", 1, "sysid"),
    ("vehicles:\n  - {sysid: 1, mission: nope.yaml}\n",
     "vehicle 1: key 'mission': ", 1, "mission"),
    ("vehicles:\n  - {sysid: 1, mission: square.yaml, start_offset_s: -1}\n",
     "vehicle 1: key 'start_offset_s' must be >= 0 s, got -1", 1, "start_offset_s"),
    ("vehicles:\n  - {sysid: 1, mission: square.yaml, offset: 3}\n",
     "vehicle 1: key 'offset' is not allowed (allowed: sysid, mission, start_offset_s)", 1,
     "offset"),
    ("vehicles:\n  - 3\n", "vehicle 1: must be a mapping", 1, None),
    ("vehicles: []\n", "key 'vehicles' is empty", None, "vehicles"),
    ("version: 2\nvehicles: []\n", "key 'version' must be 1", None, "version"),
    ("vehicle: []\n", "top-level key 'vehicle' is not allowed", None, "vehicle"),
])
def test_errors_name_the_file_the_entry_and_the_key(tmp_path, body, message, entry, key):
    path = write(tmp_path, body)
    with pytest.raises(MissionFileError) as info:
        load_fleet(path)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and message in text, text
    assert info.value.key == key
    if entry is not None:
        assert f"vehicle {entry}" in text


def test_a_missing_mission_is_named_with_its_path(tmp_path):
    path = write(tmp_path, "vehicles:\n  - {sysid: 4, mission: sub/none.yaml}\n")
    with pytest.raises(MissionFileError, match=r"none\.yaml: file not found"):
        load_fleet(path)
