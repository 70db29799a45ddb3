"""The web process's side of the live stream: starts and watches the worker, pumps its queue.

One thread reads the worker's queue and hands each message on: frames to the hub (encoded
once), the avatar (newest only) and the recorder; rep events to the store and the hub;
status events to the hub, with what only this process knows (clients, session). The same
thread restarts a worker process that died, with backoff, and says so in a status event; a
worker that is alive but silent for ``silent_s`` (it reports every second, even while its
source stalls) is taken for hung and killed by a watchdog thread, then restarted by the
pump. Each worker gets fresh queues: one killed while holding a queue's lock would leave
that queue locked for its successor. This process closes its copy of the frame queue's
write end (:func:`_only_the_worker_writes`), so a worker killed halfway through a message
ends the pump's read instead of stalling it.

A rep is stored (one committed row) before anyone is told of it, so every rep a client or
the API has seen survives a kill of either process; rep events carry the stored row's
``id`` and ``number``, so a client can tell a lost or repeated rep. Sessions begin when a
source starts and end when it is switched or the server stops.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import multiprocessing as mp
import queue
import threading
import time
from collections.abc import Callable
from typing import Any

from app import worker
from app.hub import Hub
from app.recorder import Recorder
from app.sources import SourceSpec
from app.store import Store
from app.wire import event_message, frame_message

RESTART_S = (1.0, 30.0)  # first and longest wait before a dead worker is started again
FIRST_WORDS_S = 60.0  # a new worker's allowance for its imports before it must speak
FEEDER_END_S = 1.0  # how long a stop waits for a queue's feeder thread to end
LIVE_ONLY = ("withdraws", "end_index")  # a rep message's parts for the pages, not the store
NOT_STORED = ("type", "count", "source", *LIVE_ONLY)  # a rep message's parts not its result
log = logging.getLogger("kinefit")


def _only_the_worker_writes(out: mp.Queue) -> None:
    """Close this process's copy of the queue's write end; the worker holds its own.

    CPython's queue keeps both ends of its pipe in every process, and its ``get(timeout)``
    bounds only the wait for the first byte (python/cpython#87971). A worker killed while
    writing a message longer than the pipe takes at once (a camera picture is tens of kB;
    a pump behind fills the pipe) leaves half a message that this process's own write end
    keeps from ever ending, so ``get`` would wait for the rest for ever and the dead worker
    would never be noticed or restarted. With the worker the only writer, its death ends
    the read (``OSError``: end of file during message; ``EOFError`` between messages).
    This process never puts on that queue."""
    out._writer.close()


class Live:
    """Worker process + pump thread; thread-safe ``switch``/``status`` for the API."""

    def __init__(
        self,
        *,
        store: Store,
        hub: Hub,
        templates_dir: str,
        spec: SourceSpec,
        frame_queue: int = 8,
        silent_s: float = 20.0,
        on_frame: Callable[[dict], None] | None = None,
        pose_model: str | None = None,
    ) -> None:
        self.store, self.hub, self.templates_dir = store, hub, templates_dir
        self.pose_model = pose_model
        self.spec = spec
        self.recorder = Recorder()
        self.on_frame = on_frame
        self.silent_s = silent_s
        self._context = mp.get_context("spawn")
        self._queue_size = frame_queue + 16
        self._out: mp.Queue | None = None
        self._commands: mp.Queue | None = None
        self._heard = time.monotonic()  # when the worker last sent anything
        self._spoken = False  # has this worker process sent anything yet?
        self._process: mp.process.BaseProcess | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, name="kinefit-pump", daemon=True)
        self._watchdog = threading.Thread(target=self._watch, name="kinefit-watch", daemon=True)
        self._killed_silent: float | None = None  # the silence the watchdog killed a worker for
        self._lock = threading.Lock()
        self._ended: tuple[dict | None, int | None] = (None, None)  # source, session switched from
        self._switching = False  # frames now are the old source's, until the new one speaks
        self.session_id: int | None = None
        self.last_status: dict[str, Any] = {"type": "status", "state": "starting"}
        self.last_rep: dict[str, Any] | None = None
        self.count = 0
        self.restarts = 0

    # ---- lifecycle -------------------------------------------------------------------
    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._new_session()
        self._spawn()
        self._thread.start()
        self._watchdog.start()

    def stop(self) -> None:
        self._stop.set()
        if self._commands is not None:
            self._commands.put({"cmd": "stop"})
        if self._process is not None:
            self._process.join(timeout=3)
            if self._process.is_alive():
                self._process.terminate()
                self._process.join(timeout=2)
        self._thread.join(timeout=3)
        self._watchdog.join(timeout=3)
        self._drop_queues()
        if self.session_id is not None:
            self.store.end_session(self.session_id)

    def _drop_queues(self) -> None:
        """Close the worker's queues and let them go: their semaphores are unlinked when
        they are collected, and those still held at exit were reported by every stop of
        the server ("resource_tracker: There appear to be 6 leaked semaphore objects").
        A queue's feeder thread (started by this process's first put: the commands') holds
        two of them until it ends, a moment after ``close``; on a loaded machine it was
        still running when uvicorn raised its SIGTERM, and 2 were reported. It is given a
        second to end, not waited for: a dead worker may never read what it still holds."""
        for old in (self._out, self._commands):
            if old is not None:
                old.cancel_join_thread()  # never wait on a dead worker's queue at exit
                old.close()
                feeder = getattr(old, "_thread", None)  # CPython's: see the docstring
                if feeder is not None:
                    feeder.join(timeout=FEEDER_END_S)
        self._out = self._commands = None

    def _spawn(self) -> None:
        self._drop_queues()
        self._out = self._context.Queue(maxsize=self._queue_size)
        self._commands = self._context.Queue()
        self._heard, self._spoken = time.monotonic(), False  # before the watchdog sees it
        self._killed_silent = None
        self._process = self._context.Process(
            target=worker.run,
            args=(
                self.templates_dir,
                self.spec.model_dump(),
                self._out,
                self._commands,
                self.pose_model,
            ),
            name="kinefit-worker",
            daemon=True,
        )
        self._process.start()
        _only_the_worker_writes(self._out)

    @property
    def worker_pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    @property
    def worker_alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    # ---- commands -----------------------------------------------------------------------
    def switch(self, spec: SourceSpec) -> int:
        """Change the source (and exercise); returns the new session's id."""
        with self._lock:
            self._ended = (self.spec.model_dump(), self.session_id)
            self.spec, self._switching = spec, True
            self._new_session()
            self._commands.put({"cmd": "source", "spec": spec.model_dump()})
            return self.session_id

    def _new_session(self) -> None:
        if self.session_id is not None:
            self.store.end_session(self.session_id)
        self.session_id = self.store.start_session(
            {**self.spec.model_dump(), "label": self.spec.label()}
        )
        self.count, self.last_rep = 0, None

    def status(self) -> dict[str, Any]:
        return {
            **self.last_status,
            "silent_s": round(time.monotonic() - self._heard, 1),
            "source": self.spec.model_dump(),
            "label": self.spec.label(),
            "session": self.session_id,
            "count": self.count,
            "clients": self.hub.clients,
            "worker_alive": self.worker_alive,
            "worker_pid": self.worker_pid,
            "restarts": self.restarts,
            "recording": self.recorder.active,
            "recorded_frames": self.recorder.n_frames,
        }

    # ---- the pump ----------------------------------------------------------------------
    def _publish(self, text: str, *, droppable: bool = False) -> None:
        if self._loop is not None and not self._loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                self._loop.call_soon_threadsafe(self.hub.publish, text, droppable)

    def _pump(self) -> None:
        wait = RESTART_S[0]
        while not self._stop.is_set():
            try:
                message = self._out.get(timeout=0.5)
            except (queue.Empty, OSError, EOFError, ValueError) as gone:
                if self._stop.is_set():
                    continue
                if not isinstance(gone, queue.Empty):  # the worker's end closed: it is dying
                    self._process.join(timeout=0.5)  # (or the queue was replaced meanwhile)
                if not self.worker_alive:
                    silent = self._killed_silent
                    why = f"stopped (exit code {self._process.exitcode})"
                    if silent is not None:
                        why = f"was silent for {silent:.0f} s (hung); killed"
                    self._restart_worker(wait, why)
                    wait = min(2 * wait, RESTART_S[1])
                continue
            self._heard, self._spoken = time.monotonic(), True
            wait = RESTART_S[0]
            try:
                self._handle(message)
            except Exception as exc:  # one bad message must not stop the stream
                log.exception("live message not handled")
                self._publish(
                    event_message({"type": "status", "state": "error", "error": str(exc)})
                )

    def _watch(self) -> None:
        """Kill a worker silent for longer than allowed; the pump restarts it. A thread of
        its own, because the pump may be inside a read that only the worker's death ends:
        one that stopped halfway through writing a message never writes the rest."""
        while not self._stop.wait(0.5):
            process = self._process  # first: a new worker's ``_heard`` is set before it
            silent = time.monotonic() - self._heard
            allowed = self.silent_s if self._spoken else max(self.silent_s, FIRST_WORDS_S)
            if silent > allowed and process.is_alive() and self._killed_silent is None:
                self._killed_silent = silent
                process.kill()

    def _restart_worker(self, wait: float, why: str) -> None:
        self.restarts += 1
        log.warning("the worker %s; restarting in %.0f s", why, wait)
        self.last_status = {
            "type": "status",
            "state": "restarting",
            "error": f"the worker {why}; restarting",
            "retry_s": wait,
        }
        self._publish(event_message(self.status()))
        if self._stop.wait(wait):
            return
        with self._lock:  # a switch meanwhile would put its command into the old queue
            self._new_session()  # the new worker counts from zero
            self._spawn()

    def _handle(self, message: dict[str, Any]) -> None:
        kind = message["type"]
        if kind == "frame":
            if self._switching:  # sent before the switch reached the worker: its count and
                return  # pose are the old source's (the page showed the old count again)
            self.recorder.offer(message)
            if self.on_frame is not None:
                self.on_frame(message)
            self._publish(frame_message(message), droppable=True)
        elif kind == "rep":
            with self._lock:
                session, current = self.session_id, self.spec.model_dump()
                ended_source, ended_session = self._ended
            rep = {k: v for k, v in message.items() if k not in NOT_STORED}
            source = message.get("source", current)
            if source != current:  # the old source's last rep, sent before the switch reached
                if source == ended_source and ended_session is not None:  # the worker
                    withdraws = message.get("withdraws")  # its own session, not the new one
                    if withdraws is not None:
                        self.store.withdraw_rep(ended_session, **withdraws)
                    self.store.add_rep(ended_session, rep)
                return
            withdraws = message.get("withdraws")
            if withdraws is not None and self.store.withdraw_rep(session, **withdraws):
                self.count -= 1  # it was this rep's set-up (LiveCoach.withdrawn)
            row, number = self.store.add_rep(session, rep)  # committed before anyone hears
            if rep["exercise"] != "unknown":
                self.count += 1
            live_only = {k: message[k] for k in LIVE_ONLY if message.get(k) is not None}
            self.last_rep = {
                "type": "rep", "session": session, "count": self.count, "id": row,
                "number": number, **rep, **live_only,
            }  # fmt: skip
            self._publish(event_message(self.last_rep))
        elif kind == "status":
            if message.get("source") not in (None, self.spec.model_dump()):
                return  # the old source's last words
            self._switching = False  # the worker has the new source: its frames follow
            _log_change(self.last_status, message)
            self.last_status = {k: v for k, v in message.items() if k != "source"}
            self._publish(event_message({**self.status(), "type": "status"}))


def _log_change(before: dict[str, Any], after: dict[str, Any]) -> None:
    """Log the worker's state when it changes (``running``, ``starting`` and what it is
    doing, ``stalled``, ``error`` and why): the story of a restart or a slow start, which
    the status every second overwrites."""
    state, doing = after.get("state"), after.get("doing")
    if (state, doing) != (before.get("state"), before.get("doing")):
        why = doing or after.get("error")
        log.info("worker %s%s", state, f": {why}" if why else "")
