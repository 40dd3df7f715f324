"""One MAVLink parameter's declaration: name, type, default, bounds (``ParamSpec``).

Integer parameters travel C-cast in PARAM_VALUE's float (see ``param_server``), so they
are limited to |v| <= 2**24, where a float32 holds every integer exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

NAME_MAX_CHARS = 16
FLOAT32_EXACT_INT = 2**24

# MAV_PARAM_TYPE -> inclusive integer range; REAL32 is handled separately.
_INT_RANGES: dict[int, tuple[int, int]] = {
    mavlink2.MAV_PARAM_TYPE_UINT8: (0, 2**8 - 1),
    mavlink2.MAV_PARAM_TYPE_INT8: (-(2**7), 2**7 - 1),
    mavlink2.MAV_PARAM_TYPE_UINT16: (0, 2**16 - 1),
    mavlink2.MAV_PARAM_TYPE_INT16: (-(2**15), 2**15 - 1),
    mavlink2.MAV_PARAM_TYPE_UINT32: (0, 2**32 - 1),
    mavlink2.MAV_PARAM_TYPE_INT32: (-(2**31), 2**31 - 1),
}
INTEGER_TOLERANCE = 1e-4


def is_integer_type(param_type: int) -> bool:
    """True for the MAV_PARAM_TYPE integer types this server supports."""
    return param_type in _INT_RANGES


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: MAVLink name, MAV_PARAM_TYPE, default and inclusive bounds.

    Supported types: REAL32 and the 8/16/32-bit integer types (values limited to
    |v| <= 2**24 by C-cast encoding). Units belong in ``description``.
    ``same_as`` names another parameter this one always equals (two names of one
    setting, e.g. ArduPilot's SYSID_THISMAV and its newer MAV_SYSID): the server stores
    a change of either under both and broadcasts both (``param_server``).
    """

    name: str
    param_type: int
    default: float
    minimum: float
    maximum: float
    description: str = ""
    same_as: str = ""

    def __post_init__(self) -> None:
        if self.same_as == self.name:
            raise ValueError(f"{self.name}: same_as names the parameter itself")
        if not self.name or len(self.name) > NAME_MAX_CHARS:
            raise ValueError(f"parameter name {self.name!r} must be 1..16 characters")
        if not self.name.isascii() or not self.name.isprintable() or " " in self.name:
            raise ValueError(f"parameter name {self.name!r} must be printable ASCII, no spaces")
        if self.param_type != mavlink2.MAV_PARAM_TYPE_REAL32 and not is_integer_type(
            self.param_type
        ):
            raise ValueError(f"{self.name}: unsupported MAV_PARAM_TYPE {self.param_type}")
        for label, v in (("default", self.default), ("minimum", self.minimum),
                         ("maximum", self.maximum)):
            if not math.isfinite(v):
                raise ValueError(f"{self.name}: {label} must be finite, got {v}")
        if not self.minimum <= self.default <= self.maximum:
            raise ValueError(
                f"{self.name}: need minimum <= default <= maximum, got "
                f"{self.minimum} <= {self.default} <= {self.maximum}"
            )
        if is_integer_type(self.param_type):
            lo, hi = _INT_RANGES[self.param_type]
            lo, hi = max(lo, -FLOAT32_EXACT_INT), min(hi, FLOAT32_EXACT_INT)
            for label, v in (("default", self.default), ("minimum", self.minimum),
                             ("maximum", self.maximum)):
                if v != int(v) or not lo <= v <= hi:
                    raise ValueError(
                        f"{self.name}: integer {label} {v} must be a whole number in [{lo}, {hi}]"
                    )

    def check(self, value: float) -> float:
        """Return ``value`` as it would be stored, or raise ValueError saying why not.

        REAL32 values are rounded to float32 and given their shortest decimal form
        (so 0.1 sent as float32 is stored as 0.1, not 0.10000000149).
        """
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{self.name}: value must be finite, got {value}")
        if is_integer_type(self.param_type):
            rounded = round(value)
            if abs(value - rounded) > INTEGER_TOLERANCE:
                raise ValueError(f"{self.name}: integer parameter, got {value}")
            if not self.minimum <= rounded <= self.maximum:
                raise ValueError(
                    f"{self.name}: {rounded} outside [{self.minimum:g}, {self.maximum:g}]"
                )
            return float(rounded)
        f32 = np.float32(value)
        if f32 < np.float32(self.minimum) or f32 > np.float32(self.maximum):
            raise ValueError(
                f"{self.name}: {value:g} outside [{self.minimum:g}, {self.maximum:g}]"
            )
        clean = float(str(f32))
        return min(max(clean, self.minimum), self.maximum)
