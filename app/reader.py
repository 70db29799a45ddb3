"""A source's frames pulled on a thread of their own, so a source that blocks never blocks
the worker.

A camera that hangs inside its driver (``capture.read()`` never returning) would otherwise
hold the worker's loop: no status, no commands, no switching away. Here the loop waits for
the next frame with a timeout and stays free to report "stalled" and to take a new source;
the stuck thread is abandoned (a daemon) and exits if the source ever returns. Two frames
are buffered at most, so nothing queues up behind a slow pipeline.

A camera (``keep_latest``) is read at its own pace whatever the worker's: when the worker is
behind, the oldest waiting frame is dropped (and counted in ``missed``) rather than the
camera left unread. Left unread, its driver would hand out frames it had buffered long ago,
stamped on arrival as if new; read at its pace, each frame's time is when it was taken and
the worker always gets the newest one. A file or the simulator waits for the worker instead:
none of its frames is missed.
"""

from __future__ import annotations

import contextlib
import queue
import threading
from collections.abc import Iterator

from pipeline.errors import KinefitError
from pipeline.frame import Frame


class SourceEnded(KinefitError):
    """The source has no more frames."""


class Reader:
    def __init__(self, frames: Iterator[Frame], keep_latest: bool = False) -> None:
        self._queue: queue.Queue[tuple[str, object]] = queue.Queue(maxsize=2)
        self._closed = threading.Event()
        self._keep_latest = keep_latest
        self.missed = 0  # a camera's frames dropped unseen while the worker was behind
        self._thread = threading.Thread(
            target=self._run, args=(frames,), name="kinefit-source", daemon=True
        )
        self._thread.start()

    def _put(self, item: tuple[str, object]) -> bool:
        while not self._closed.is_set():
            try:
                self._queue.put(item, timeout=0.2)
                return True
            except queue.Full:
                continue
        return False

    def _put_latest(self, item: tuple[str, object]) -> bool:
        while not self._closed.is_set():
            try:
                self._queue.put_nowait(item)
                return True
            except queue.Full:
                with contextlib.suppress(queue.Empty):  # the worker may have just taken it
                    self._queue.get_nowait()
                    self.missed += 1
        return False

    def _run(self, frames: Iterator[Frame]) -> None:
        put_frame = self._put_latest if self._keep_latest else self._put
        try:
            for frame in frames:
                if not put_frame(("frame", frame)):
                    break
            else:
                self._put(("end", None))
        except Exception as exc:  # handed to the worker's loop, which reopens the source
            self._put(("error", exc))
        finally:
            close = getattr(frames, "close", None)
            if close is not None:
                close()  # a generator's ``finally`` (camera release) runs on this thread

    def get(self, timeout: float) -> Frame | None:
        """The next frame, None if none came within ``timeout`` s; the source's own exception
        if it raised, :class:`SourceEnded` if it ended."""
        try:
            kind, value = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        if kind == "error":
            raise value  # type: ignore[misc]
        if kind == "end":
            raise SourceEnded("the source ended")
        return value  # type: ignore[return-value]

    def close(self) -> None:
        self._closed.set()
