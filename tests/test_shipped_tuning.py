"""The shipped gains were tuned over several seeds, are the lowest-cost seed that passed
the acceptance manoeuvres, and no gain sits on a search bound that is not a physical
limit.

The final search range of every gain is rebuilt here from the controller's declared
starting box and the widenings the ``tuning:`` header lists, not taken from the tuner's
own at-bound verdict.
"""

from __future__ import annotations

import pytest

from autopilot.control import registry
from autopilot.control.gains import default_gains

MIN_SEEDS = 5
AT_BOUND = 0.01  # within 1 % of a bound counts as on it


def final_ranges(controller: str) -> dict[str, list[float]]:
    """"ch.term" -> [lower, upper] after replaying the header's widenings in order."""
    spec = registry.spec(controller)
    head = default_gains(controller).tuning
    ranges = {}
    for stage, st in head["stages"].items():
        channels = ("x", "y") if stage == "outer" else ("z", "roll", "pitch", "yaw")
        for ch in channels:
            for term in spec.terms:
                name = f"{ch}.{term}"
                ranges[name] = list(head["bounds_overrides"].get(name, spec.bounds(ch, term)))
        for w in st["widened"]:
            side = 0 if w["side"] == "lower" else 1
            assert ranges[w["gain"]][side] == pytest.approx(w["from"], rel=1e-5), w
            assert (w["to"] < w["from"]) if side == 0 else (w["to"] > w["from"]), w
            ranges[w["gain"]][side] = w["to"]
    return ranges


@pytest.mark.parametrize("ctrl", registry.names())
def test_shipped_gains_come_from_at_least_five_seeds_and_are_the_best(ctrl):
    head = default_gains(ctrl).tuning
    study = head["seed_study"]
    assert len(study["seeds"]) >= MIN_SEEDS
    totals = {s: sum(st[s] for st in study["cost_after"].values()) for s in study["seeds"]}
    accepted = [s for s in study["seeds"] if not study["rejected"].get(s)]
    assert accepted and not study["none_accepted"]  # a seed flew the acceptance check
    best = min(accepted, key=totals.get)  # the lowest cost among those
    assert head["seed"] == study["best_seed"] == best
    own = sum(st["cost_after"] for st in head["stages"].values())
    assert own == pytest.approx(totals[best], rel=1e-5)


@pytest.mark.parametrize("ctrl", registry.names())
def test_no_shipped_gain_sits_on_a_non_physical_bound(ctrl):
    gains = default_gains(ctrl)
    spec = registry.spec(ctrl)
    on_bound = []
    for name, (lo, hi) in final_ranges(ctrl).items():
        ch, _, term = name.partition(".")
        value = gains.get(ch, term)
        assert lo * (1 - 1e-5) <= value <= hi * (1 + 1e-5), (name, value, lo, hi)
        limit_lo, limit_hi = spec.limit(ch, term)
        if value <= lo * (1 + AT_BOUND) and lo > limit_lo:
            on_bound.append(f"{name} = {value} on its lower bound {lo}")
        if value >= hi / (1 + AT_BOUND) and hi < limit_hi:
            on_bound.append(f"{name} = {value} on its upper bound {hi}")
    assert on_bound == []
    assert all(h["fixed"] == "physical" for h in gains.tuning["at_bound"])
