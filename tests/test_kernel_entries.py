"""The per-plant RK4 entries (``sim.integrate``) and independence of compile order.

The closed loop calls ``rk4_step_paper`` / ``rk4_step_full``; Python callers and the plant
tests call the generic ``rk4_step(kind, ...)``.  They must give the same numbers, and a
tuning run must not depend on whether plain-Python calls with integer plant kinds were
compiled first (they once were reused by the tuner's kernel).
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autopilot.control.allocation import hover_trim, mix, unmix
from autopilot.control.gains import ControlSettings, pack_control_settings
from sim.integrate import rk4_step, rk4_step_full, rk4_step_paper
from sim.layout import PLANT_FULL, PLANT_PAPER
from sim.params import SimParams, pack_plant_params

ROOT = Path(__file__).resolve().parent.parent


def _start(kind: int) -> tuple[np.ndarray, np.ndarray]:
    """A state 3 m up with some attitude and rates, and a held input off the trim."""
    params = SimParams()
    if kind == PLANT_FULL:
        cs = pack_control_settings(params, ControlSettings())
        x, _ = hover_trim(cs)
        back = np.zeros(4)
        unmix(x[13:16], x[16], cs, back)
        u = np.zeros(4)
        mix(back + np.array([0.5, 0.01, -0.02, 0.003]), cs, u)
        x[10:13] = [0.1, -0.2, 0.05]
    else:
        x = np.zeros(12)
        x[6:12] = [0.05, -0.03, 0.2, 0.1, -0.2, 0.05]
        u = np.array([0.814 * 9.8 + 0.5, 0.01, -0.02, 0.003])
    x[2] = -3.0
    x[3:6] = [1.0, -0.5, 0.2]
    return x, u


@pytest.mark.parametrize("kind", [PLANT_PAPER, PLANT_FULL])
def test_per_plant_entry_gives_the_generic_entrys_numbers(kind):
    """2000 steps of 1 ms (into a touchdown: the ground contact is exercised too)."""
    entry = rk4_step_paper if kind == PLANT_PAPER else rk4_step_full
    pp = pack_plant_params(SimParams())
    x0, u = _start(kind)
    wind = np.array([2.0, -1.0, 0.0])
    a, b = x0.copy(), x0.copy()
    landed = False
    for _ in range(2000):
        ra = rk4_step(kind, a, u * 0.5, wind, pp, 1e-3)
        rb = entry(b, u * 0.5, wind, pp, 1e-3)
        assert ra == rb
        landed |= ra
    assert landed
    # The same body compiled twice; fast-math leaves the compiler free in the last bits.
    assert b == pytest.approx(a, rel=1e-12, abs=1e-12)


def test_closed_loop_entries_have_one_build_each():
    """A plain call with an integer kind compiles only the generic entry."""
    pp = pack_plant_params(SimParams())
    for kind in (PLANT_PAPER, PLANT_FULL):
        x, u = _start(kind)
        rk4_step(int(kind), x, u, np.zeros(3), pp, 1e-3)
    for entry in (rk4_step_paper, rk4_step_full):
        assert len(entry.signatures) <= 1


_CHILD = """
import json, sys
import numpy as np
if sys.argv[1] == "plain-first":
    from sim.environment import ground_contact
    from sim.integrate import rk4_step
    from sim.params import SimParams, pack_plant_params
    pp = pack_plant_params(SimParams())
    for kind, n in ((0, 12), (1, 17)):
        x = np.zeros(n)
        x[2] = -5.0
        x[6] = 1.0 if n == 17 else 0.0
        rk4_step(kind, x, np.zeros(4), np.zeros(3), pp, 1e-3)
        ground_contact(kind, x)
from autopilot.tuning.pso import PsoSettings
from autopilot.tuning.step_tests import StepSettings
from autopilot.tuning.tune import TuneSettings, tune
r = tune(TuneSettings("pid", stages=("inner",), robust_plants=(),
                      steps=StepSettings(duration_s=1.0),
                      pso=PsoSettings(swarm_size=6, max_iterations=4)), date="test")
print(json.dumps([float(v).hex() for v in r.gains.as_array()]
                 + [float(r.stages[0].cost_after).hex()]))
"""


def _run_child(script: str, arg: str, cache: Path):
    """Run ``script`` in a fresh interpreter on kernel cache ``cache``; its last stdout
    line, parsed as JSON."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", script, arg], cwd=ROOT, env=env,
                         check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _tune_in_child(mode: str, cache: Path) -> list[str]:
    return _run_child(_CHILD, mode, cache)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_tune_result_does_not_depend_on_what_compiled_first(tmp_path):
    """A short tune on a fresh cache, with and without plain integer-kind calls first."""
    fresh = _tune_in_child("fresh", tmp_path / "a")
    after_plain = _tune_in_child("plain-first", tmp_path / "b")
    assert after_plain == fresh


_COSTS_CHILD = """
import json, sys
from autopilot.control.gains import default_gains
from autopilot.tuning.step_tests import experiment_costs, make_experiment
out = {}
for combo in sys.argv[1].split(","):
    plant, ctrl = combo.split(":")
    exp = make_experiment("inner", ctrl, plant)
    g = default_gains(ctrl).as_array()[None, :]
    out[combo] = float(experiment_costs(exp, g)[0]).hex()
print(json.dumps(out))
"""
# Two combinations that differ in plant and controller: the full plant's IBSM is where
# compiled and cache-loaded code once differed, and two combinations compiled by two
# processes into one cache are what once overwrote each other's files.  (Each entry
# compiles for 10-20 s, so the tests keep to these two.)
ALL = "paper:pid,full:ibsm"


def _costs_in_child(cache: Path, combos: str = ALL) -> dict[str, str]:
    return _run_child(_COSTS_CHILD, combos, cache)


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_cached_kernels_give_the_bits_they_gave_compiled_in_any_process(tmp_path):
    """Step-test costs, bit for bit, three ways:

    - compiled (and cached) by a first process, then loaded by a second: they must agree.
      With FMA contraction or reassociation allowed they did not (the full plant's IBSM
      cost moved by 1e-16: the machine code depended on what the process had compiled
      before).
    - two processes each compiling one of the combinations into one shared cache, then a
      third loading both: it must get what the process on a cache of its own computed.
      When the entries shared one cache name, their numbered data files could be
      overwritten by another combination's, and a vehicle flew another controller's code.
    """
    own = tmp_path / "own"
    compiled = _costs_in_child(own)
    assert _costs_in_child(own) == compiled            # loaded from the cache
    shared = tmp_path / "shared"
    for combo in ALL.split(","):
        _costs_in_child(shared, combo)
    assert _costs_in_child(shared) == compiled         # both loaded, neither clobbered


def test_warmup_covers_every_entry_and_leaves_it_compiled():
    """``autopilot.flight.warmup`` names all 24 entries (four kinds per plant and
    controller), and after ``compile_entry`` the entry a flight uses has a compiled
    signature (numba's dispatcher)."""
    from autopilot.control import registry
    from autopilot.flight import closed_loop, warmup

    order = list(warmup.entries())
    assert len(order) == len(set(order)) == 2 * len(registry.names()) * 4
    assert {kind for _, _, kind in order} == {"run", "batch", "sensed", "sensed_batch"}
    assert warmup.compile_entry("paper", "ibsm", "batch") > 0.0
    ctrl = registry.spec("ibsm").ctrl_type
    assert closed_loop.kernel_entries(PLANT_PAPER, ctrl)[1].signatures
    with pytest.raises(ValueError, match="unknown entry kind"):
        warmup.compile_entry("paper", "pid", "swarm")
