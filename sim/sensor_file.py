"""Sensors files: a YAML mapping of ``SensorParams`` keys to numbers (any may be left
out), as `--sensors FILE` reads them.  Every problem is a ``ValueError`` naming the file
and the key."""

from __future__ import annotations

from pathlib import Path

import yaml

from sim.params import dataclass_from_mapping
from sim.sensor_params import SensorParams


def sensor_params_from_dict(data: object, where: str = "sensors") -> SensorParams:
    """``SensorParams`` from a mapping: unknown keys, non-numbers, non-finite values and
    negative noises refused, naming ``where`` and the key."""
    params = dataclass_from_mapping(SensorParams, data, where)
    params.check(where)
    return params


def load_sensor_params(path: str | Path) -> SensorParams:
    """Load a sensors file (``sensor_params_from_dict``); OSError if it cannot be read,
    ValueError (naming the file) if it is not valid YAML or not valid sensors."""
    text = Path(path).read_text()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({exc})") from None
    return sensor_params_from_dict(data if data is not None else {}, where=str(path))
