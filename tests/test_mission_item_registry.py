"""The mission item registry: a kind registered from outside the package is read, written,
sent over MAVLink, flown and shown like the shipped ones; the shipped kinds cover every
MAV_CMD the codec has always accepted."""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from autopilot.flight.navigator import Navigator
from autopilot.mission.codec import mav_items_to_mission, mission_to_mav_items
from autopilot.mission.items import registry
from autopilot.mission.items.kind import (
    POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
    cell,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.items.takeoff import Takeoff
from autopilot.mission.model import Home, Mission, MissionItem
from autopilot.mission.wire import ACCEPTED, check_item
from autopilot.mission.yaml_check import Place, read_non_negative, read_number
from autopilot.mission.yaml_dump import dump_mission
from autopilot.mission.yaml_file import parse_mission
from autopilot.mission.yaml_text import parse_yaml_text
from gcs.files.mission_plan import item_summary

CMD_USER_1 = 31010
"""MAV_CMD_USER_1: free for a vehicle's own commands."""

ACCEPTED_BEFORE = frozenset({
    16, 17, 18, 19, 20, 21, 22, 82, 93, 115, 177, 178, 189, 195, 197, 201,  # flown
    181, 182, 183, 184, 202, 203, 204, 205, 206, 214, 530, 531, 532, 1000, 1001,  # payload
    2000, 2001, 2500, 2501,
})
"""The MAV_CMDs the codec decoded before the item kinds had their own modules."""


@dataclass(frozen=True)
class PrecisionHover(MissionItem):
    """Fly to a point and hover there ``seconds``."""

    north_m: float
    east_m: float
    alt_m: float
    seconds: float


def parse(place: Place, p: Mapping[str, Any]) -> PrecisionHover:
    return PrecisionHover(read_number(place, p, "x", required=True),
                          read_number(place, p, "y", required=True),
                          read_non_negative(place, p, "z", "m", required=True),
                          read_non_negative(place, p, "seconds", "s", required=True))


def dump(item: PrecisionHover) -> Pairs:
    return [("x", item.north_m), ("y", item.east_m), ("z", item.alt_m),
            ("seconds", item.seconds)]


def encode(item: PrecisionHover, enc: ItemEncoder) -> None:
    enc.add(CMD_USER_1, param1=item.seconds,
            **enc.position(item.north_m, item.east_m, item.alt_m))


def decode(mav: MavFields, dec: ItemDecoder) -> PrecisionHover:
    north, east = dec.horizontal(mav, optional=False)
    seconds = dec.param(mav, "hover time param1", mav.param1, minimum=0.0, unit="s")
    return PrecisionHover(north, east, dec.altitude(mav), seconds)


def fly(item: PrecisionHover, pilot: Pilot) -> None:
    yaw, _ = pilot.begin()
    end = (item.north_m, item.east_m, -item.alt_m)
    pilot.line(pilot.here, end, pilot.speed_m_s, yaw, yaw)
    pilot.hold(end, yaw, item.seconds)


def row(item: PrecisionHover) -> Row:
    return ("hover", cell(item.north_m), cell(item.east_m), cell(item.alt_m),
            f"{item.seconds:g} s")


HOVER = ItemKind(
    key="precision_hover", item_type=PrecisionHover, yaml_keys=("x", "y", "z", "seconds"),
    yaml_example="{x: 1, y: 2, z: 3, seconds: 4}", parse=parse, dump=dump,
    commands=(MavCommand(CMD_USER_1, "USER_1", frozenset({2, 3, 4}), POSITION),),
    encode=encode, decode=decode, fly=fly, row=row,
)


@pytest.fixture
def hover_kind() -> Iterator[ItemKind]:
    """The toy kind, registered for one test."""
    registry.register(HOVER)
    try:
        yield HOVER
    finally:
        registry.unregister(HOVER.key)


MISSION = Mission("hover", (Takeoff(3.0), PrecisionHover(4.0, -2.5, 3.0, 1.5)), speed_m_s=2.0,
                  home=Home())


def test_a_registered_kind_round_trips_through_yaml(hover_kind: ItemKind) -> None:
    text = dump_mission(MISSION)
    assert "  - precision_hover: {x: 4, y: -2.5, z: 3, seconds: 1.5}\n" in text
    back = parse_mission(parse_yaml_text(text, "m.yaml"), "m.yaml")
    assert back == MISSION
    assert "precision_hover" in registry.keys()
    bad = "name: t\nitems:\n  - precision_hover: {x: 1, y: 2, z: 3, secs: 4}\n"
    with pytest.raises(ValueError, match=r"^m.yaml: item 1 \(precision_hover\): key 'secs' "
                                         r"is not allowed \(allowed: x, y, z, seconds\); "
                                         r"did you mean 'seconds'\?"):
        parse_mission(parse_yaml_text(bad, "m.yaml"), "m.yaml")


@pytest.mark.parametrize("frame", ["global_relative", "global", "local"])
def test_a_registered_kind_round_trips_through_mavlink(hover_kind: ItemKind, frame: str
                                                       ) -> None:
    items = mission_to_mav_items(MISSION, Home(), frame)
    (hover,) = [i for i in items if i.command == CMD_USER_1]
    assert (hover.seq, hover.param1) == (2, 1.5)  # after the cruise speed and the takeoff
    p = (hover.param1, hover.param2, hover.param3, hover.param4, hover.x, hover.y, hover.z)
    assert check_item(hover.frame, hover.command, p) == ACCEPTED
    assert check_item(2, hover.command, p) != ACCEPTED  # it needs a position
    back = mav_items_to_mission(items, Home(), seq0_is_home=False)
    assert back.items[0] == MISSION.items[0] and back.speed_m_s == 2.0
    got = back.items[1]  # lat/lon are degE7: about 1 cm
    assert isinstance(got, PrecisionHover) and (got.alt_m, got.seconds) == (3.0, 1.5)
    assert (got.north_m, got.east_m) == pytest.approx((4.0, -2.5), abs=0.01)


def test_a_registered_kind_is_flown_and_shown(hover_kind: ItemKind) -> None:
    nav = Navigator(MISSION)
    events = nav.start(0.0, np.zeros(3), 0.0)
    t, flown = 0.0, []
    while not nav.done and t < 60.0:
        t += 0.05
        ref = nav.reference(np.array([t]))[0]
        events += nav.update(t, ref[:3], ref[3:6], landed=False)
        flown.append((t, nav.index, ref[:3].copy()))
    assert nav.done
    assert [e.kind for e in events if e.index == 1] == ["started", "reached"]
    held = [pos for tt, index, pos in flown if index == 1]
    assert held[-1] == pytest.approx([4.0, -2.5, -3.0], abs=1e-9)
    start = next(e.t_s for e in events if e.kind == "started" and e.index == 1)
    end = next(e.t_s for e in events if e.kind == "reached" and e.index == 1)
    leg = math.hypot(4.0, 2.5) / 2.0
    assert end - start >= leg + 1.5  # the line at 2 m/s, then the 1.5 s hover
    assert registry.plan_row(MISSION.items[1]) == ("hover", "4", "-2.5", "3", "1.5 s")
    assert item_summary(MISSION.items[1]) == ("hover", "4", "-2.5", "3", "1.5 s")


def test_unregistered_kinds_are_refused_and_shown_by_their_fields() -> None:
    assert not registry.is_item(MISSION.items[1])
    with pytest.raises(TypeError, match="not a mission item"):
        mission_to_mav_items(MISSION, Home())
    with pytest.raises(ValueError, match=r"unknown item kind 'precision_hover'"):
        parse_mission({"name": "t", "items": [{"precision_hover": {}}]}, "m.yaml")
    assert registry.plan_row(MISSION.items[1]) == ("precision_hover", "4", "-2.5", "3",
                                                   "seconds 1.5")


def test_a_kind_cannot_take_a_key_class_or_command_twice(hover_kind: ItemKind) -> None:
    with pytest.raises(ValueError, match="already registered"):
        registry.register(HOVER)
    with pytest.raises(ValueError, match="MAV_CMD 16 is already decoded by kind 'waypoint'"):
        registry.register(ItemKind(**{**HOVER.__dict__, "key": "other", "item_type": int,
                                      "commands": (MavCommand(16, "X", frozenset()),)}))


def test_the_shipped_kinds_cover_every_command_the_codec_accepted() -> None:
    shipped = {c.number for kind in registry.KINDS for c in kind.commands}
    assert shipped == ACCEPTED_BEFORE
    for number in ACCEPTED_BEFORE:
        kind, accepts = registry.command_kind(number)
        assert kind in registry.KINDS and accepts.number == number
    assert [k.key for k in registry.KINDS] == [
        "takeoff", "waypoint", "lissajous", "land", "rtl", "delay", "change_speed",
        "loiter_unlimited", "loiter_turns", "spline_waypoint", "condition_yaw", "roi",
        "roi_none", "jump", "land_start", "command"]
    assert {type(k.item_type) for k in registry.KINDS} == {type}
    assert all(issubclass(k.item_type, MissionItem) for k in registry.KINDS)
