"""The worker's word while its frame loop is inside work it cannot report from.

The web side takes a worker silent for ``worker_silent_s`` for hung, kills it and starts
another, which does the same work again: reading and fitting the default library's 132
templates took 1.4 + 4.6 s here and several times that with the machine loaded, and
restarted workers were killed over and over while they loaded (a clean-clone CI run, session
46). One thread per worker says what the loop is doing, every beat, while one piece of work
outlasts a beat. Entering and leaving work costs two lock round trips, not a thread, so the
loop wraps every frame's check for a changed library, however seldom it is slow; a worker
that hangs outside such work (or stopped whole, its threads too) still falls silent.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

TICK_S = 0.25  # how often the thread looks (a beat is due every ``every_s``)


class Heartbeat:
    """Sends ``message()`` every ``every_s`` while :meth:`during` holds it for longer than
    that; :meth:`beating` runs the thread."""

    def __init__(self, send: Callable[[dict[str, Any]], None], every_s: float = 1.0) -> None:
        self._send = send  # never blocks: a beat that finds no room is skipped
        self.every_s = every_s
        self._lock = threading.Lock()  # no beat goes after the work it was for has ended
        self._doing: Callable[[], dict[str, Any]] | None = None
        self._last = 0.0  # when work began or the last beat went

    @contextlib.contextmanager
    def during(self, message: Callable[[], dict[str, Any]]) -> Iterator[None]:
        """Say ``message()`` while the block runs, once it has run a beat (not nested: the
        frame loop does one piece of such work at a time). Made only when a beat is due:
        the frame loop enters such work every frame."""
        with self._lock:
            self._doing, self._last = message, time.monotonic()
        try:
            yield
        finally:
            with self._lock:
                self._doing = None

    @contextlib.contextmanager
    def beating(self) -> Iterator[None]:
        """Run the thread for the block (the worker's whole run)."""
        stop = threading.Event()
        thread = threading.Thread(target=self._beat, args=(stop,), name="worker-heartbeat")
        thread.daemon = True
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join()

    def _beat(self, stop: threading.Event) -> None:
        while not stop.wait(TICK_S):
            with self._lock:
                if self._doing is not None and time.monotonic() - self._last >= self.every_s:
                    self._last = time.monotonic()
                    self._send(self._doing())
