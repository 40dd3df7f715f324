"""``jump``: go on at another item ``repeat`` times (-1: for ever), then continue after
the jump.

YAML names the target by its number (``item``, from 1); the model by its index into
``Mission.items`` (from 0).  MAVLink: DO_JUMP (177), frame MISSION: param1 the target
item's first seq, param2 the repeat count; decoding maps the seq back to the index of
the item it names (a placeholder's: the next flown item; the home item's: the first).
Flown by the navigator, counted from its start (a 'jumped' event names the target).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from autopilot.mission.items.kind import (
    NO_POSITION,
    ItemDecoder,
    ItemEncoder,
    ItemKind,
    MavCommand,
    MavFields,
    Pairs,
    Row,
    SeqMap,
)
from autopilot.mission.items.pilot import Pilot
from autopilot.mission.mav_frames import FRAME_MISSION, MissionCodecError
from autopilot.mission.model import MissionItem
from autopilot.mission.yaml_check import Place, read_whole

CMD_DO_JUMP = 177


@dataclass(frozen=True)
class Jump(MissionItem):
    """Go on at item ``target`` (index into ``Mission.items``, from 0) ``repeat`` times
    (-1: for ever), then continue after the jump (DO_JUMP)."""

    target: int
    repeat: int


def parse(place: Place, p: Mapping[str, Any]) -> Jump:
    item = read_whole(place, p, "item", required=True, minimum=1)
    return Jump(target=item - 1, repeat=read_whole(place, p, "repeat", required=True,
                                                   minimum=-1))


def check(item: Jump, index: int, items: Sequence[Any], place: Place) -> None:
    """The jump names another item of the mission."""
    if item.target >= len(items):
        raise place.fail(f"key 'item' must name an item of the mission (1..{len(items)}), "
                         f"got {item.target + 1}", key="item")
    if item.target == index:
        raise place.fail("key 'item' names the jump itself, which would never end",
                         key="item")


def dump(item: Jump) -> Pairs:
    return [("item", float(item.target + 1)), ("repeat", float(item.repeat))]


def encode(item: Jump, enc: ItemEncoder) -> None:
    seq = enc.add(CMD_DO_JUMP, FRAME_MISSION, param2=float(item.repeat))

    def aim(first_seq: Sequence[int]) -> None:
        if not 0 <= item.target < len(first_seq):
            raise MissionCodecError(f"jump to item {item.target + 1}: the mission has "
                                    f"items 1..{len(first_seq)}")
        enc.patch(seq, param1=float(first_seq[item.target]))

    enc.after_all(aim)


def decode(mav: MavFields, dec: ItemDecoder) -> Jump:
    target = dec.whole(mav, "target seq param1", mav.param1, 0)
    repeat = dec.whole(mav, "repeat count param2", mav.param2, -1)
    return Jump(target=target, repeat=repeat)  # target: a seq until resolve


def resolve(item: Jump, mav: MavFields, seqs: SeqMap, dec: ItemDecoder) -> Jump:
    """The decoded jump's target seq as the index of the mission item it names."""
    at = max(item.target - seqs.first, 0)
    if item.target >= seqs.first + seqs.count:
        raise dec.fail(mav, f"jump target seq {item.target} is not in the mission "
                            f"(seq {seqs.first}..{seqs.first + seqs.count - 1})")
    if at == seqs.position:
        raise dec.fail(mav, "a jump to itself would never end")
    if seqs.index_at[at] >= seqs.flown:
        raise dec.fail(mav, f"jump target seq {item.target} flies nothing")
    return Jump(target=seqs.index_at[at], repeat=item.repeat)


def fly(item: Jump, pilot: Pilot) -> None:
    pilot.jump(item.target, item.repeat)


def row(item: Jump) -> Row:
    times = "for ever" if item.repeat < 0 else f"x{item.repeat}"
    return "jump", "-", "-", "-", f"jump to {item.target + 1} ({times})"


KIND = ItemKind(
    key="jump", item_type=Jump, yaml_keys=("item", "repeat"), yaml_example="{item: 2, repeat: 3}",
    parse=parse, dump=dump,
    commands=(MavCommand(CMD_DO_JUMP, "DO_JUMP", frozenset({3, 4, 5, 6, 7}), NO_POSITION),),
    encode=encode, decode=decode, fly=fly, row=row, check=check, resolve=resolve,
)
