"""The controller registry: every registered controller works everywhere, by its spec alone.

For each controller: the CLIs accept it, the MAVLink parameter table carries its gains,
its gains files load, the step response runs, the kernel dispatch reaches its law, and
switching to it in flight (mid-hover, mid-leg) does not make the vehicle jump.
"""

from __future__ import annotations

import ast
import json
from pathlib import Path

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from autopilot.cli import fly as fly_cli
from autopilot.cli import step_response as step_response_cli
from autopilot.cli import tune as tune_cli
from autopilot.cli.options import OptionError, add_sim_options, flight_from_args
from autopilot.control import registry
from autopilot.control.gains import (
    ControlSettings,
    GainsFileError,
    default_gains,
    load_gains_file,
    pack_control_settings,
)
from autopilot.control.layout import CHANNELS, CTRL_STATE_SIZE, MEAS_SIZE, REF_SIZE
from autopilot.flight.flight import Flight
from autopilot.mavlink.params_table import CTRL_TYPE, gain_name, gain_names, param_specs
from autopilot.tuning.bounds import stage_bounds
from autopilot.tuning.tune import hand_gains
from sim.jit import kernel
from sim.params import SimParams

ROOT = Path(__file__).resolve().parent.parent
NAMES = registry.names()


def test_registry_lists_every_controller_in_ctrl_type_order():
    assert NAMES == ("pid", "ibsm", "se3")
    assert [s.ctrl_type for s in registry.CONTROLLERS] == [0, 1, 2]
    assert registry.DEFAULT in NAMES
    for s in registry.CONTROLLERS:
        assert registry.spec(s.name) is s
        assert registry.spec_by_type(s.ctrl_type) is s
        assert (ROOT / "autopilot" / "gains" / s.gains_file).is_file()
        assert set(s.units) == set(s.terms) and s.label


def test_unknown_controller_gives_a_clear_error(capsys):
    with pytest.raises(ValueError, match=r"unknown controller 'x' \(choose pid, ibsm or se3\)"):
        registry.spec("x")
    with pytest.raises(ValueError, match="unknown CTRL_TYPE 3"):
        registry.spec_by_type(3)
    with pytest.raises(ValueError, match="unknown controller 'lqr'"):
        Flight(controller="lqr")
    assert fly_cli.main([str(ROOT / "missions" / "square.yaml"), "--controller", "lqr"]) == 2
    assert "unknown controller 'lqr' (choose pid, ibsm or se3)" in capsys.readouterr().err
    assert tune_cli.main(["--controller", "lqr"]) == 2
    assert "choose pid, ibsm or se3" in capsys.readouterr().err


@pytest.mark.parametrize("name", NAMES)
def test_cli_options_accept_every_controller(name):
    import argparse

    p = argparse.ArgumentParser()
    add_sim_options(p)
    flight = flight_from_args(p.parse_args(["--controller", name, "--plant", "full"]))
    assert flight.controller == name and flight.plant == "full"
    args = tune_cli.build_parser().parse_args(["--controller", name, "--stage", "outer"])
    settings = tune_cli.settings_from_args(args)
    assert settings.controller == name
    for stage in ("inner", "outer"):
        assert stage_bounds(name, stage).contains(
            hand_gains(name).as_array()[_stage_idx(name, stage)])
    with pytest.raises(OptionError):
        flight_from_args(p.parse_args(["--controller", name.upper() + "X"]))


def _stage_idx(name: str, stage: str) -> np.ndarray:
    from autopilot.tuning.step_tests import stage_indices

    return stage_indices(name, stage)


def test_param_table_has_every_controllers_gains_and_ctrl_type_range():
    gains = {n: default_gains(n) for n in NAMES}
    for name in NAMES:
        specs = {s.name: s for s in param_specs(gains, name)}
        ctrl = specs[CTRL_TYPE]
        assert ctrl.default == registry.spec(name).ctrl_type
        assert (ctrl.minimum, ctrl.maximum) == (0, len(NAMES) - 1)
        for c in NAMES:
            for ch in CHANNELS:
                for t in registry.spec(c).terms:
                    p = specs[gain_name(c, ch, t)]
                    assert p.default == pytest.approx(gains[c].get(ch, t), rel=1e-7)
    names = gain_names()
    assert all(len(n) <= 16 for n in names)
    assert len(names) == sum(6 * len(s.terms) for s in registry.CONTROLLERS)
    assert gain_name("se3", "pitch", "kv") == "SE3_PITCH_KV"
    assert gain_name("ibsm", "roll", "lambda") == "IBSM_ROLL_LAM"


@pytest.mark.parametrize("name", NAMES)
def test_gains_files_load(name, tmp_path):
    shipped = default_gains(name)
    assert shipped.controller == name
    assert len(shipped.values) == 6 and all(len(r) == len(registry.spec(name).terms)
                                            for r in shipped.values)
    assert hand_gains(name).controller == name
    assert set(load_gains_file(ROOT / "autopilot" / "gains" / "hand.yaml")) == set(NAMES)


def test_gains_file_without_a_section_names_every_controller(tmp_path):
    bad = tmp_path / "g.yaml"
    bad.write_text("lqr: {}\n")
    with pytest.raises(GainsFileError, match="expected a 'pid', 'ibsm' and/or 'se3' section"):
        load_gains_file(bad)


@pytest.mark.parametrize("name", NAMES)
def test_step_response_runs(name, capsys):
    assert step_response_cli.main(["--controller", name, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["controllers"]) == {name}
    assert set(doc["controllers"][name]["itae"]) == set(CHANNELS)
    assert np.isfinite(doc["controllers"][name]["total"])


def test_step_response_all_flies_every_controller_and_both_is_an_alias(capsys):
    assert step_response_cli.main(["--controller", "both", "--json"]) == 0
    both = json.loads(capsys.readouterr().out)
    assert set(both["controllers"]) == set(NAMES)


def _law_caller(ctrl_type: int):
    """A kernel calling ``registry.control_law`` with ``ctrl_type`` as a constant, as the
    closed loop's entries do."""

    @kernel
    def call(meas, ref, g, cs, cstate, dt, u):
        registry.control_law(ctrl_type, meas, ref, g, cs, cstate, dt, u)
    return call


@pytest.mark.parametrize("plant", ["paper", "full"])
def test_dispatch_reaches_every_registered_law(plant):
    """``control_law`` compiled with each constant CTRL_TYPE gives exactly that spec's
    kernel output (and the laws differ, so a wrong branch would show)."""
    cs = pack_control_settings(SimParams(), ControlSettings(), plant)
    meas = np.zeros(MEAS_SIZE)
    meas[2], meas[6], meas[10] = -5.0, 0.05, -0.1
    ref = np.zeros(REF_SIZE)
    ref[0], ref[2], ref[9] = 0.4, -5.5, 0.1
    outs = []
    for s in registry.CONTROLLERS:
        g = default_gains(s.name).as_array()
        a, b = np.zeros(4), np.zeros(4)
        ca, cb = np.zeros(CTRL_STATE_SIZE), np.zeros(CTRL_STATE_SIZE)
        _law_caller(s.ctrl_type)(meas, ref, g, cs, ca, 0.002, a)
        s.kernel(meas, ref, g, cs, cb, 0.002, b)
        assert np.array_equal(a, b) and np.array_equal(ca, cb)
        outs.append(a)
    assert len({tuple(o) for o in outs}) == len(outs)  # distinct laws


def test_dispatch_in_a_kernel_refuses_a_run_time_ctrl_type():
    """A kernel passing CTRL_TYPE as a run-time value is refused at compile time."""

    @njit
    def call(ctrl, meas, ref, g, cs, cstate, dt, u):
        registry.control_law(ctrl, meas, ref, g, cs, cstate, dt, u)

    z = np.zeros(4)
    with pytest.raises(TypingError, match="constant CTRL_TYPE"):
        call(0, np.zeros(MEAS_SIZE), np.zeros(REF_SIZE), default_gains("pid").as_array(),
             np.zeros(64), np.zeros(CTRL_STATE_SIZE), 0.002, z)


def _hover_ref(n: int) -> np.ndarray:
    ref = np.zeros((n, REF_SIZE))
    ref[:, 2] = -5.0
    return ref


def _leg_ref(n: int, dt: float, speed: float = 2.0) -> np.ndarray:
    """A straight leg north at ``speed`` m/s, 5 m up, from the origin at t = 0."""
    ref = _hover_ref(n)
    ref[:, 0] = speed * dt * np.arange(1, n + 1)
    ref[:, 3] = speed
    return ref


def _leg_error(plant: str, first: str, second: str, n: int) -> float:
    """Max 3-D tracking error over the second half of a leg, switching from ``first`` to
    ``second`` at its middle (``first == second``: no switch)."""
    f = Flight(plant=plant, controller=first)
    f.place(0.0, 0.0, 5.0, 0.0)
    ref = _leg_ref(2 * n, f.dt_s)
    f.advance(ref[:n])
    f.set_controller(second)
    log = f.advance(ref[n:]).log
    return float(np.max(np.linalg.norm(log[:, 0:3] - ref[n:, 0:3], axis=1)))


@pytest.mark.parametrize("plant", ["paper", "full"])
def test_switching_controller_mid_hover_and_mid_leg_does_not_jump(plant):
    """As ``param set CTRL_TYPE`` does in flight: mid-hover the vehicle stays within 1 cm
    of its hover point; mid-leg its error stays within 3 cm of the worse of the two
    controllers flying the same stretch without a switch."""
    n = int(round(4.0 / SimParams().control_dt_s))
    alone = {c: _leg_error(plant, c, c, n) for c in NAMES}
    for a in NAMES:
        for b in NAMES:
            if a == b:
                continue
            f = Flight(plant=plant, controller=a)
            f.place(0.0, 0.0, 5.0, 0.0)
            f.advance(_hover_ref(n))
            f.set_controller(b)
            log = f.advance(_hover_ref(n)).log
            hover_dev = np.max(np.linalg.norm(log[:, 0:3] - _hover_ref(n)[:, 0:3], axis=1))
            assert hover_dev < 0.01, f"{plant} {a}->{b} mid-hover: {hover_dev:.4f} m"
            leg = _leg_error(plant, a, b, n)
            assert leg <= max(alone[a], alone[b]) + 0.03, \
                f"{plant} {a}->{b} mid-leg: {leg:.3f} m (alone {alone[a]:.3f}, {alone[b]:.3f})"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_plant_parameters_and_actuators_do_not_import_each_other():
    """The mixer left the plant: sim.params and sim.tricopter no longer form a cycle, and
    the plant imports nothing from the control side."""
    params, tri = ROOT / "sim" / "params.py", ROOT / "sim" / "tricopter.py"
    assert "sim.tricopter" not in _imports(params)
    for path in (ROOT / "sim").glob("*.py"):
        assert not any(m.startswith("autopilot") for m in _imports(path)), path.name
    assert "sim.params" in _imports(tri) or "sim.layout" in _imports(tri)


def test_flight_reports_the_last_actuator_outputs():
    """Rotor speeds (rad/s) and tail tilt (rad) of the last period, on both plants; in a
    steady hover they are the hover trim's."""
    from autopilot.control.allocation import hover_trim

    for plant in ("paper", "full"):
        f = Flight(plant=plant)
        rotors, tilt = f.actuator_outputs()
        assert not np.any(rotors) and tilt == 0.0
        f.place(0.0, 0.0, 5.0, 0.0)
        f.advance(_hover_ref(1000))
        rotors, tilt = f.actuator_outputs()
        _, cmd = hover_trim(f.cs)
        assert rotors == pytest.approx(cmd[0:3], rel=0.02)
        assert tilt == pytest.approx(cmd[3], abs=0.01)
