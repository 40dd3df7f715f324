"""What a controller module declares about itself (``ControllerSpec``), read by the registry.

Each control law is one module in ``autopilot/control/`` holding its kernel and a
``SPEC``; ``autopilot.control.registry`` lists them.  Gains are flat per channel
(x, y, z, roll, pitch, yaw: ``layout.CHANNELS``), ``len(terms)`` per channel, packed
into the 24-entry gains array channel by channel.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from autopilot.control.layout import CHANNELS, GAINS_SIZE

# Search bounds: channel group -> term -> (lower, upper), in the term's units.
Bounds = Mapping[tuple[str, ...], Mapping[str, tuple[float, float]]]


class GainLimit(NamedTuple):
    """A limit a gain's search never crosses, and why it is there (in words)."""

    lower: float
    upper: float
    reason: str


@dataclass(frozen=True)
class ControllerSpec:
    """One controller: identity, gain terms with units, PSO bounds, gains file, kernel.

    ``ctrl_type`` is the kernel dispatch code and the MAVLink ``CTRL_TYPE`` value;
    ``param_prefix`` and ``param_terms`` name its MAVLink gain parameters
    (``<prefix>_<CH>_<TERM>``, at most 16 characters); ``units`` gives each term's unit
    (the same on every channel: the laws work in accelerations, m/s^2 or rad/s^2, per
    unit of error); ``search_bounds`` the tuner's absolute range per channel group;
    ``gains_file`` the shipped gains in ``autopilot/gains/``; ``kernel`` the control
    law ``(meas, ref, g, cs, cstate, dt, u) -> None``.  ``limits`` maps "channel.term"
    to a ``GainLimit`` (lower, upper, reason): where a gain stops having an effect or
    the loop stops being stable, so that the tuner's adaptive widening of
    ``search_bounds`` never crosses it and a gain that ends on it is accepted; a gain not
    named there is limited only by being positive (the laws' signs are fixed; the
    log-scaled search keeps it so).
    """

    name: str
    ctrl_type: int
    label: str
    terms: tuple[str, ...]
    units: Mapping[str, str]
    param_prefix: str
    param_terms: Mapping[str, str]
    search_bounds: Bounds
    gains_file: str
    kernel: Callable[..., Any]
    description: str = ""
    limits: Mapping[str, GainLimit] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.terms) * len(CHANNELS) > GAINS_SIZE:
            raise ValueError(f"{self.name}: {len(self.terms)} terms per channel do not fit "
                             f"the {GAINS_SIZE}-entry gains array")
        if set(self.units) != set(self.terms) or set(self.param_terms) != set(self.terms):
            raise ValueError(f"{self.name}: units and param_terms must name every term")
        covered = [ch for group in self.search_bounds for ch in group]
        if sorted(covered) != sorted(CHANNELS):
            raise ValueError(f"{self.name}: search_bounds must cover each channel once")
        for group, terms in self.search_bounds.items():
            if set(terms) != set(self.terms):
                raise ValueError(f"{self.name}: search_bounds {group} must name every term")
        for key, lim in self.limits.items():
            ch, _, t = key.partition(".")
            if not isinstance(lim, GainLimit) or ch not in CHANNELS or t not in self.terms \
                    or not 0 <= lim.lower < lim.upper or not lim.reason.strip():
                raise ValueError(f"{self.name}: bad limit {key}={lim!r} (a GainLimit with "
                                 "0 <= lower < upper and a reason)")
        longest = max(len(ch) for ch in CHANNELS) + max(len(t) for t in
                                                       self.param_terms.values())
        if len(self.param_prefix) + 2 + longest > 16:
            raise ValueError(f"{self.name}: MAVLink parameter names would exceed 16 chars")

    def limit(self, channel: str, term: str) -> tuple[float, float]:
        """(lower, upper) limit of one gain: declared in ``limits``, else (0, inf)."""
        lim = self.limits.get(f"{channel}.{term}")
        return (0.0, math.inf) if lim is None else (lim.lower, lim.upper)

    def bounds(self, channel: str, term: str) -> tuple[float, float]:
        """The tuner's default search range of one gain."""
        for group, terms in self.search_bounds.items():
            if channel in group:
                return terms[term]
        raise KeyError(f"{self.name}.{channel}.{term}")
