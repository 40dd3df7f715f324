"""Sine and cosine together, fast for the small angles a flying vehicle has.

The plant derivatives need sin and cos of roll, pitch and the tail tilt 8 times per
control period; libm's ``sincos`` was the largest single cost of the paper plant's RK4
(about 10 ns a call).  For |x| <= pi/4 this evaluates the Taylor series to x^15 (sin)
and x^16 (cos) by Horner's rule: the truncation error is below 5e-17, so the result is
within about one unit in the last place of libm's.  Larger angles use libm.
"""

from __future__ import annotations

import math

from sim.jit import kernel

_QUARTER_PI = math.pi / 4.0

# 1/n! for the odd (sin) and even (cos) terms.
_S3, _S5, _S7 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0
_S9, _S11, _S13, _S15 = 1.0 / 362880.0, -1.0 / 39916800.0, 1.0 / 6227020800.0, \
    -1.0 / 1307674368000.0
_C2, _C4, _C6 = -0.5, 1.0 / 24.0, -1.0 / 720.0
_C8, _C10, _C12 = 1.0 / 40320.0, -1.0 / 3628800.0, 1.0 / 479001600.0
_C14, _C16 = -1.0 / 87178291200.0, 1.0 / 20922789888000.0


@kernel(inline=True)
def sin_cos(x: float) -> tuple[float, float]:
    """(sin x, cos x) for x in rad."""
    if not (-_QUARTER_PI <= x <= _QUARTER_PI):
        return math.sin(x), math.cos(x)
    z = x * x
    s = x + x * z * (_S3 + z * (_S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * (_S13
                                                                          + z * _S15))))))
    c = 1.0 + z * (_C2 + z * (_C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (_C12 + z * (
        _C14 + z * _C16)))))))
    return s, c
