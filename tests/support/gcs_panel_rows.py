"""Reading the ground station's label/value panels (``gcs.ui.widgets.status_panels``) as
rows by label."""

from __future__ import annotations

from tests.support.gcs_app_pilot import text_of

LABEL_WIDTH = 11
"""Columns of a panel row's label."""


def panel_rows(panel) -> dict[str, str]:
    """The panel's rows by label; a continuation row (no label) is appended, after a
    space, to the row above."""
    rows: dict[str, str] = {}
    last = None
    for line in text_of(panel).splitlines():
        label, value = line[:LABEL_WIDTH].strip(), line[LABEL_WIDTH:].strip()
        if label:
            rows[label], last = value, label
        elif last is not None:
            rows[last] += " " + value
    return rows
