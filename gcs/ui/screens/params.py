"""The parameters screen: the vehicle's table, a filter, and an editor that validates the
value, sends PARAM_SET and shows the vehicle's echo (or that it kept its own value)."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal
from textual.message import Message
from textual.screen import Screen
from textual.widgets import Button, DataTable, Footer, Header, Input, Label

from gcs.link.events import ParamEvent
from gcs.link.interface import GroundLink
from gcs.protocol.param_client import ParamEntry, parse_value, same_value

TYPE_NAMES = {1: "uint8", 2: "int8", 3: "uint16", 4: "int16", 5: "uint32", 6: "int32",
              9: "float"}


class ParamsScreen(Screen):
    """List, filter and edit parameters (see module doc)."""

    BINDINGS = [
        Binding("escape", "back", "Back"),
        Binding("ctrl+r", "refresh", "Reload"),
        Binding("ctrl+f", "focus_filter", "Filter"),
    ]

    class ParamUpdate(Message):
        """A PARAM_VALUE arrived (from the link's thread)."""

        def __init__(self, event: ParamEvent) -> None:
            super().__init__()
            self.event = event

        def can_replace(self, message: Message) -> bool:
            return (isinstance(message, ParamsScreen.ParamUpdate) and not self.event.echo
                    and message.event.entry.name == self.event.entry.name)

    def __init__(self, link: GroundLink) -> None:
        super().__init__(id="params")
        self.link = link
        self.entries: dict[str, ParamEntry] = {}
        self.editing: str | None = None
        self.pending: tuple[str, float] | None = None

    def compose(self) -> ComposeResult:
        yield Header()
        yield Input(placeholder="filter by name (e.g. CTRL, WPNAV, _KP)", id="param-filter")
        yield DataTable(id="param-table", cursor_type="row", zebra_stripes=True)
        with Horizontal(id="param-editor"):
            yield Label("select a parameter", id="param-name")
            yield Input(placeholder="new value", id="param-value")
            yield Button("Set", id="param-set", compact=True)
        yield Label("", id="param-status")
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for name in ("name", "value", "type", "index"):
            table.add_column(name, key=name)
        self.entries.update(self.link.param_table())
        self._rebuild()
        self._fetch_if_needed()
        table.focus()

    def on_screen_resume(self) -> None:
        table = self.link.param_table()
        if table != {k: self.entries.get(k) for k in table}:
            self.entries.update(table)
            self._rebuild()
        self._fetch_if_needed()

    def _fetch_if_needed(self) -> None:
        if not self.link.params.complete:
            self.link.fetch_params()
            self._status("fetching the parameter table ...")

    def _status(self, text: str, level: str = "info") -> None:
        label = self.query_one("#param-status", Label)
        label.update(text)
        label.set_class(level == "error", "error")
        label.set_class(level == "ok", "ok")

    @property
    def status_text(self) -> str:
        return str(self.query_one("#param-status", Label).render())

    # ---- table ---------------------------------------------------------------------

    def _visible(self, entry: ParamEntry) -> bool:
        text = self.query_one("#param-filter", Input).value.strip().upper()
        return not text or text in entry.name.upper()

    def _rebuild(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        for entry in sorted(self.entries.values(), key=lambda e: (e.index, e.name)):
            if self._visible(entry):
                table.add_row(*self._cells(entry), key=entry.name)

    @staticmethod
    def _cells(entry: ParamEntry) -> tuple[str, str, str, str]:
        return (entry.name, entry.text(), TYPE_NAMES.get(entry.param_type, str(entry.param_type)),
                str(entry.index))

    def on_input_changed(self, event: Input.Changed) -> None:
        if event.input.id == "param-filter":
            self._rebuild()

    def on_params_screen_param_update(self, message: ParamsScreen.ParamUpdate) -> None:
        message.stop()
        entry = message.event.entry
        known = entry.name in self.entries
        self.entries[entry.name] = entry
        table = self.query_one(DataTable)
        if known and entry.name in table.rows:
            table.update_cell(entry.name, "value", entry.text())
        elif self._visible(entry):
            self._rebuild()
        if message.event.echo and self.pending and self.pending[0] == entry.name:
            _name, wanted = self.pending
            self.pending = None
            if same_value(entry.value, wanted):
                self._status(f"{entry.name} = {entry.text()} (echoed by the vehicle)", "ok")
            else:
                self._status(f"{entry.name}: refused, the vehicle kept {entry.text()}", "error")
        count = message.event.count
        if count and len(self.entries) >= count and self.pending is None \
                and self.status_text.startswith("fetching"):
            self._status(f"{len(self.entries)} parameters")

    # ---- editing -------------------------------------------------------------------

    def on_data_table_row_highlighted(self, event: DataTable.RowHighlighted) -> None:
        if event.row_key is not None and event.row_key.value in self.entries:
            self.editing = event.row_key.value
            entry = self.entries[self.editing]
            self.query_one("#param-name", Label).update(f"{entry.name} =")

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        if event.row_key.value in self.entries:
            self.editing = event.row_key.value
            entry = self.entries[self.editing]
            self.query_one("#param-name", Label).update(f"{entry.name} =")
            value = self.query_one("#param-value", Input)
            value.value = entry.text()
            value.focus()

    def on_input_submitted(self, event: Input.Submitted) -> None:
        if event.input.id == "param-value":
            self.submit()
        elif event.input.id == "param-filter":
            self.query_one(DataTable).focus()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "param-set":
            event.stop()
            self.submit()

    def submit(self) -> None:
        """Validate the value input and send PARAM_SET for the selected parameter."""
        if self.editing is None:
            self._status("select a parameter first", "error")
            return
        entry = self.entries.get(self.editing)
        text = self.query_one("#param-value", Input).value
        try:
            value = parse_value(entry, text)
        except ValueError as exc:
            self._status(f"not sent: {exc}", "error")
            return
        self.pending = (self.editing, value)
        self.link.set_param(self.editing, value)
        self._status(f"{self.editing}: sent {value:g}, waiting for the echo ...")
        self.query_one(DataTable).focus()

    # ---- actions -------------------------------------------------------------------

    def action_back(self) -> None:
        self.app.pop_screen()

    def action_refresh(self) -> None:
        self.link.fetch_params()
        self._status("fetching the parameter table ...")

    def action_focus_filter(self) -> None:
        self.query_one("#param-filter", Input).focus()
