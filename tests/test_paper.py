"""`autopilot paper`: the report's numbers are those of `fly` and `step-response` run
directly, it names the gains it used, and bad options change nothing."""

from __future__ import annotations

import csv
import hashlib
import json
from importlib import metadata
from pathlib import Path

import pytest
import yaml

from autopilot.campaign.run import run_campaign
from autopilot.campaign.spec import load_campaign
from autopilot.cli import paper
from autopilot.cli.fly import main as fly_main
from autopilot.cli.step_response import main as step_main
from autopilot.control.layout import CHANNELS

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = ROOT / "missions"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _study(out: Path, *extra: str) -> int:
    return paper.main(["--out", str(out), "--missions", str(MISSIONS), "--controllers",
                       "pid,ibsm", "--plants", "paper", "--quiet", *extra])


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "study"
    assert _study(out) == 0
    return out, json.loads((out / "results.json").read_text())


def _json_out(capsys, fn, argv) -> dict:
    fn(argv)
    return json.loads(capsys.readouterr().out)


def test_step_table_is_step_response_run_directly(study, capsys):
    out, doc = study
    with (out / "fig5_itae.csv").open() as fh:
        csv_rows = {(r["plant"], r["controller"]): r for r in csv.DictReader(fh)}
    direct = _json_out(capsys, step_main, ["--controller", "all", "--plant", "paper",
                                           "--json"])["controllers"]
    for c in ("pid", "ibsm"):
        row = next(r for r in doc["step_itae"] if r["controller"] == c)
        for ch in CHANNELS:
            assert row[ch] == direct[c]["itae"][ch]
            assert float(csv_rows[("paper", c)][ch]) == direct[c]["itae"][ch]
        assert row["total"] == direct[c]["total"]
    assert "se3" not in {r["controller"] for r in doc["step_itae"]}


def test_tracking_metrics_are_autopilot_fly_run_directly(study, capsys):
    out, doc = study
    rows = doc["tracking"]
    assert len(rows) == 4 * 2  # four paper missions x two controllers, one plant
    with (out / "tracking.csv").open() as fh:
        csv_rows = list(csv.DictReader(fh))
    for stem in ("point_to_point", "square", "figure_eight_pid", "figure_eight_ibsm"):
        for c in ("pid", "ibsm"):
            fly = _json_out(capsys, fly_main, [str(MISSIONS / f"{stem}.yaml"),
                                               "--controller", c, "--plant", "paper", "--json"])
            row = next(r for r in rows if r["mission"] == fly["mission"]
                       and r["controller"] == c)
            for key in ("completed", "duration_s", "rms_error_m", "max_error_m", "itae",
                        "saturated_s", "items_reached"):
                assert row[key] == fly[key], (stem, c, key)
            line = next(r for r in csv_rows if r["mission"] == fly["mission"]
                        and r["controller"] == c)
            assert float(line["rms_error_m"]) == fly["rms_error_m"]
            assert f"{fly['rms_error_m']:.4f}" in (out / "report.md").read_text()


def test_report_names_the_gains_version_figures_and_wall_times(study):
    out, doc = study
    report = (out / "report.md").read_text()
    for c in ("pid", "ibsm"):
        shipped = ROOT / "autopilot" / "gains" / f"{c}.yaml"
        digest = hashlib.sha256(shipped.read_bytes()).hexdigest()
        assert doc["gains"][c]["sha256"] == digest and digest[:16] in report
        header = yaml.safe_load(shipped.read_text())[c]["tuning"]
        assert doc["gains"][c]["seed"] == header["seed"]
    assert f"tricopter-autopilot {metadata.version('tricopter-autopilot')}" in report
    figures = ["fig5_steps_paper.png", "fig6_point_to_point_paper.png",
               "fig7_square_paper.png", "fig8_figure_eight_pid_paper.png",
               "fig8_figure_eight_ibsm_paper.png"]
    for name in figures:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
        assert f"]({name})" in report
    assert not list(out.glob("*_full.png"))     # only the plant asked for
    for part in ("step tests (Fig. 5)", "tracks (Figs. 6-8, tracking metrics)",
                 "whole study"):
        assert doc["wall_s"][part] > 0 and f"| {part} |" in report
    assert "## Robustness" not in report


def test_tune_first_writes_the_best_seed_and_flies_with_it(tmp_path, capsys):
    out = tmp_path / "tuned"
    assert _study(out, "--tune", "--seeds", "3-4", "--swarm", "4", "--iterations", "2",
                  "--controllers", "pid") == 0
    capsys.readouterr()
    gains_file = out / "gains" / "pid.yaml"
    header = yaml.safe_load(gains_file.read_text())["pid"]["tuning"]
    assert header["seed_study"]["seeds"] == [3, 4]
    assert header["seed"] == header["seed_study"]["best_seed"]
    doc = json.loads((out / "results.json").read_text())
    assert doc["gains"]["pid"]["file"] == str(gains_file)
    assert doc["gains"]["pid"]["sha256"] == hashlib.sha256(gains_file.read_bytes()).hexdigest()
    direct = _json_out(capsys, step_main, ["--controller", "pid", "--gains", str(gains_file),
                                           "--json"])["controllers"]["pid"]
    assert doc["step_itae"][0]["total"] == direct["total"]
    report = (out / "report.md").read_text()
    assert "How far apart the tuning seeds landed" in report and "| tune |" in report


def test_report_includes_a_campaign_summary(tmp_path):
    data = {"version": 1, "name": "small", "missions": [str(MISSIONS / "point_to_point.yaml")],
            "controllers": ["pid", "ibsm"], "plants": ["paper"], "wind_m_s": [0, 3],
            "seeds": 2, "max_time_s": 40}
    spec = tmp_path / "c.yaml"
    spec.write_text(json.dumps(data))
    camp = tmp_path / "camp"
    run_campaign(load_campaign(spec), camp, plots=False)
    out = tmp_path / "study"
    assert _study(out, "--robustness", str(camp), "--controllers", "pid") == 0
    report = (out / "report.md").read_text()
    section = report.split("## Robustness", 1)[1]
    table_rows = [ln for ln in (camp / "summary.md").read_text().splitlines()
                  if ln.startswith("| pid |") or ln.startswith("| ibsm |")]
    assert len(table_rows) >= 4
    for ln in table_rows:
        assert ln in section
    assert "8 flights." in section


@pytest.mark.parametrize("argv, words", [
    (["--controllers", "pid,lqr"], "--controllers: unknown"),
    (["--plants", "paper,paper"], "names one twice"),
    (["--seeds", "0-4"], "--seeds goes with --tune"),
    (["--tune", "--seeds", "4-1"], "--seeds:"),
    (["--tune", "--gains", "autopilot/gains/pid.yaml"], "exclude each other"),
    (["--robustness", "."], "no flights.parquet"),
    (["--missions", "/nonexistent"], "not found"),
])
def test_bad_options_exit_2_and_write_nothing(tmp_path, capsys, argv, words):
    out = tmp_path / "never"
    assert paper.main(["--out", str(out), "--missions", str(MISSIONS), "--quiet", *argv]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists()
