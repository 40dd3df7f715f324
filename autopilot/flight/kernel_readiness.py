"""The vehicle's flight kernels, made ready off the main thread while its link talks.

On an empty numba cache the closed loop a vehicle flies takes 10-20 s to compile.  The
real-time vehicle does not wait for it in silence: its loop starts at once (HEARTBEAT
``MAV_STATE_BOOT``, parameters and missions served, arming refused) and
``KernelReadiness`` compiles, or loads from the disk cache, in a worker thread:

1. the ``run`` entry of the vehicle's plant and controller (``sensed`` with realistic
   sensing: ``kind``) (``warmup.compile_entry``, the
   one implementation the ``python -m autopilot.flight.warmup`` command uses too).  If
   the disk cache has no index for it (``warmup.entry_cached``) and ``compile_in`` is
   ``"process"`` (the default), a ``python -m autopilot.flight.warmup --only`` child
   compiles it into the shared disk cache first and the worker then loads it (~0.1 s):
   a compile in this process holds the GIL for much of its time and delayed heartbeats
   by up to 0.5 s (``benchmarks/bench_first_start.py``; in a child: none, for ~0.2 s
   more to ready).  ``"thread"`` compiles in the worker.  Then the vehicle is ready;
   the worker goes on with the small helper kernels a flight calls
   from Python (gusts, the mixer; about a second on an empty cache), so that a flight
   soon after compiles little on the main thread;
2. then, only if that entry had to be compiled (an empty cache), a background
   ``python -m autopilot.flight.warmup --nice 10`` for the entries the vehicle may switch
   to (``background="plant"``: the other controllers' closed loops of its plant, which a
   CTRL_TYPE change flies; ``"all"``: every other entry; ``"none"``: no warm-up; the
   environment's ``TRICOPTER_NO_WARMUP=1`` also turns it off).  The disk cache is shared,
   so a later switch only loads.  It runs in its own process because a compile holds
   the GIL for much of its time.

numba's compiler lock is held during a compile: a thread that calls a kernel not yet
compiled waits for the compile in progress.  The real-time loop therefore starts the
worker after its first pass, whose telemetry compiles (or loads) the few small kernels
the messages use, and while the vehicle boots it calls none of the worker's kernels: it
cannot arm, and on the ground nothing is integrated.

``take_lines()`` returns the console lines so far (one per kernel, from either stage);
``ready`` and ``error`` say how stage 1 ended, ``ready_s`` after how many seconds.  A
controller changed while the vehicle boots (CTRL_TYPE) is ``request``ed by the loop, which
leaves BOOT only once ``ready_for`` the vehicle's controller of the moment.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from dataclasses import replace

import numpy as np

BACKGROUND_CHOICES = ("plant", "all", "none")
COMPILE_CHOICES = ("process", "thread")
NO_WARMUP_ENV = "TRICOPTER_NO_WARMUP"


class KernelReadiness:
    """Compiles (or loads) one vehicle's kernels in a worker thread (module doc)."""

    def __init__(self, plant: str, controller: str, background: str = "plant",
                 compile_in: str = "process", kind: str = "run") -> None:
        if background not in BACKGROUND_CHOICES:
            raise ValueError(f"background must be one of {BACKGROUND_CHOICES}, "
                             f"got {background!r}")
        if compile_in not in COMPILE_CHOICES:
            raise ValueError(f"compile_in must be one of {COMPILE_CHOICES}, "
                             f"got {compile_in!r}")
        self.plant, self.controller, self.background = plant, controller, background
        if kind not in ("run", "sensed"):
            raise ValueError(f"kind must be run or sensed, got {kind!r}")
        self.compile_in, self.kind = compile_in, kind
        self.error = ""
        self.compiled = False
        self._ready_s: dict[str, float] = {}
        self._wanted: list[str] = [controller]
        self._lines: list[str] = []
        self._lock = threading.Condition()
        self._stage1 = threading.Event()
        self._thread: threading.Thread | None = None
        self._procs: list[subprocess.Popen[str]] = []
        self._stopping = False
        self._idle = False
        self._t0 = 0.0

    @property
    def ready(self) -> bool:
        """True once the first controller's closed loop is ready."""
        return self.ready_for(self.controller)

    @property
    def ready_s(self) -> float:
        """Seconds from ``start`` until the first controller's closed loop was ready."""
        return self._ready_s.get(self.controller, 0.0)

    def ready_for(self, controller: str) -> bool:
        """True once ``controller``'s closed loop (on this plant) is ready."""
        with self._lock:
            return controller in self._ready_s

    def seconds_for(self, controller: str) -> float:
        """Seconds from ``start`` until ``controller``'s closed loop was ready (0 if not)."""
        with self._lock:
            return self._ready_s.get(controller, 0.0)

    def request(self, controller: str) -> None:
        """Make ``controller``'s closed loop ready too (a CTRL_TYPE change while the
        vehicle boots), after those asked for before."""
        with self._lock:
            if controller not in self._wanted:
                self._wanted.append(controller)
                self._lock.notify_all()

    def start(self) -> None:
        """Start the worker thread (once)."""
        if self._thread is None:
            self._t0 = time.perf_counter()
            self._thread = threading.Thread(target=self._work, name="kernel-readiness",
                                            daemon=True)
            self._thread.start()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Until stage 1 has ended (ready or failed); True if it has."""
        return self._stage1.wait(timeout_s)

    def wait_for(self, controller: str, timeout_s: float | None = None) -> bool:
        """Until ``controller``'s closed loop is ready (or the worker failed); True if
        it is ready."""
        with self._lock:
            return self._lock.wait_for(lambda: controller in self._ready_s or self.error,
                                       timeout_s) and controller in self._ready_s

    def join(self, timeout_s: float | None = None) -> bool:
        """Until stage 1, the helpers and the start of a background warm-up are done
        (the worker then only serves ``request``s); True if so."""
        end = None if timeout_s is None else time.monotonic() + timeout_s
        with self._lock:
            while not self._idle:
                left = None if end is None else end - time.monotonic()
                if left is not None and left <= 0:
                    return False
                self._lock.wait(left)
        return True

    def take_lines(self) -> list[str]:
        """Console lines since the last call, oldest first."""
        with self._lock:
            out, self._lines = self._lines, []
        return out

    def stop(self) -> None:
        """Stop the child processes (a compile, the background warm-up) if they run; the
        cache stays valid."""
        with self._lock:
            self._stopping = True
            self._lock.notify_all()
            procs = list(self._procs)
        for proc in procs:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    proc.kill()

    # -- the worker -----------------------------------------------------------------

    def _say(self, line: str) -> None:
        with self._lock:
            self._lines.append(line)

    def _next_wanted(self, block: bool) -> str | None:
        """The next controller asked for and not yet made ready (None: none, or stopping)."""
        with self._lock:
            while True:
                todo = [c for c in self._wanted if c not in self._ready_s]
                if todo or not block or self._stopping:
                    return todo[0] if todo and not self._stopping else None
                self._lock.wait()

    def _make_ready(self, controller: str) -> bool:
        """Compile or load one closed loop; False (and ``error`` set) if that failed."""
        from autopilot.flight import warmup

        try:
            child = ""
            kind = self.kind
            if self.compile_in == "process" and not warmup.entry_cached(self.plant,
                                                                        controller, kind):
                child = self._compile_in_child(controller)
            if self._stopping:
                return False
            seconds = warmup.compile_entry(self.plant, controller, kind)
            loaded = warmup.entry_loaded(self.plant, controller, kind)
            line = warmup.entry_line(self.plant, controller, kind, seconds)
            if child and loaded:
                line = f"{child} in a child process, loaded here in {seconds:.1f} s"
        except Exception as exc:  # noqa: BLE001  (reported; the vehicle stays in BOOT)
            with self._lock:
                self.error = f"{type(exc).__name__}: {exc}"
                self._lock.notify_all()
            return False
        with self._lock:
            self._ready_s[controller] = time.perf_counter() - self._t0
            self._lines.append(f"kernel {line}")
            self._lock.notify_all()
        self.compiled = self.compiled or bool(child) or not loaded
        return True

    def _compile_in_child(self, controller: str) -> str:
        """Compile the closed loop into the disk cache in a ``python -m
        autopilot.flight.warmup --only`` child; its line ('' if it did not succeed: the
        worker compiles in this process then)."""
        argv = [sys.executable, "-m", "autopilot.flight.warmup", "--only",
                f"{self.plant}:{controller}:{self.kind}"]
        with self._lock:
            if self._stopping:
                return ""
            try:
                proc = subprocess.Popen(argv, stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL,
                                        stdin=subprocess.DEVNULL, text=True)
            except OSError:
                return ""
            self._procs.append(proc)
        out, _ = proc.communicate()
        lines = [ln.strip() for ln in out.splitlines() if ln.startswith(f"{self.kind} ")]
        return lines[0] if proc.returncode == 0 and lines else ""

    def _work(self) -> None:
        try:
            self._boot()
        finally:
            self._stage1.set()
            with self._lock:
                self._idle = True
                self._lock.notify_all()
        if not self.error:
            while (controller := self._next_wanted(block=True)) is not None:
                if not self._make_ready(controller):
                    return

    def _boot(self) -> None:
        """Stage 1 (every closed loop asked for so far), the helpers, stage 2."""
        while (controller := self._next_wanted(block=False)) is not None:
            if not self._make_ready(controller):
                return
        self._stage1.set()
        t1 = time.perf_counter()
        try:
            prime_flight_helpers(self.plant, self.controller, self.kind == "sensed")
        except Exception as exc:  # noqa: BLE001  (the first flight compiles them then)
            self._say(f"kernel helpers failed: {type(exc).__name__}: {exc}")
        else:
            self._say(f"kernel helpers ({self.plant} plant) {time.perf_counter() - t1:.1f} s")
        if self.compiled:
            self._background()

    def _background(self) -> None:
        """Start the background warm-up (stage 2) and forward its lines from a thread."""
        if self.background == "none" or os.environ.get(NO_WARMUP_ENV) == "1":
            return
        argv = background_argv(self.plant, self.controller, self.background, self.kind)
        with self._lock:
            if self._stopping:
                return
            try:
                proc = subprocess.Popen(argv, stdout=subprocess.PIPE,
                                        stderr=subprocess.DEVNULL,
                                        stdin=subprocess.DEVNULL, text=True)
            except OSError as exc:
                self._lines.append(f"background warm-up not started: {exc}")
                return
            self._procs.append(proc)
        threading.Thread(target=self._forward, args=(proc,), name="kernel-warmup",
                         daemon=True).start()

    def _forward(self, proc: subprocess.Popen[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            self._say(f"background warm-up: {line.rstrip()}")
        proc.wait()


def background_argv(plant: str, controller: str, background: str,
                    kind: str = "run") -> list[str]:
    """The warm-up command of stage 2 (module doc) for the vehicle's plant/controller and
    entry kind (``run``, or ``sensed`` with realistic sensing)."""
    argv = [sys.executable, "-m", "autopilot.flight.warmup", "--nice", "10",
            "--skip", f"{plant}:{controller}:{kind}"]
    if background == "plant":
        argv += ["--plant", plant, "--kind", kind]
    return argv


def prime_flight_helpers(plant: str, controller: str, sensed: bool = False) -> None:
    """Call the kernels a flight calls from Python besides its closed loop (gusts, the
    mixer of the actuator outputs), with the vehicle's argument types."""
    from autopilot.control.layout import REF_SIZE
    from autopilot.flight.flight import Flight
    from sim.environment import wind_from_speed
    from sim.sensor_params import SensorParams

    flight = Flight(plant=plant, controller=controller, rng=np.random.default_rng(0),
                    sensors=SensorParams() if sensed else None)
    flight.params = replace(flight.params, environment=wind_from_speed(1.0, 0.0))
    flight.advance(np.zeros((2, REF_SIZE)))
    flight.actuator_outputs()
    flight.quaternion  # noqa: B018  (the attitude conversions of telemetry)
    flight.euler_rates_rad_s  # noqa: B018
