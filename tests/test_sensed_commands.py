"""`--sensors` on the offline commands: tune, step-response and paper fly on estimates
when asked (ideal by default, the paper's assumption) and say which they flew."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.cli import paper
from autopilot.cli import step_response as step_response_cli
from autopilot.cli import tune as tune_cli
from autopilot.control.gains import load_gains_file

pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed kernels
MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def _json(capsys, fn, argv) -> dict:
    assert fn(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_step_response_on_estimates_differs_from_the_truth_and_says_so(capsys):
    base = ["--controller", "pid", "--plant", "full", "--json"]
    ideal = _json(capsys, step_response_cli.main, base)
    sensed = _json(capsys, step_response_cli.main, [*base, "--sensors", "realistic"])
    again = _json(capsys, step_response_cli.main, [*base, "--sensors", "realistic"])
    other = _json(capsys, step_response_cli.main, [*base, "--sensors", "realistic",
                                                     "--seed", "1"])
    assert ideal["sensors"] == "ideal" and sensed["sensors"] == "realistic"
    i, s = ideal["controllers"]["pid"]["itae"], sensed["controllers"]["pid"]["itae"]
    assert i != s and all(v > 0 for v in s.values())
    assert again == sensed                                   # reproducible
    assert other["controllers"]["pid"]["itae"] != s          # another noise draw
    # the estimate costs what its error costs, not a different vehicle: at most an error
    # of a GPS's 0.5 m, a barometer's 0.3 m or 0.02 rad of attitude held through the
    # whole 10 s test (integral of t * E: 50 s^2 * E) on top of the true state's ITAE
    held = {"x": 0.5, "y": 0.5, "z": 0.3, "roll": 0.02, "pitch": 0.02, "yaw": 0.02}
    assert all(s[ch] < i[ch] + 50.0 * held[ch] for ch in i)


def test_tune_on_estimates_records_its_sensing(tmp_path, capsys):
    out = tmp_path / "pid.yaml"
    doc = _json(capsys, tune_cli.main, [
        "--controller", "pid", "--plant", "full", "--robust-plant", "none", "--objective",
        "paper", "--stage", "inner", "--sensors", "realistic", "--swarm", "4",
        "--iterations", "2", "--patience", "2", "--seed", "3", "--quiet", "--json",
        "--out", str(out)])
    assert doc["sensors"] == "realistic"
    assert doc["cost_after"]["inner"] <= doc["cost_before"]["inner"]
    assert load_gains_file(out)["pid"].tuning["sensors"] == "realistic"


def test_a_bad_sensors_option_is_refused_before_anything_runs(tmp_path, capsys):
    missing = str(tmp_path / "none.yaml")
    assert tune_cli.main(["--controller", "pid", "--sensors", missing]) == 2
    assert step_response_cli.main(["--sensors", missing]) == 2
    out = tmp_path / "study"
    assert paper.main(["--out", str(out), "--missions", str(MISSIONS), "--quiet",
                       "--sensors", missing]) == 2
    assert not out.exists()
    assert capsys.readouterr().err.count("none.yaml not found") == 3


def test_the_paper_study_on_estimates_says_so_and_flies_every_track(tmp_path):
    out = tmp_path / "study"
    assert paper.main(["--out", str(out), "--missions", str(MISSIONS), "--controllers",
                       "pid", "--plants", "full", "--sensors", "realistic", "--quiet"]) == 0
    doc = json.loads((out / "results.json").read_text())
    assert doc["sensors"] == "realistic"
    assert len(doc["tracking"]) == 4 and all(r["completed"] for r in doc["tracking"])
    assert "sensing: realistic" in (out / "report.md").read_text()
