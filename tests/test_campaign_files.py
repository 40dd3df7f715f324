"""The shipped campaign studies: each file loads, and its grid has the size its header
comment states (flights in all, flights per summary cell)."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

from autopilot.campaign.grid import expand
from autopilot.campaign.spec import load_campaign

CAMPAIGNS = Path(__file__).resolve().parent.parent / "missions" / "campaigns"
PAPER_MISSIONS = {"point_to_point.yaml", "square.yaml", "figure_eight_pid.yaml",
                  "figure_eight_ibsm.yaml"}
TOTAL = r"(?<!holds )\b(\d[\d,]*) flights\b"
"""'N flights': the whole grid (not the cell's 'holds N flights')."""
PER_CELL = r"holds (\d[\d,]*) flights\b"


def header(path: Path) -> str:
    """The file's leading comment block, without the '#' marks."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        lines.append(line.lstrip("#").strip())
    return " ".join(lines)


def stated(text: str, pattern: str) -> int:
    """The one count (thousands comma allowed) that ``pattern``'s group finds in ``text``."""
    found = re.findall(pattern, text)
    assert len(found) == 1, f"header should state one count for {pattern!r}: {text}"
    return int(found[0].replace(",", ""))


@pytest.mark.parametrize("name", ["robustness.yaml", "sensing.yaml"])
def test_a_shipped_study_loads_and_has_the_size_its_header_states(name):
    path = CAMPAIGNS / name
    c = load_campaign(path)
    flights = expand(c)
    text = header(path)
    assert len(flights) == stated(text, TOTAL)
    cells = Counter((f.controller, f.plant, f.sensors, f.wind_m_s, f.mass_scale)
                    for f in flights)
    assert set(cells.values()) == {stated(text, PER_CELL)}
    assert {Path(m).name for m in c.missions} == PAPER_MISSIONS
    assert c.controllers == ("pid", "ibsm", "se3") and c.plants == ("paper", "full")


def test_the_sensing_study_compares_ideal_and_realistic_on_the_same_seeds():
    c = load_campaign(CAMPAIGNS / "sensing.yaml")
    assert c.sensors == ("ideal", "realistic")
    assert c.wind_m_s == (0.0, 4.0, 8.0) and c.mass_scale == (1.0,)
    pairs = Counter((f.mission, f.controller, f.plant, f.wind_m_s, f.seed, f.wind_dir_deg)
                    for f in expand(c))
    assert set(pairs.values()) == {2}  # each condition flown once per sensing
