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
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from collections.abc import Iterator

from pipeline.frame import Frame
from pipeline.sim.motion import SessionSpec


def simulated_frames(session: SessionSpec) -> Iterator[Frame]:
    """``pipeline.sim.session.stream(session, loop=True)``'s frames, made in a subprocess;
    closing the iterator ends it."""
    child = subprocess.Popen(
        [sys.executable, "-m", "app.sim_process"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
    )
    stdin, stdout = child.stdin, child.stdout  # both pipes, as asked
    try:
        pickle.dump(session, stdin)
        stdin.close()
        while True:
            try:
                kind, item = pickle.load(stdout)
            except EOFError:
                raise RuntimeError(
                    f"the simulator's process ended (exit code {child.wait()})"
                ) from None
            if kind == "error":
                raise RuntimeError(f"the simulator failed: {item}")
            yield item
    finally:
        child.kill()
        child.wait()


def main() -> None:
    """The child: frames of the spec on stdin, pickled to stdout, until the pipe closes."""
    from pipeline.sim.session import stream

    out = sys.stdout.buffer
    session = pickle.load(sys.stdin.buffer)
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
