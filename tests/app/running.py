"""A worker loop on a thread with plain queues, collecting what it sends (for the worker and
fault tests; the real server runs it in a spawned process: tests/e2e)."""

import contextlib
import queue
import threading
import time

from app.sources import SourceSpec
from app.worker import Worker


class Running:
    """A worker on its own thread; collects what it sends."""

    def __init__(self, templates: str, spec: SourceSpec) -> None:
        self.out, self.commands = queue.Queue(maxsize=64), queue.Queue()
        self.worker = Worker(templates, self.out, self.commands)
        self.thread = threading.Thread(target=self.worker.run, args=(spec,), daemon=True)
        self.messages: list[dict] = []
        self.thread.start()

    def until(self, check, timeout: float = 60.0) -> list[dict]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                self.messages.append(self.out.get(timeout=0.5))
            except queue.Empty:
                continue
            if check(self.messages):
                return self.messages
        raise AssertionError(f"timed out; last messages: {self.messages[-3:]}")

    def stop(self) -> None:
        self.commands.put({"cmd": "stop"})
        while self.thread.is_alive():  # keep draining so the worker never waits on a full queue
            with contextlib.suppress(queue.Empty):
                self.out.get(timeout=0.1)
        self.thread.join(timeout=5)


def collected(templates: str, spec: SourceSpec, check, timeout: float = 60.0) -> list[dict]:
    """What a worker on ``spec`` sent until ``check`` passed; the worker is stopped after."""
    run = Running(templates, spec)
    try:
        return run.until(check, timeout)
    finally:
        run.stop()


def kinds(messages: list[dict], kind: str) -> list[dict]:
    return [m for m in messages if m["type"] == kind]
