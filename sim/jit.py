"""The one numba configuration of every flight kernel (plant, control laws, closed loop).

``error_model="numpy"``: a division by zero gives inf or nan (caught by the kernels'
non-finite checks) instead of raising, so no per-division zero test is compiled in.
Fast-math is limited to two rounding-level freedoms that do not depend on context: no
signed zeros (``nsz``) and reciprocals (``arcp``); ``nnan`` and ``ninf`` stay off
because the kernels test for non-finite values.  Fused multiply-add (``contract``) and
reassociation (``reassoc``) are off: with either, a kernel's machine code, and the last
bits of a flight, depended on what the process had compiled before (LLVM links a callee
compiled in the same process into its caller, where it can fuse or reorder across the
call, but calls a callee loaded from the disk cache; reassociation also ranks operands
differently from one compile to the next).  A campaign flown on workers that loaded the
kernels then differed from the same campaign flown where they were compiled
(``tests/test_kernel_entries.py``).  They were worth about 20 % of the tuner's speed.

The compiled kernels are cached on disk, in a folder named after a hash of every kernel
source file (``sim/``, ``autopilot/control/``, ``autopilot/estimation/``,
``autopilot/flight/closed_loop.py`` and ``sensed_loop.py``; the rest of
``autopilot/flight/`` is plain Python that no kernel calls): numba checks only a cached
function's own file, so a kernel that inlines or calls code from another
file would otherwise keep stale code after that file changed. The folder is under
``$NUMBA_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/tricopter-autopilot`` (default
``~/.cache``); a changed source gets a new folder, so no cache ever needs deleting.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba import njit

FASTMATH_FLAGS = frozenset({"nsz", "arcp"})
_ROOT = Path(__file__).resolve().parent.parent
KERNEL_SOURCES = ("sim", "autopilot/control", "autopilot/estimation",
                  "autopilot/flight/closed_loop.py", "autopilot/flight/sensed_loop.py",
                  "autopilot/flight/sensed_swarm.py")


def kernel_source_hash() -> str:
    """SHA-256 (first 16 hex digits) of every kernel source file, names and bytes."""
    h = hashlib.sha256()
    for source in KERNEL_SOURCES:
        root = _ROOT / source
        for path in sorted(root.rglob("*.py")) if root.is_dir() else [root]:
            h.update(str(path.relative_to(_ROOT)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def kernel_cache_dir() -> Path:
    """Where the compiled kernels of these sources are cached (see the module doc)."""
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"),
        "tricopter-autopilot")
    folder = Path(base) / f"kernels-{kernel_source_hash()}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        folder = Path(tempfile.gettempdir()) / "tricopter-autopilot" / folder.name
        folder.mkdir(parents=True, exist_ok=True)
    return folder


numba.config.CACHE_DIR = str(kernel_cache_dir())  # before any kernel is decorated


def kernel(fn: Callable[..., Any] | None = None, *, parallel: bool = False,
           inline: bool = False) -> Any:
    """``numba.njit`` with the project's kernel options, cached; usable bare or called.

    ``inline`` inlines the function into its callers at numba's level: a plain call
    increments and decrements the reference count of every array argument, atomically,
    which costs more than the plant derivative itself (RK4 step of the full plant 340 ns
    called, 165 ns inlined).  Use it for the small functions called several times per
    plant step.  Not for whole RK4 steps: inlining ``rk4_step_paper`` into the closed
    loop measured 617 against 444 ns per control period (paper plant, PID, one thread)
    while the stages were array rows; with them in scalars it is about 20 % faster on
    the full plant but takes 2-2.5x as long to compile (numba inlines both plants' step
    before it prunes the other one): 37-57 s an entry instead of 19-23 s.
    """
    options = dict(cache=True, error_model="numpy", fastmath=set(FASTMATH_FLAGS),
                   parallel=parallel, inline="always" if inline else "never")
    if fn is None:
        return njit(**options)
    return njit(**options)(fn)
