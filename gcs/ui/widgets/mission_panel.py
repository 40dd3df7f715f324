"""Mission panel: the mission files, the selected file's items, its geofence and rally
points, transfer progress, and which item the vehicle is flying (▶) or has reached (✓).

Every item kind has a row: the newer ones (loiter turns, spline waypoints, yaw, ROI,
jumps, land start, camera and servo commands) with a readable detail, and an item class
the GCS does not know by its class name (``gcs.files.mission_plan.item_summary``). The fence
line (``#mission-fence``, hidden when there is neither) counts the fence's polygons and
circles, inclusion and exclusion, and the rally points.

A broken file shows its loader error (file, item and key) and leaves nothing selected,
so nothing can be uploaded from it.
"""

from __future__ import annotations

import time
from pathlib import Path

from pymavlink.dialects.v20.ardupilotmega import MISSION_STATE_COMPLETE
from textual.app import ComposeResult
from textual.containers import Vertical
from textual.message import Message
from textual.widgets import DataTable, Label, OptionList, ProgressBar
from textual.widgets.option_list import Option

from autopilot.mission.file_error import MissionFileError
from autopilot.mission.fleet_file import is_fleet_file
from autopilot.mission.interchange import load_any_mission
from autopilot.mission.model import Mission
from gcs.files.mission_plan import UploadPlan, fence_summary, item_summary
from gcs.link.events import TransferEvent
from gcs.protocol.vehicle_state import Snapshot
from gcs.ui.widgets.base import Replaceable, Throttle

MISSION_SUFFIXES = (".yaml", ".yml", ".plan", ".waypoints", ".wpl", ".txt")
COLUMNS = ("state", "#", "kind", "x", "y", "z", "detail")


def mission_files(folder: Path) -> list[Path]:
    """Mission files in ``folder`` (README, other text files that are not WPL, and fleet
    files left out)."""
    if not folder.is_dir():
        return []
    out = []
    for p in sorted(folder.iterdir()):
        if not p.is_file() or p.suffix.lower() not in MISSION_SUFFIXES:
            continue
        if p.suffix.lower() == ".txt" and not _is_wpl(p):
            continue
        if is_fleet_file(p):  # many vehicles' missions: `gcs fly FLEET.yaml`
            continue
        out.append(p)
    return out


def _is_wpl(path: Path) -> bool:
    try:
        with path.open(encoding="utf-8", errors="replace") as fh:
            return fh.readline().startswith("QGC WPL")
    except OSError:
        return False


def fence_line(mission: Mission | None) -> str:
    """'fence: 1 inclusion polygon; rally: 2 points' ('' without fence and rally points)."""
    if mission is None:
        return ""
    parts = []
    if mission.fence is not None and fence_summary(mission.fence) != "none":
        parts.append(f"fence: {fence_summary(mission.fence)}")
    if mission.rally:
        n = len(mission.rally)
        parts.append(f"rally: {n} point{'s' if n != 1 else ''}")
    return "; ".join(parts)


def item_states(plan: UploadPlan | None, snap: Snapshot) -> dict[int, str]:
    """File item index -> '▶' (being flown) or '✓' (reached) for the plan's mission: reached
    when the vehicle said so (MISSION_ITEM_REACHED), has gone past it (MISSION_CURRENT) or
    reports the mission complete (MISSION_CURRENT.mission_state)."""
    if plan is None or snap.mission_seq is None:
        return {}
    last_seq: dict[int, int] = {}
    for seq, index in enumerate(plan.item_of_seq):
        if index is not None:
            last_seq[index] = seq
    current = plan.file_index(snap.mission_seq)
    flying = snap.armed or bool(snap.reached)
    complete = snap.mission_state == MISSION_STATE_COMPLETE  # every item, whichever
    states = {}                                              # MISSION_ITEM_REACHED was lost
    for index, seq in last_seq.items():
        if complete or seq in snap.reached or (flying and snap.mission_seq > seq):
            states[index] = "✓"
    if snap.armed and current is not None and current not in states:
        states[current] = "▶"
    return states


class MissionPanel(Vertical):
    """Files, items table, fence line, progress bar and status line (see module doc)."""

    DEFAULT_CSS = """
    #mission-fence {
        height: auto;
        padding: 0 1;
        color: $warning;
    }
    """

    class Update(Replaceable):
        """The latest snapshot (current and reached items)."""

        def __init__(self, snapshot: Snapshot) -> None:
            super().__init__()
            self.snapshot = snapshot

    class Progress(Message):
        """Transfer progress; a newer one replaces an unfinished older one."""

        def __init__(self, event: TransferEvent) -> None:
            super().__init__()
            self.event = event

        def can_replace(self, message: Message) -> bool:
            return isinstance(message, MissionPanel.Progress) and not self.event.finished

    class PlanChanged(Message):
        """The vehicle's mission as the GCS knows it (None: cleared)."""

        def __init__(self, plan: UploadPlan | None) -> None:
            super().__init__()
            self.plan = plan

    class Selected(Message):
        """Posted by the panel: a file was selected (``mission`` None if it is broken)."""

        def __init__(self, path: Path, mission: Mission | None, error: str | None) -> None:
            super().__init__()
            self.path, self.mission, self.error = path, mission, error

    def __init__(self, folder: Path, *, id: str | None = None) -> None:  # noqa: A002
        super().__init__(id=id)
        self.folder = Path(folder)
        self.border_title = f"Mission ({self.folder.name}/)"
        self.files = mission_files(self.folder)
        self.selected_path: Path | None = None
        self.selected_mission: Mission | None = None
        self.selected_error: str | None = None
        self.shown: Mission | None = None
        self.plan: UploadPlan | None = None
        self.states: dict[int, str] = {}
        self._snapshot: Snapshot | None = None
        self.throttle = Throttle()

    def compose(self) -> ComposeResult:
        options = [Option(p.name, id=str(i)) for i, p in enumerate(self.files)]
        yield OptionList(*options, id="mission-files")
        table = DataTable(id="mission-items", cursor_type="row", zebra_stripes=True)
        yield table
        yield Label("", id="mission-fence")
        yield ProgressBar(total=1, id="mission-progress", show_eta=False)  # not animated
        yield Label("no mission file selected", id="mission-status")

    def on_mount(self) -> None:
        self.query_one("#mission-fence", Label).display = False
        table = self.query_one(DataTable)
        for name in COLUMNS:
            table.add_column(name, key=name)
        if not self.files:
            self._status(f"no mission files in {self.folder}", "error")
        else:
            self.query_one(OptionList).highlighted = 0

    def _status(self, text: str, level: str = "info") -> None:
        label = self.query_one("#mission-status", Label)
        label.update(text)
        label.set_class(level == "error", "error")

    # ---- selection -----------------------------------------------------------------

    def on_option_list_option_highlighted(self, event: OptionList.OptionHighlighted) -> None:
        event.stop()
        if event.option_id is not None:
            self.select(self.files[int(event.option_id)])

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()

    def select(self, path: Path) -> None:
        """Load a file and show it (or its error)."""
        self.selected_path = path
        try:
            mission = load_any_mission(path)
        except MissionFileError as exc:
            self.selected_mission, self.selected_error = None, str(exc)
            self._show(None)
            self._status(str(exc), "error")
        else:
            self.selected_mission, self.selected_error = mission, None
            self._show(mission)
            self._status(f"{path.name}: {mission.name}, {len(mission.items)} items"
                         + (f" - {mission.description}" if mission.description else ""))
        self.post_message(self.Selected(path, self.selected_mission, self.selected_error))

    def _show(self, mission: Mission | None) -> None:
        table = self.query_one(DataTable)
        table.clear()
        self.shown = mission
        self.states = {}
        fence = self.query_one("#mission-fence", Label)
        fence.update(fence_line(mission))
        fence.display = bool(fence_line(mission))
        if mission is None:
            return
        for i, item in enumerate(mission.items):
            table.add_row("", str(i + 1), *item_summary(item), key=str(i))
        self._mark()

    # ---- vehicle -------------------------------------------------------------------

    def on_mission_panel_update(self, message: MissionPanel.Update) -> None:
        message.stop()
        self._snapshot = message.snapshot
        if self.throttle.due(time.monotonic()):
            self._mark()

    def repaint(self) -> None:
        """Show a deferred update (the app's repaint tick)."""
        if self.throttle.flush(time.monotonic()):
            self._mark()

    def _mark(self) -> None:
        snap = self._snapshot
        if snap is None or self.shown is None:
            return
        plan = self.plan if self.plan is not None and self.plan.mission == self.shown else None
        states = item_states(plan, snap)
        if states == self.states:
            return
        table = self.query_one(DataTable)
        for i in set(states) | set(self.states):
            if i < len(self.shown.items):
                table.update_cell(str(i), "state", states.get(i, ""))
        self.states = states

    def on_mission_panel_progress(self, message: MissionPanel.Progress) -> None:
        message.stop()
        ev = message.event
        bar = self.query_one(ProgressBar)
        bar.update(total=max(ev.total, 1), progress=ev.done if ev.total else 0)
        if not ev.finished:
            self._status(f"{ev.kind}: {ev.done}/{ev.total}")
        elif ev.error is None:
            bar.update(total=max(ev.total, 1), progress=max(ev.total, 1))
            self._status(f"{ev.kind} done ({ev.total} items)")
        else:
            self._status(f"{ev.kind} failed: {ev.error}", "error")

    def on_mission_panel_plan_changed(self, message: MissionPanel.PlanChanged) -> None:
        message.stop()
        self.plan = message.plan
        if message.plan is not None and message.plan.mission != self.shown:
            self._show(message.plan.mission)
            extra = fence_line(message.plan.mission)
            self._status(f"vehicle mission: {len(message.plan.mission.items)} items "
                         "(downloaded)" + (f"; {extra}" if extra else ""))
        self.states = {}
        self._mark()
