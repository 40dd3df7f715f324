"""The lookup of a compiled kernel by plant kind and CTRL_TYPE, shared by the tables of
``closed_loop``, ``sensed_loop`` and ``sensed_swarm``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

Entry = TypeVar("Entry")


def entry_for(entries: Mapping[tuple[int, int], Entry], plant: int, ctrl: int) -> Entry:
    """The entry of plant kind ``plant`` and ``CTRL_TYPE`` ``ctrl``; ValueError naming
    both if the table has none."""
    try:
        return entries[int(plant), int(ctrl)]
    except KeyError:
        raise ValueError(f"no closed loop for plant kind {plant!r} and CTRL_TYPE "
                         f"{ctrl!r}") from None
