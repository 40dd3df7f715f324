"""sim/trig.py: the small-angle sin/cos agrees with libm to about one ulp everywhere."""

from __future__ import annotations

import math

import numpy as np

from sim.trig import sin_cos


def test_sin_cos_matches_libm_to_an_ulp():
    rng = np.random.default_rng(0)
    xs = np.concatenate((np.linspace(-4.0, 4.0, 20001), rng.uniform(-0.8, 0.8, 20000),
                         [0.0, -0.0, 1e-300, math.pi / 4, -math.pi / 4,
                          np.nextafter(math.pi / 4, 1.0), 1e-8]))
    worst = 0.0
    for x in xs:
        s, c = sin_cos(float(x))
        for got, want in ((s, math.sin(x)), (c, math.cos(x))):
            ulp = math.ulp(want) if want != 0.0 else 5e-324
            worst = max(worst, abs(got - want) / ulp)
    assert worst <= 2.0


def test_sin_cos_of_non_finite_is_nan():
    for x in (math.nan, math.inf, -math.inf):
        s, c = sin_cos(x)
        assert math.isnan(s) and math.isnan(c)
