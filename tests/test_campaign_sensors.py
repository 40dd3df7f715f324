"""The campaign's `sensors` axis: ideal and realistic flights side by side, each the
flight `autopilot fly --sensors` flies, kept apart in the summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from autopilot.campaign import results
from autopilot.campaign.grid import expand
from autopilot.campaign.run import run_campaign
from autopilot.campaign.spec import CampaignFileError, load_campaign
from autopilot.cli.fly import main as fly_main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop
CAMPAIGN = {"version": 1, "name": "s", "missions": [str(MISSIONS / "square.yaml")],
            "controllers": ["ibsm"], "plants": ["full"], "sensors": ["ideal", "realistic"],
            "wind_m_s": [3], "seeds": [4]}


def write(tmp_path: Path, **changes) -> Path:
    path = tmp_path / "c.yaml"
    path.write_text(json.dumps({**CAMPAIGN, **changes}))
    return path


def test_the_sensors_axis_flies_what_fly_flies_and_the_summary_keeps_them_apart(
        tmp_path, capsys):
    c = load_campaign(write(tmp_path))
    assert c.sensors == ("ideal", "realistic")
    assert [f.sensors for f in expand(c)] == ["ideal", "realistic"]
    out = tmp_path / "out"
    run_campaign(c, out, plots=False)
    rows = {r["sensors"]: r for r in results.read_flights(out / "flights.parquet")}
    for sensors, row in rows.items():
        argv = [str(MISSIONS / "square.yaml"), "--plant", "full", "--controller", "ibsm",
                "--wind-m-s", "3", "--wind-dir-deg", str(row["wind_dir_deg"]), "--seed", "4",
                "--sensors", sensors, "--json"]
        fly_main(argv)
        doc = json.loads(capsys.readouterr().out)
        assert row["completed"] == doc["completed"] is True
        assert row["rms_error_m"] == pytest.approx(doc["rms_error_m"], rel=1e-12)
        if sensors == "ideal":
            assert row["estimate_rms_error_m"] is None
        else:
            assert row["estimate_rms_error_m"] == pytest.approx(doc["estimate_rms_error_m"],
                                                                rel=1e-12)
    assert rows["realistic"]["rms_error_m"] > rows["ideal"]["rms_error_m"]
    summary = (out / "summary.md").read_text()
    assert "| ibsm | full | ideal | 3 |" in summary
    assert "| ibsm | full | realistic | 3 |" in summary


def test_without_the_key_a_campaign_flies_ideal(tmp_path):
    data = dict(CAMPAIGN)
    del data["sensors"]
    path = tmp_path / "c.yaml"
    path.write_text(json.dumps(data))
    assert load_campaign(path).sensors == ("ideal",)


def test_an_unknown_sensing_is_refused_naming_file_and_key(tmp_path):
    path = write(tmp_path, sensors=["ideal", "noisy"])
    with pytest.raises(CampaignFileError, match=r"key 'sensors' entry 2: unknown sensing "
                                               r"'noisy' \(choose ideal, realistic\)"):
        load_campaign(path)
    assert str(path) in str(pytest.raises(CampaignFileError, load_campaign, path).value)
