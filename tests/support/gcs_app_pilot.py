"""Driving the Textual ground station in tests: key presses as the terminal delivers
them, waiting for what the app shows, reading its widgets, and the snapshot of a
connected vehicle."""

from __future__ import annotations

import asyncio
import io
from collections.abc import Callable
from pathlib import Path

import pytest
from rich.console import Console
from textual import events
from textual.widgets import DataTable

from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.app import GcsApp
from gcs.ui.screens.confirm import ConfirmScreen

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
SIZE = (170, 48)
"""The terminal the app runs in (columns, rows)."""
REAL32 = 9
"""MAV_PARAM_TYPE_REAL32."""
CHARS = {"enter": "\r", "escape": "\x1b", "tab": "\t"}
WAIT_S = 30.0
"""How long ``wait_until`` lets the app run: a generous bound for a shared, loaded
machine (a hang fails), not a timing check."""


START_S = 90.0
"""The bound for a starting ``autopilot`` process to be heard: its start-up (imports,
compiled kernels) is the slowest step on a loaded machine."""


def text_of(widget) -> str:
    """What a Static-like widget shows, as plain text."""
    content = widget.content
    if isinstance(content, str):
        return content
    console = Console(width=200, file=io.StringIO(), color_system=None)
    with console.capture() as capture:
        console.print(content)
    return capture.get()


def table_column(table: DataTable, column: str) -> list[str]:
    return [str(table.get_cell(row, column)) for row in table.rows]


async def wait_until(pilot, predicate: Callable[[], bool], what: str,
                     timeout_s: float = WAIT_S, detail: Callable[[], object] | None = None,
                     ) -> None:
    """Let the app run until ``predicate()`` holds; fail naming ``what`` (and showing
    ``detail()``) if it still does not after ``timeout_s``."""
    loop_time = asyncio.get_running_loop().time
    end = loop_time() + timeout_s
    while not predicate():
        if loop_time() >= end:
            extra = f"\n{detail()}" if detail is not None else ""
            pytest.fail(f"timed out after {timeout_s:g} s waiting for {what}{extra}")
        await pilot.pause(0.02)


def confirm_shown(app: GcsApp) -> bool:
    """The confirmation screen is up and composed (its question label mounted)."""
    return isinstance(app.screen, ConfirmScreen) and bool(
        app.screen.query("#confirm-question"))


async def press(app, pilot, *keys: str) -> None:
    """Key presses as the terminal driver delivers them. (``pilot.press`` waits for the
    process to go idle, up to 2 s a key; the link thread at 2000 msg/s never lets it.)"""
    for key in keys:
        app.post_message(events.Key(key, key if len(key) == 1 else CHARS.get(key)))
        await pilot.pause(0.01)


async def ask_to_start(app: GcsApp, pilot) -> None:
    """Press Start and wait for the confirmation (the log shown if it never comes)."""
    await press(app, pilot, "s")
    await wait_until(pilot, lambda: confirm_shown(app), "the confirmation",
                     detail=lambda: app.flight.log_panel.texts)


def connected(**kw) -> Snapshot:
    base = dict(connected=True, ever_connected=True, heartbeat_age_s=0.2, sysid=1, compid=1,
                msg_rate_hz=180.0, mode="STABILIZE", custom_mode=0, ctrl_type=0,
                landed_state="ON_GROUND", system_status="STANDBY", vehicle_time_s=10.0,
                pos_ned=(0.0, 0.0, 0.0), vel_ned=(0.0, 0.0, 0.0))
    base.update(kw)
    return Snapshot(**base)
