"""The web process's end of the worker's queue (``app/live.py``), on real processes."""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import signal
import threading

from app.live import _only_the_worker_writes

PICTURE = b"\xff" * 40_000  # about a camera frame's JPEG: more than a pipe writes at once


def _put_pictures(out: mp.Queue, ready: mp.Event) -> None:
    """A worker sending pictures faster than anyone reads them."""
    for _ in range(8):
        out.put(PICTURE)
    ready.set()  # the feeder thread is now stuck halfway through a message: the pipe is full
    threading.Event().wait()


def test_a_worker_killed_halfway_through_a_message_ends_the_read():
    """Before, the pump's ``get(timeout=0.5)`` waited for the rest of the half-written
    message for ever (this process held the pipe's write end open too), so a worker that
    died while the pump was behind was never noticed or restarted."""
    context = mp.get_context("spawn")
    out, ready = context.Queue(maxsize=8), context.Event()
    worker = context.Process(target=_put_pictures, args=(out, ready), daemon=True)
    worker.start()
    _only_the_worker_writes(out)
    assert ready.wait(60), "the worker never started"
    threading.Event().wait(0.3)  # its feeder thread fills the pipe
    os.kill(worker.pid, signal.SIGKILL)
    worker.join()
    ended = threading.Event()

    def read() -> None:
        while True:
            try:
                out.get(timeout=0.5)
            except queue.Empty:  # would mean the pipe can still be written to
                continue
            except (OSError, EOFError):  # the end of the pipe: its only writer died
                ended.set()
                return

    threading.Thread(target=read, daemon=True).start()
    assert ended.wait(20), "the read still waits for the dead worker's half message"
    out.cancel_join_thread()
