"""The control-effort metric (total variation of U2-U4 per airborne second): against
synthetic logs whose variation is known in closed form, on real flights (noisy
estimates make the controller work harder than the truth does), and through the
campaign's row, summary and plots."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.campaign.flights import fly_one
from autopilot.campaign.grid import FlightSpec
from autopilot.campaign.plots import write_plots
from autopilot.campaign.summary import summarize, summary_markdown
from autopilot.cli.fly import main as fly_main
from autopilot.control.layout import REF_SIZE
from autopilot.flight.closed_loop import LOG_GROUND, LOG_SIZE, LOG_U
from autopilot.flight.conditions import flight_in_conditions
from autopilot.flight.fly import FlightRecord, fly_mission
from autopilot.flight.record_metrics import effort_tv_per_s, flight_metrics
from autopilot.mission.interchange import load_any_mission
from sim.params import SimParams
from sim.sensor_params import sensing_params

HOP = Path(__file__).resolve().parent / "data" / "campaign_hop.yaml"
DT = 0.002
pytestmark = pytest.mark.timeout(600)  # a cold kernel cache compiles the sensed loop


def synthetic_log(n_air: int, ground_before: int = 7, ground_after: int = 5) -> np.ndarray:
    """A log of ``n_air`` airborne periods between ground periods whose torques jump by
    100 N·m each period (steps that must not count)."""
    n = ground_before + n_air + ground_after
    log = np.zeros((n, LOG_SIZE))
    log[:, LOG_GROUND] = 1.0
    log[ground_before:ground_before + n_air, LOG_GROUND] = 0.0
    ground = log[:, LOG_GROUND] > 0.5
    log[ground, LOG_U + 1:LOG_U + 4] = 100.0 * (np.arange(n)[ground] % 2)[:, None]
    return log


def test_square_sine_and_constant_torques_against_their_closed_forms():
    amp_sq, f_sq = 0.3, 5.0          # N·m, Hz: a half period of 50 control periods
    amp_sin, f_sin = 0.2, 2.5        # N·m, Hz: 200 periods per cycle, peaks on samples
    cycles = 4
    per_cycle = round(1.0 / (f_sin * DT))
    n_air = per_cycle * cycles + 1   # from one crest to the crest `cycles` later
    log = synthetic_log(n_air)
    air = log[:, LOG_GROUND] < 0.5
    k = np.arange(n_air)
    half = round(0.5 / (f_sq * DT))
    log[air, LOG_U + 1] = np.where((k // half) % 2 == 0, amp_sq, -amp_sq)
    log[air, LOG_U + 2] = amp_sin * np.cos(2 * math.pi * f_sin * DT * k)
    log[air, LOG_U + 3] = -0.05
    log[:, LOG_U] = np.random.default_rng(1).normal(10.0, 3.0, len(log))  # thrust: ignored
    seconds = n_air * DT
    # Square wave: the sign flips between periods i and i+1 when i+1 is a multiple of
    # the half period, i+1 in 1..n_air-1; each flip moves it 2*amp.
    flips = (n_air - 1) // half
    # Sampled cosine from crest to crest: monotone between crests and troughs, which fall
    # on samples, so each cycle varies by exactly 4*amp.
    expected = [flips * 2 * amp_sq / seconds, cycles * 4 * amp_sin / seconds, 0.0]
    got = effort_tv_per_s(log, DT)
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # Long flights tend to the continuous rate 4*amp*f.
    assert got[0] == pytest.approx(4 * amp_sq * f_sq, rel=0.1)
    assert got[1] == pytest.approx(4 * amp_sin * f_sin, rel=1e-2)


def test_a_landing_between_two_hops_is_not_a_step():
    log = synthetic_log(10, ground_before=0, ground_after=0)
    log = np.concatenate([log, synthetic_log(10, ground_before=3, ground_after=0)])
    air = log[:, LOG_GROUND] < 0.5
    log[air, LOG_U + 1] = np.repeat([1.0, -2.0], 10)  # each hop constant, far apart
    assert effort_tv_per_s(log, DT).tolist() == [0.0, 0.0, 0.0]
    log[10 + 3 + 4:, LOG_U + 3] = 0.5  # one step of 0.5 N·m in the second hop's yaw
    assert effort_tv_per_s(log, DT)[2] == pytest.approx(0.5 / (20 * DT))


def test_nothing_airborne_scores_zero():
    assert effort_tv_per_s(synthetic_log(0), DT).tolist() == [0.0, 0.0, 0.0]
    assert effort_tv_per_s(np.zeros((0, LOG_SIZE)), DT).tolist() == [0.0, 0.0, 0.0]


def test_flight_metrics_reports_the_sum_and_the_channels():
    log = synthetic_log(100)
    air = log[:, LOG_GROUND] < 0.5
    log[air, LOG_U + 1] = np.arange(100) * 0.01
    log[air, LOG_U + 2] = np.arange(100) * -0.02
    rec = FlightRecord(t_s=np.arange(len(log)) * DT, log=log, ref=np.zeros((len(log), REF_SIZE)))
    m = flight_metrics(rec, SimParams().limits, DT)
    per_s = 99 / (100 * DT)
    assert m["effort_tv_per_channel_nm_s"] == pytest.approx([0.01 * per_s, 0.02 * per_s, 0])
    assert m["effort_tv_nm_s"] == pytest.approx(0.03 * per_s)
    assert isinstance(m["effort_tv_nm_s"], float)


def _fly(sensors: str, seed: int = 3) -> dict:
    params = SimParams()
    flight = flight_in_conditions("full", "ibsm", {}, params, seed, 2.0, 30.0,
                                  sensors=sensing_params(sensors))
    rec = fly_mission(load_any_mission(HOP), flight)
    return flight_metrics(rec, params.limits, params.control_dt_s)


def test_noisy_estimates_cost_more_effort_than_the_truth():
    ideal, realistic = _fly("ideal"), _fly("realistic")
    assert ideal["completed"] and realistic["completed"]
    assert ideal["effort_tv_nm_s"] > 0
    for a, b in zip(ideal["effort_tv_per_channel_nm_s"],
                    realistic["effort_tv_per_channel_nm_s"], strict=True):
        assert b > 2 * a


def test_the_campaign_row_carries_fly_json_s_effort(capsys):
    spec = FlightSpec(flight=0, mission=str(HOP), controller="ibsm", plant="full",
                      wind_m_s=2.0, wind_dir_deg=30.0, mass_scale=1.0, inertia_scale=1.0,
                      seed=3, sensors="realistic")
    row = fly_one(spec, load_any_mission(HOP), {}, SimParams(), None)
    fly_main([str(HOP), "--plant", "full", "--controller", "ibsm", "--wind-m-s", "2",
              "--wind-dir-deg", "30", "--seed", "3", "--sensors", "realistic", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert row["effort_tv_nm_s"] == doc["effort_tv_nm_s"] > 0
    assert doc["effort_tv_nm_s"] == pytest.approx(sum(doc["effort_tv_per_channel_nm_s"]))


def _rows() -> list[dict]:
    rows = []
    for sensors, scale in (("ideal", 1.0), ("realistic", 10.0)):
        for plant in ("paper", "full"):
            for wind in (0.0, 4.0):
                for i in range(5):
                    rows.append({"controller": "ibsm", "plant": plant, "sensors": sensors,
                                 "wind_m_s": wind, "mass_scale": 1.0, "completed": True,
                                 "rms_error_m": 0.01 * (i + 1), "max_error_m": 0.1,
                                 "effort_tv_nm_s": scale * (i + 1) + wind})
    return rows


def test_summary_cells_hold_the_median_effort():
    rows = _rows()
    rows.append({**rows[0], "effort_tv_nm_s": math.nan})  # left out, as a diverged rms
    old = {k: v for k, v in rows[0].items() if k != "effort_tv_nm_s"}
    rows.append(old)  # a row written before the column: left out too
    cells = {(c["plant"], c["sensors"], c["wind_m_s"]): c for c in summarize(rows)["cells"]}
    for (plant, sensors, wind), c in cells.items():
        mine = [r["effort_tv_nm_s"] for r in _rows()
                if (r["plant"], r["sensors"], r["wind_m_s"]) == (plant, sensors, wind)]
        assert c["effort_p50_nm_s"] == float(np.median(mine))
    assert cells[("paper", "ideal", 0.0)]["flights"] == 7
    text = summary_markdown(summarize(rows), "t")
    assert "| ibsm | full | realistic | 4 | 1 | 5 | 100.0 % |" in text
    assert text.count("| 34.000 |") == 2  # realistic, 4 m/s: median 3 * 10 + 4


def test_a_campaign_with_two_sensings_plots_them_side_by_side(tmp_path):
    written = write_plots(tmp_path, _rows(), "t")
    assert {p.name for p in written} >= {"sensing_paper.png", "sensing_full.png"}
    assert all(p.stat().st_size > 0 for p in written)
    only_ideal = [r for r in _rows() if r["sensors"] == "ideal"]
    assert not any(p.name.startswith("sensing_")
                   for p in write_plots(tmp_path, only_ideal, "t"))
