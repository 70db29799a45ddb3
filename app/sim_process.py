"""The simulator's frames made in a process of their own, as a camera makes its own.

Rendering a simulated Kinect frame (depth image, sensor noise, the SDK's skeleton, the 2D
keypoints) takes 17-26 ms here, the worker's own step (lift, fusion, coach, ghost) 12-13
ms. On the worker's reader thread the two shared one interpreter lock: the worker process
ran at 111-115 % of a core with the second core mostly idle, and the stream held ~21 fps
of the 30 asked (session 35). In a process of their own the frames take the other core.

The child is a plain subprocess (``python -m app.sim_process``), not a multiprocessing
child: the worker is a daemonic process, which may not start those. It reads the
session's spec from its stdin and writes pickled ``("frame", Frame)`` items to its stdout
(``("error", message)`` if the simulator fails); the pipe's buffer holds it a frame or
two ahead of the worker, which paces the simulator as before. When the worker stops
reading (a source switch, or the worker killed) the child's next write finds the pipe
closed, and it exits.

A child takes 2.3-2.7 s here to give its first frame (1.4 s of imports, 0.9 s of numba's
kernels loading and the simulator's first session), which every switch of the simulated
exercise, person or placement waited for. So once a source has streamed a few seconds
(:data:`SPARE_AFTER_FRAMES`: not while it starts, when both cores are busy), the next
child is started and warmed up, and waits for its spec: a switch takes it, and its
first frame comes in 0.35-0.9 s against 2-3.3 s (measured with the machine under load).
A spare whose parent is gone sees its stdin end and exits.
"""

from __future__ import annotations

import itertools
import os
import pickle
import subprocess
import sys
import threading
from collections.abc import Iterator

from pipeline.frame import Frame
from pipeline.sim.motion import SessionSpec

SPARE_AFTER_FRAMES = 90  # a source's frames (3 s) before the next source's child is started
WARM_UP = SessionSpec(exercise="deep_squat", reps=1)  # a spare's first frame, thrown away

_spare: subprocess.Popen | None = None  # started, warming up or waiting for its spec
_spare_lock = threading.Lock()  # sources start on the worker's thread, read on their own


def _start() -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "app.sim_process"], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )


def _take_child() -> subprocess.Popen:
    """The spare child if there is one alive, else a new one."""
    global _spare
    with _spare_lock:
        child, _spare = _spare, None
    return child if child is not None and child.poll() is None else _start()


def _prepare_spare() -> None:
    global _spare
    with _spare_lock:
        if _spare is None or _spare.poll() is not None:
            _spare = _start()


def close_spare() -> None:
    """End the spare child, if any (a worker that stops leaves no process behind)."""
    global _spare
    with _spare_lock:
        child, _spare = _spare, None
    if child is not None:
        child.kill()
        child.wait()


def simulated_frames(session: SessionSpec) -> Iterator[Frame]:
    """``pipeline.sim.session.stream(session, loop=True)``'s frames, made in a subprocess;
    closing the iterator ends it."""
    child = _take_child()
    stdin, stdout = child.stdin, child.stdout  # both pipes, as asked
    try:
        pickle.dump(session, stdin)
        stdin.close()
        for count in itertools.count(1):
            try:
                kind, item = pickle.load(stdout)
            except EOFError:
                raise RuntimeError(
                    f"the simulator's process ended (exit code {child.wait()})"
                ) from None
            if kind == "error":
                raise RuntimeError(f"the simulator failed: {item}")
            if count == SPARE_AFTER_FRAMES:
                _prepare_spare()
            yield item
    finally:
        child.kill()
        child.wait()


def main() -> None:
    """The child: warm up, then frames of the spec on stdin, pickled to stdout, until the
    pipe closes; a spare nobody took (its stdin ended) exits quietly."""
    from pipeline.sim.session import stream

    out = sys.stdout.buffer
    try:
        next(stream(WARM_UP))  # numba's kernels loaded, the simulator's first session built
        session = pickle.load(sys.stdin.buffer)
    except (EOFError, KeyboardInterrupt):  # a spare not needed, or Ctrl-C of the server
        return
    try:
        for simulated in stream(session, loop=True):
            pickle.dump(("frame", simulated.frame), out, protocol=pickle.HIGHEST_PROTOCOL)
            out.flush()
    except (BrokenPipeError, KeyboardInterrupt):  # the worker stopped reading
        os.dup2(os.open(os.devnull, os.O_WRONLY), out.fileno())  # no flush error at exit
    except Exception as exc:  # reported to the worker, which reopens the source
        pickle.dump(("error", f"{type(exc).__name__}: {exc}"), out)
        out.flush()


if __name__ == "__main__":
    main()
