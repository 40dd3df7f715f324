"""The layers (docs/architecture.md) hold: import-linter's contracts in pyproject.toml pass,
and would fail on an import that goes the wrong way."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")


def _lint(cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(cwd)}
    return subprocess.run([str(LINT), "--no-cache"], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


def test_import_contracts_are_kept():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert " kept, 0 broken." in res.stdout  # the summary line: "Contracts: N kept, 0 broken."


def _copy_tree(dst: Path) -> None:
    for name in ("autopilot", "gcs", "sim"):
        shutil.copytree(ROOT / name, dst / name,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    shutil.copy(ROOT / "pyproject.toml", dst / "pyproject.toml")


def test_a_reversed_import_breaks_the_layers_contract(tmp_path):
    _copy_tree(tmp_path)
    plant = tmp_path / "sim" / "environment.py"  # the plant reaching up into the flight layer
    plant.write_text(plant.read_text() + "\nimport autopilot.flight.navigator  # noqa\n")
    res = _lint(tmp_path)
    assert res.returncode != 0
    assert "sim.environment -> autopilot.flight.navigator" in res.stdout


def test_the_ground_station_reaching_into_the_vehicle_breaks_its_contract(tmp_path):
    _copy_tree(tmp_path)
    mod = tmp_path / "gcs" / "protocol" / "statustext.py"
    mod.write_text(mod.read_text() + "\nimport autopilot.vehicle.vehicle  # noqa\n")
    res = _lint(tmp_path)
    assert res.returncode != 0
    assert "gcs is not allowed to import autopilot.vehicle" in res.stdout
