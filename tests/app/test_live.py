"""The web process's end of the worker's queue (``app/live.py``), on real processes."""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import os
import pickle
import queue
import signal
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

import app.live
from app.hub import Hub
from app.live import Live, _only_the_worker_writes
from app.sources import SourceSpec
from app.store import Store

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


def _stuck_halfway(templates_dir, spec, out: mp.Queue, commands, pose_model) -> None:
    """A worker that speaks once, then stops halfway through its next message and stays
    alive (a hang while its queue's feeder thread was writing a picture)."""
    writer = out._writer  # the queue's own framing: a 4-byte length, then the pickle
    out._sem.acquire()  # a place in the queue, as ``put`` takes one
    writer.send_bytes(pickle.dumps({"type": "status", "state": "running"}))
    out._sem.acquire()
    os.write(writer.fileno(), struct.pack("!i", len(PICTURE)) + PICTURE[:100])
    threading.Event().wait()


def test_a_worker_hung_halfway_through_a_message_is_killed_and_restarted(tmp_path, monkeypatch):
    """The pump sits in a read that only the worker's death ends, so the silence is
    watched by a thread of its own; before, nobody noticed and nothing ever restarted."""
    monkeypatch.setattr(app.live, "worker", SimpleNamespace(run=_stuck_halfway))
    store = Store(tmp_path / "db.sqlite3")
    live = Live(store=store, hub=Hub(), templates_dir=str(tmp_path), spec=SourceSpec(),
                silent_s=1.0)  # fmt: skip
    live.start(asyncio.new_event_loop())
    first = live.worker_pid
    try:
        deadline = time.monotonic() + 60
        while live.restarts == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert live.restarts >= 1, "the hung worker was never replaced"
        assert "hung" in live.last_status["error"]
        while live.worker_pid == first and time.monotonic() < deadline:
            time.sleep(0.1)
        assert live.worker_pid != first
    finally:
        live.stop()


SAID = [  # what a worker says while it starts, loads its templates and runs, every second
    {"type": "status", "state": "starting", "doing": "waiting for the source's first frame"},
    {"type": "status", "state": "starting", "doing": "waiting for the source's first frame"},
    {"type": "status", "state": "starting", "doing": "loading templates"},
    {"type": "status", "state": "running", "fps": 29.0},
    {"type": "status", "state": "running", "fps": 30.0},
    {"type": "status", "state": "error", "error": "unplugged (1.4 s more)"},
    {"type": "status", "state": "error", "error": "unplugged (0.4 s more)"},
    {"type": "status", "state": "running", "fps": 30.0},
]


def _says(templates_dir, spec, out: mp.Queue, commands, pose_model) -> None:
    for message in SAID:
        out.put(message)
    threading.Event().wait()


def test_the_server_logs_each_change_of_the_workers_state_once(tmp_path, monkeypatch, caplog):
    """The status every second overwrites the last: a restart's or a slow start's story
    (a CI failure's) was left nowhere but in the log's requests."""
    monkeypatch.setattr(app.live, "worker", SimpleNamespace(run=_says))
    caplog.set_level("INFO", logger="kinefit")
    live = Live(store=Store(tmp_path / "db.sqlite3"), hub=Hub(), templates_dir=str(tmp_path),
                spec=SourceSpec())  # fmt: skip
    live.start(asyncio.new_event_loop())
    try:
        deadline = time.monotonic() + 60
        while live.last_status != SAID[-1] and time.monotonic() < deadline:
            time.sleep(0.1)
    finally:
        live.stop()
    assert [r.getMessage() for r in caplog.records if r.name == "kinefit"] == [
        "worker starting: waiting for the source's first frame",
        "worker starting: loading templates",
        "worker running",
        "worker error: unplugged (1.4 s more)",
        "worker running",
    ]


STOP_AND_EXIT = """
import asyncio, signal, sys
from types import SimpleNamespace
import app.live
from app.hub import Hub
from app.live import Live
from app.sources import SourceSpec
from app.store import Store
from tests.app.test_live import SAID, _says

app.live.worker = SimpleNamespace(run=_says)
if sys.argv[3] == "slow":  # a loaded machine: each queue's feeder thread ends late
    import multiprocessing.queues, time
    feed = multiprocessing.queues.Queue._feed
    def late(*args):
        feed(*args)
        time.sleep(0.5)
    multiprocessing.queues.Queue._feed = staticmethod(late)
live = Live(store=Store(sys.argv[1]), hub=Hub(), templates_dir=sys.argv[2], spec=SourceSpec())
live.start(asyncio.new_event_loop())
while live.last_status != SAID[-1]:
    pass
live.stop()
signal.raise_signal(signal.SIGTERM)  # as uvicorn ends on one: no exit handlers run
"""


@pytest.mark.parametrize("feeder", ["prompt", "slow"])
def test_a_stopped_server_leaves_no_semaphore_behind(tmp_path, feeder):
    """Every stop of ``kinefit serve`` ended with "resource_tracker: There appear to be 6
    leaked semaphore objects to clean up at shutdown": the worker's last queues were
    still held when uvicorn, its shutdown done, raised the SIGTERM it had caught again,
    which ends the process before any exit handler (theirs would unlink them). Then, on a
    loaded machine, 2: the commands queue's feeder thread, which holds two, had not ended
    yet ("slow": it ends half a second late)."""
    done = subprocess.run(
        [sys.executable, "-c", STOP_AND_EXIT, str(tmp_path / "db.sqlite3"), str(tmp_path),
         feeder],
        cwd=Path(__file__).parents[2], capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == -signal.SIGTERM, done.stderr
    assert "leaked" not in done.stderr, done.stderr
