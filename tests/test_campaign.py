"""Campaigns: the file loader, the grid, the summary and `--resume`, all in this process."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import autopilot.campaign.run as run_mod
from autopilot.campaign import results
from autopilot.campaign.flights import fly_one
from autopilot.campaign.grid import expand, wind_direction_deg
from autopilot.campaign.run import plan, run_campaign
from autopilot.campaign.spec import CampaignFileError, load_campaign
from autopilot.campaign.summary import Z95, summarize, wilson_interval
from autopilot.cli import campaign as campaign_cli
from autopilot.cli.fly import main as fly_main
from autopilot.control import registry

DATA = Path(__file__).resolve().parent / "data"
HOP = DATA / "campaign_hop.yaml"

GOOD = {
    "version": 1, "name": "t", "missions": [str(HOP)], "controllers": ["pid", "ibsm"],
    "plants": ["paper"], "wind_m_s": [0, 2], "mass_scale": [1.0, 1.1], "seeds": 2,
    "max_time_s": 12,
}


def write_campaign(tmp_path: Path, **changes) -> Path:
    data = {**GOOD, **changes}
    for k in [k for k, v in data.items() if v is ...]:
        del data[k]
    path = tmp_path / "c.yaml"
    path.write_text(json.dumps(data))  # JSON is YAML
    return path


# ---------------------------------------------------------------------------- the file


@pytest.mark.parametrize("change, key, words", [
    ({"controllers": ["pid", "lqr"]}, "controllers", "unknown controller 'lqr'"),
    ({"missions": ["nowhere.yaml"]}, "missions", "'nowhere.yaml' not found"),
    ({"wind_m_s": []}, "wind_m_s", "is empty"),
    ({"controllers": []}, "controllers", "is empty"),
    ({"wind_m_s": [0, -2]}, "wind_m_s", "must be >= 0 m/s, got -2"),
    ({"mass_scale": [0]}, "mass_scale", "must be > 0"),
    ({"windspeed": [1]}, "windspeed", "is not allowed"),
    ({"version": 2}, "version", "must be 1"),
    ({"version": ...}, "version", "must be 1"),
    ({"plants": ["paper", "toy"]}, "plants", "unknown plant 'toy'"),
    ({"seeds": 0}, "seeds", "count >= 1"),
    ({"seeds": [1, 1]}, "seeds", "twice"),
    ({"gains": {"pid": "missing.yaml"}}, "pid", "no such gains file"),
    ({"gains": {"se4": "x.yaml"}}, "se4", "is not allowed"),
    ({"max_time_s": -1}, "max_time_s", "> 0 s"),
])
def test_bad_campaign_refused_naming_file_and_key(tmp_path, change, key, words):
    path = write_campaign(tmp_path, **change)
    with pytest.raises(CampaignFileError) as err:
        load_campaign(path)
    assert str(err.value).startswith(f"{path}:")
    assert words in str(err.value)
    assert err.value.key == key


def test_bad_mission_inside_campaign_names_both_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: b\nitems: [{waypoint: {x: 1, y: 0}}]\n")
    path = write_campaign(tmp_path, missions=["bad.yaml"])
    with pytest.raises(CampaignFileError) as err:
        load_campaign(path)
    assert str(err.value).startswith(f"{path}: key 'missions' entry 1:")
    assert "key 'z' is missing" in str(err.value)


def test_bad_file_refused_before_any_worker_starts(tmp_path, monkeypatch, capsys):
    def no_cluster(*a, **k):
        raise AssertionError("a cluster was started for a bad file")

    monkeypatch.setattr(campaign_cli, "dask_client", no_cluster)
    path = write_campaign(tmp_path, wind_m_s=[-1])
    assert campaign_cli.main([str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{path}: key 'wind_m_s' entry 1:" in err
    assert not (tmp_path / "out").exists()


def test_missions_relative_to_the_campaign_file_or_cwd(tmp_path, monkeypatch):
    (tmp_path / "m.yaml").write_text(HOP.read_text())
    assert "m.yaml" in load_campaign(write_campaign(tmp_path, missions=["m.yaml"])).missions
    monkeypatch.chdir(DATA.parent.parent)
    c = load_campaign(write_campaign(tmp_path, missions=["tests/data/campaign_hop.yaml"]))
    assert c.missions["tests/data/campaign_hop.yaml"].name == "hop"


def test_registered_controllers_are_accepted(tmp_path):
    c = load_campaign(write_campaign(tmp_path, controllers=list(registry.names())))
    assert c.controllers == registry.names()


# ---------------------------------------------------------------------------- the grid


def test_grid_is_the_full_product_with_paired_seeds(tmp_path):
    c = load_campaign(write_campaign(tmp_path, seeds=[3, 5, 9]))
    flights = expand(c)
    assert len(flights) == 1 * 2 * 1 * 2 * 2 * 1 * 3
    assert [f.flight for f in flights] == list(range(len(flights)))
    keys = {(f.mission, f.controller, f.plant, f.wind_m_s, f.mass_scale, f.seed)
            for f in flights}
    assert len(keys) == len(flights)
    for f in flights:  # the direction is the seed's, whatever else varies
        assert f.wind_dir_deg == wind_direction_deg(f.seed)
    dirs = [wind_direction_deg(s) for s in range(2000)]
    assert all(0 <= d < 360 for d in dirs)
    counts, _ = np.histogram(dirs, bins=4, range=(0, 360))
    assert counts.min() > 400  # uniform: about 500 per quadrant
    fixed = expand(load_campaign(write_campaign(tmp_path, wind_dir_deg=45)))
    assert {f.wind_dir_deg for f in fixed} == {45.0}


def test_batches_cover_every_flight_once_in_order(tmp_path):
    c = load_campaign(write_campaign(tmp_path, seeds=6))
    tasks = plan(c, task_s=0.1)
    flat = [f.flight for t in tasks for f in t.flights]
    assert flat == list(range(len(expand(c))))
    assert len(tasks) > 1 and [t.index for t in tasks] == list(range(len(tasks)))


# ---------------------------------------------------------------------------- one flight


def test_a_campaign_flight_is_the_fly_command(tmp_path, capsys):
    c = load_campaign(write_campaign(tmp_path))
    spec = next(f for f in expand(c) if f.wind_m_s == 2 and f.mass_scale == 1.0
                and f.controller == "ibsm")
    row = fly_one(spec, c.missions[spec.mission], {}, c.params, c.max_time_s)
    fly_main([str(HOP), "--controller", "ibsm", "--wind-m-s", "2", "--wind-dir-deg",
              repr(spec.wind_dir_deg), "--seed", str(spec.seed), "--max-time-s", "12",
              "--json"])
    out = json.loads(capsys.readouterr().out)
    for key in ("completed", "stop_reason", "duration_s", "rms_error_m", "max_error_m",
                "itae", "saturated_s", "items_reached"):
        assert row[key] == out[key], key


# ---------------------------------------------------------------------------- summary


def _wilson_oracle(k: int, n: int) -> tuple[float, float]:
    """The Wilson interval as the score test's acceptance region: the roots in p of
    (k/n - p)^2 = z^2 p (1 - p) / n."""
    phat, z2 = k / n, Z95 ** 2
    roots = np.roots([1 + z2 / n, -(2 * phat + z2 / n), phat ** 2])
    lo, hi = sorted(float(np.real(r)) for r in roots)
    return lo, hi


@pytest.mark.parametrize("k, n", [(0, 10), (8, 10), (10, 10), (50, 100), (97, 100), (1, 3)])
def test_wilson_interval_against_the_score_test(k, n):
    lo, hi = wilson_interval(k, n)
    olo, ohi = _wilson_oracle(k, n)
    assert lo == pytest.approx(max(olo, 0.0), abs=1e-12)
    assert hi == pytest.approx(min(ohi, 1.0), abs=1e-12)


def test_wilson_interval_published_values():
    # 8 of 10: 0.490-0.943 (Newcombe 1998, Table I, method 3); 0 of 10: z^2 / (n + z^2).
    lo, hi = wilson_interval(8, 10)
    assert (round(lo, 3), round(hi, 3)) == (0.490, 0.943)
    assert wilson_interval(0, 10)[1] == pytest.approx(Z95 ** 2 / (10 + Z95 ** 2))
    assert wilson_interval(10, 10)[0] == pytest.approx(10 / (10 + Z95 ** 2))


def test_summary_cells_rates_percentiles_and_failure_onset():
    rows = []
    for wind, fails in ((0.0, 0), (2.0, 0), (4.0, 3), (6.0, 10)):
        for i in range(10):
            rows.append({"controller": "pid", "plant": "paper", "wind_m_s": wind,
                         "mass_scale": 1.0, "completed": i >= fails,
                         "rms_error_m": float(i + 1) if i != 9 else math.nan,
                         "max_error_m": 2.0 * (i + 1)})
    s = summarize(rows)
    assert s["flights"] == 40
    cells = {c["wind_m_s"]: c for c in s["cells"]}
    assert cells[4.0]["success_rate"] == 0.7
    assert (cells[4.0]["success_low"], cells[4.0]["success_high"]) == wilson_interval(7, 10)
    assert cells[0.0]["rms_p50_m"] == 5.0  # 1..9, the NaN left out
    assert cells[0.0]["max_p99_m"] == pytest.approx(np.percentile(2.0 * np.arange(1, 11), 99))
    assert {c["failures_from_wind_m_s"] for c in s["cells"]} == {4.0}


# ---------------------------------------------------------------------------- runs


def test_run_writes_results_and_resume_skips_saved_batches(tmp_path, monkeypatch):
    c = load_campaign(write_campaign(tmp_path))
    out = tmp_path / "out"
    first = run_campaign(c, out, task_s=0.1, plots=False)
    assert first.batches > 2 and first.batches_resumed == 0
    rows = results.read_flights(out / "flights.parquet")
    assert [r["flight"] for r in rows] == list(range(len(expand(c))))
    assert set(results.SCHEMA.names) == set(rows[0])
    assert "| pid | paper | ideal | 2 | 1.1 |" in (out / "summary.md").read_text()

    results.batch_path(out, 1).unlink()  # lost
    saved = results.batch_path(out, 2)  # replaced by another campaign's batch 2
    other = plan(load_campaign(write_campaign(tmp_path, max_time_s=11)), task_s=0.1)[2]
    results.write_batch(out, other, [])
    assert results.read_batch(out, plan(c, 0.1)[2]) is None
    flown = []
    real = run_mod.fly_batch

    def counting(task):
        flown.append(task.index)
        return real(task)

    monkeypatch.setattr(run_mod, "fly_batch", counting)
    again = run_campaign(c, out, task_s=0.1, resume=True, plots=False)
    assert sorted(flown) == [1, 2]
    assert again.batches_resumed == first.batches - 2
    assert saved.exists()
    rerun = results.read_flights(out / "flights.parquet")
    strip = [{k: repr(v) for k, v in r.items() if k != "wall_s"} for r in rows]
    assert [{k: repr(v) for k, v in r.items() if k != "wall_s"} for r in rerun] == strip
