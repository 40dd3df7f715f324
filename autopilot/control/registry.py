"""The controller registry: every control law, in ``CTRL_TYPE`` order, and its dispatch.

Adding a controller is one module in ``autopilot/control/`` declaring a ``SPEC``
(``control.spec.ControllerSpec``, its law kernel included), one entry in ``CONTROLLERS``,
and a gains file ``autopilot/gains/<name>.yaml``.  Everything else (CLI
choices, MAVLink parameters, gains files, the tuner, the flight code) reads this module.

The closed loop does not dispatch on ``CTRL_TYPE`` at run time: ``flight.closed_loop``
compiles one entry per controller (and plant), each inlining that controller's ``LAWS``
kernel only, so numba types and compiles one law per entry and a process compiles only
the controllers it flies.
"""

from __future__ import annotations

import numpy as np
from numba.core import errors, types
from numba.extending import overload

from autopilot.control import ibsm, pid, se3
from autopilot.control.spec import ControllerSpec
from sim.jit import FASTMATH_FLAGS, kernel

CONTROLLERS: tuple[ControllerSpec, ...] = (pid.SPEC, ibsm.SPEC, se3.SPEC)
DEFAULT = "pid"

CTRL_PID = pid.SPEC.ctrl_type
CTRL_IBSM = ibsm.SPEC.ctrl_type
CTRL_SE3 = se3.SPEC.ctrl_type

# Each law as an inlined kernel, in CTRL_TYPE order, for the closed loop's entries
# (``flight.closed_loop``), one compiled per controller: a plain call costs an atomic
# reference-count increment and decrement of each of the law's six array arguments, about
# 40 % of a PID control period.  The module kernels (``SPEC.kernel``) stay plain entries for
# Python callers.
LAWS = tuple(kernel(inline=True)(s.kernel.py_func) for s in CONTROLLERS)


def names() -> tuple[str, ...]:
    """Registered controller names, in ``CTRL_TYPE`` order."""
    return tuple(s.name for s in CONTROLLERS)


def choices_text(conj: str = "or") -> str:
    """'pid, ibsm or se3': the names for help texts and error messages."""
    n = names()
    return f"{', '.join(n[:-1])} {conj} {n[-1]}" if len(n) > 1 else n[0]


def spec(name: str) -> ControllerSpec:
    """The spec of controller ``name``; ValueError naming the choices if unknown."""
    for s in CONTROLLERS:
        if s.name == name:
            return s
    raise ValueError(f"unknown controller '{name}' (choose {choices_text()})")


def spec_by_type(ctrl_type: int) -> ControllerSpec:
    """The spec with ``CTRL_TYPE`` ``ctrl_type``; ValueError if there is none."""
    if isinstance(ctrl_type, bool) or int(ctrl_type) != ctrl_type \
            or not 0 <= int(ctrl_type) < len(CONTROLLERS):
        raise ValueError(f"unknown CTRL_TYPE {ctrl_type!r} (0 to {len(CONTROLLERS) - 1}: "
                         + ", ".join(f"{s.ctrl_type} {s.label}" for s in CONTROLLERS) + ")")
    return CONTROLLERS[int(ctrl_type)]


def control_law(ctrl: int, meas: np.ndarray, ref: np.ndarray, g: np.ndarray,
                cs: np.ndarray, cstate: np.ndarray, dt: float, u: np.ndarray) -> None:
    """Run controller ``ctrl`` (its ``CTRL_TYPE``): writes U1..U4 into ``u``.

    From Python, the controller's module kernel.  In a kernel (``_control_law_kernel``)
    ``ctrl`` must be a compile-time constant: numba then types and inlines that one law.
    """
    spec_by_type(ctrl).kernel(meas, ref, g, cs, cstate, dt, u)


@overload(control_law, inline="always", jit_options={"fastmath": set(FASTMATH_FLAGS),
                                                       "error_model": "numpy"})
def _control_law_kernel(ctrl, meas, ref, g, cs, cstate, dt, u):  # noqa: ANN001, ANN202
    """``control_law`` in kernels: the law of the constant ``ctrl``, inlined."""
    if not isinstance(ctrl, types.IntegerLiteral):
        raise errors.TypingError("control_law needs a constant CTRL_TYPE in a kernel "
                                 f"(got {ctrl}); compile one entry per controller")
    law = LAWS[spec_by_type(ctrl.literal_value).ctrl_type]

    def impl(ctrl, meas, ref, g, cs, cstate, dt, u):  # noqa: ANN001, ANN202
        law(meas, ref, g, cs, cstate, dt, u)
    return impl


def _check() -> None:
    """CONTROLLERS must be in CTRL_TYPE order with unique names and prefixes."""
    for i, s in enumerate(CONTROLLERS):
        if s.ctrl_type != i:
            raise RuntimeError(f"controller {s.name}: CTRL_TYPE {s.ctrl_type}, listed {i}")
    if len(set(names())) != len(CONTROLLERS) or \
            len({s.param_prefix for s in CONTROLLERS}) != len(CONTROLLERS):
        raise RuntimeError("controller names and parameter prefixes must be unique")


_check()
