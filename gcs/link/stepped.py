"""What the ground station's links share (``gcs.link.vehicle_link.VehicleLink``,
``gcs.link.fleet_link.FleetLink``): their ``step()`` run on a daemon thread, or by a
caller waiting for a condition when no thread runs; and listeners that cannot stop the
link.

A class using it sets ``_thread`` (None), ``_stop`` (a ``threading.Event``), ``_idle_s``
(s between rounds), ``_clock`` (monotonic s), ``_lock``, ``_events`` (the events of
the round, a list), ``_listeners``, ``_broken_listeners`` (a set) and
``listener_errors`` (0), and defines ``step()``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

logger = logging.getLogger("gcs.link")


class SteppedLink:
    """The thread, the waiting and the listener calls of a link (module doc)."""

    _thread_name = "gcs-link"
    _thread: threading.Thread | None
    _stop: threading.Event
    _idle_s: float
    _clock: Callable[[], float]
    _lock: Any
    _events: list[Any]
    _listeners: list[Callable[[Any], None]]
    _broken_listeners: set[int]
    listener_errors: int

    def step(self, now_s: float | None = None) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self) -> None:
        """Run ``step`` on a daemon thread until ``stop``."""
        if self.running:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=self._thread_name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.step()
            self._stop.wait(self._idle_s)

    def _stop_thread(self) -> None:
        """End the thread (if any; not when called from it), waiting up to 2 s."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        self._thread = None

    def wait_until(self, predicate: Callable[[], bool], timeout_s: float,
                   poll_s: float = 0.005) -> bool:
        """Wait (stepping the link if no thread runs it) until ``predicate()``; True if so."""
        end = self._clock() + timeout_s
        while True:
            if predicate():
                return True
            if self._clock() >= end:
                return False
            if not self.running:
                self.step()
            time.sleep(poll_s)

    def _unsubscriber(self, listener: Callable[[Any], None]) -> Callable[[], None]:
        """The function that removes ``listener`` again."""
        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)
        return unsubscribe

    def _deliver_pending(self) -> None:
        """Hand the events gathered so far to every listener, outside the lock."""
        with self._lock:
            events, self._events = self._events, []
            listeners = list(self._listeners)
        for event in events:
            for listener in listeners:
                self._deliver(listener, event)

    def _deliver(self, listener: Callable[[Any], None], event: Any) -> None:
        """Call ``listener(event)``; an exception is counted, and the first of each
        listener logged with its traceback (a broken listener must not stop the link)."""
        try:
            listener(event)
        except Exception:
            with self._lock:
                self.listener_errors += 1
                first = id(listener) not in self._broken_listeners
                self._broken_listeners.add(id(listener))
            if first:
                logger.exception("gcs link listener %r raised on %s (logged once; counted "
                                 "in listener_errors)", listener, type(event).__name__)
