"""What survives what, on the real server (``kinefit serve``, a token set, loopback only):
a source that vanishes and comes back, ``kill -9`` of the worker (restarted by the server),
a worker that hangs (SIGSTOP: alive but silent, so killed and restarted), ``kill -9`` of the
server itself (restarted here on the same data): every rep the API
reported is still in ``GET /api/sessions/{id}`` afterwards, and no worker is left behind."""

from __future__ import annotations

import os
import signal

import httpx2 as httpx
import pytest

from tests.conftest import library_of
from tests.e2e.conftest import Server

TOKEN = "resilience-test-token-0123"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _zombie(pid: int) -> bool:
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().split(")")[-1].split()[0] == "Z"


def _reported(server: Server) -> dict[int, set[int]]:
    """Rep ids per session that the API has reported so far (status and session details)."""
    status = server.get("/api/status")
    seen: dict[int, set[int]] = {}
    for session in server.get("/api/sessions"):
        seen[session["id"]] = {
            r["id"] for r in server.get(f"/api/sessions/{session['id']}")["reps"]
        }
    if status.get("last_rep"):
        rep = status["last_rep"]
        seen.setdefault(rep["session"], set()).add(rep["id"])
    return seen


@pytest.fixture(scope="module")
def server(tmp_path_factory, default_templates):
    # 8 s of silence is a hang here (the server's default is 20 s). With 3 s, on a loaded
    # machine (a full suite beside other tests), the third worker went 3 s without a word
    # while its source opened and was killed as hung, and the next was still waiting for
    # its first frame when the test's 60 s ran out (session 43; a clean-clone run had
    # failed at the wait before, leaving no trace).
    data = tmp_path_factory.mktemp("resilience")
    # the simulator's exercise only: each of the four workers started here fitted all 132
    # default templates (~5 s each, 15 s and more on a loaded machine) for nothing these
    # tests look at (the whole library's fit: test_first_start.py; a worker reading many
    # templates still heard: tests/app/test_worker.py)
    library_of(default_templates, data / "templates", {"deep_squat"})
    server = Server(data, token=TOKEN, silent_s=8)
    server.start()
    yield server
    server.stop()


def test_a_vanished_source_is_reported_and_comes_back(server):
    spec = {"kind": "sim", "fault": {"kind": "vanish", "after": 10, "seconds": 2.0}}
    assert httpx.post(f"{server.url}/api/source", json=spec).status_code == 401  # token needed
    assert httpx.post(f"{server.url}/api/source", json=spec, headers=AUTH).status_code == 200
    down = server.until(
        lambda: (h := server.get("/api/health"))["state"] == "error" and h, 30, "error"
    )
    # the first poll may see the read that died ("vanished (unplugged)") or, on a loaded
    # machine, already a reopening refused ("unplugged (1.4 s more)")
    assert down["status"] == "degraded"
    assert "injected fault" in down["error"] and "unplugged" in down["error"]
    server.until(lambda: server.get("/api/health")["state"] == "running", 30, "the source back")


def test_kill_9_of_worker_and_server_loses_no_reported_rep(server):
    # the plain simulator, not the test above's vanishing one: every worker started again
    # reopened that source, whose fault fires once per process (a clean clone's third
    # worker was still "waiting for the source's first frame" after the 60 s)
    plain = {"kind": "sim"}
    assert httpx.post(f"{server.url}/api/source", json=plain, headers=AUTH).status_code == 200
    server.until(
        lambda: server.get("/api/status")["count"] >= 1, 90, "a first rep"
    )  # the sim goes on
    status = server.get("/api/status")
    before = _reported(server)
    # counted from here: on a loaded machine a worker may already have been silent for the
    # 8 s this server allows and been restarted as hung once
    restarts = server.get("/api/health")["restarts"]
    os.kill(status["worker_pid"], signal.SIGKILL)
    server.until(
        lambda: server.get("/api/health")["restarts"] > restarts, 30, "the worker restarted"
    )
    server.until(
        lambda: (
            (s := server.get("/api/status"))["session"] != status["session"]
            and s["state"] == "running"
        ),
        60,
        "the new worker running, in a new session",
    )
    hung = server.get("/api/status")["worker_pid"]
    restarts = server.get("/api/health")["restarts"]
    os.kill(hung, signal.SIGSTOP)  # alive, silent: the server must take it for hung
    server.until(
        lambda: server.get("/api/health")["restarts"] > restarts, 30, "the hung worker replaced"
    )
    # killed; a loaded machine may take longer than the server's 5 s join to tear it down
    server.until(lambda: not _alive(hung) or _zombie(hung), 30, "the hung worker gone")
    server.until(
        lambda: server.get("/api/status")["state"] == "running", 60, "the third worker running"
    )
    worker = server.get("/api/status")["worker_pid"]
    reported = _reported(server)
    os.kill(server.process.pid, signal.SIGKILL)  # mid-session: the session is never ended
    server.process.wait(timeout=10)
    server.until(lambda: not _alive(worker), 15, "the orphaned worker to exit")
    server.start()
    after = _reported(server)
    for session, reps in (before | reported).items():
        assert reps <= after.get(session, set()), f"session {session} lost reps"
    assert sum(map(len, reported.values())) >= 1
    ended = {s: server.get(f"/api/sessions/{s}")["ended_at"] for s in reported}
    assert None not in ended.values()  # the killed sessions were closed
