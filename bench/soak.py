"""Soak: the real server under load, faults and bad input for a while; does anything get lost?

Starts ``kinefit serve`` on the simulator (free loopback ports, a fresh data folder, a token
set, the viser avatar on) and, for ``--duration`` seconds, keeps up at once:

- ``--clients`` websocket clients on ``/ws/live``, ``--slow`` of them deliberately slow
  (they read 5 messages a second of the ~30 frames a second sent, so the hub must drop
  their frames, and must not drop their rep events); every client acknowledges the frames it
  has handled, as the dashboard does (``--no-ack``: none does, as an old client);
- REST polling of ``/api/status`` and the current session (5 times a second), timed;
- one malformed request a second (:data:`BAD_INPUTS`, in turn), each of which must be a 4xx;
- faults, unless ``--no-faults``: the worker process killed with SIGKILL at 30 % of the run
  (the server must restart it) and the source made to vanish for 2 s at 60 % (the worker
  must report it and reopen it).

Reps: every rep the server stored during the run (``GET /api/sessions/{id}``, numbered 1…n
per session) is compared with what each client received: ``lost`` counts stored reps a
client never got although it went on to receive frames captured more than a second after
the rep was stored (a client that does not acknowledge and reads slowly is far behind: what
is still in the socket buffers when it closes is late, not lost; ``slow_client_lag_s`` says
how late), ``duplicated`` reps a
client got twice, ``gaps`` missing numbers in the store. Goal: all zero. Latency is the
frame's capture time (the worker's wall clock) to its arrival at a fast client.

fps is frames received per second of the whole run, outages included (with faults on, the
worker restart and the vanished source take a few seconds of it).

Prints one JSON object as its last line. ``--quick``: 10 s.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx2 as httpx
import numpy as np
import websockets

TOKEN = "soak-benchmark-token-0123456789"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
SLOW_READ_S = 0.2
BAD_INPUTS = (  # (path, body): each must be refused with a 4xx
    ("/api/score", b""),
    ("/api/score", b"[" * 50_000),
    ("/api/score", b'{"fps": NaN, "frames": [[[0, 0, 1]]]}'),
    ("/api/score", b"\x89PNG\r\n\x1a\n" + bytes(64)),
    ("/api/score", b'{"fps": 30, "frames": [[[1e9, 0, 1]]]}'),
    ("/api/templates", b'{"exercise": "../etc", "sequence": {}}'),
    ("/api/templates", b'{"exercise": "x", "recording": {"recording_id": -1}}'),
    ("/api/source", b'{"kind": "replay", "path": "/no/such/file"}'),
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Client:
    """One websocket client; what it received."""

    def __init__(self, slow: bool, ack: bool) -> None:
        self.slow, self.ack = slow, ack
        self.frames = 0
        self.latencies: list[float] = []
        self.reps: list[tuple[int, int]] = []  # (session, rep id) per rep event
        self.started = self.ended = 0.0
        self.newest = 0.0  # capture time of the newest frame received

    async def run(self, url: str, until: float) -> None:
        async with websockets.connect(url, max_queue=4 if self.slow else 64) as ws:
            self.started = time.time()
            while (left := until - time.monotonic()) > 0:
                try:
                    text = await asyncio.wait_for(ws.recv(), timeout=left)
                except TimeoutError:
                    break
                message = json.loads(text)
                if message["type"] == "frame":
                    self.frames += 1
                    self.newest = max(self.newest, message["t"])
                    if not self.slow:
                        self.latencies.append(time.time() - message["t"])
                    if self.ack:
                        await ws.send(json.dumps({"ack": self.frames}))
                elif message["type"] == "rep" and "id" in message:
                    self.reps.append((message["session"], message["id"]))
                if self.slow:
                    await asyncio.sleep(SLOW_READ_S)
            self.ended = time.time()


async def _poll(http: httpx.AsyncClient, until: float, out: dict) -> None:
    while time.monotonic() < until:
        start = time.perf_counter()
        status = (await http.get("/api/status")).json()
        if status.get("session"):
            await http.get(f"/api/sessions/{status['session']}")
        out["rest_ms"].append(1000 * (time.perf_counter() - start))
        out["states"].add(status.get("state"))
        await asyncio.sleep(0.2)


async def _bad_inputs(http: httpx.AsyncClient, until: float, out: dict) -> None:
    i = 0
    while time.monotonic() < until:
        path, body = BAD_INPUTS[i % len(BAD_INPUTS)]
        headers = {**AUTH, "Content-Type": "application/json"}
        response = await http.post(path, content=body, headers=headers)
        out["bad_inputs"] += 1
        out["bad_input_5xx"] += response.status_code >= 500
        out["bad_input_not_4xx"] += not 400 <= response.status_code < 500
        i += 1
        await asyncio.sleep(1.0)


async def _faults(http: httpx.AsyncClient, start: float, seconds: float, out: dict) -> None:
    await asyncio.sleep(0.3 * seconds)
    pid = (await http.get("/api/status")).json()["worker_pid"]
    os.kill(pid, signal.SIGKILL)
    out["faults"].append("worker SIGKILL")
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # the server restarts it; wait until it runs again
        await asyncio.sleep(0.5)
        health = (await http.get("/api/health")).json()
        if health["restarts"] >= 1 and health["state"] == "running":
            out["recovered"].append("worker SIGKILL")
            break
    await asyncio.sleep(max(0.0, start + 0.6 * seconds - time.monotonic()))
    vanish = {"kind": "sim", "fault": {"kind": "vanish", "after": 30, "seconds": 2.0}}
    (await http.post("/api/source", json=vanish, headers=AUTH)).raise_for_status()
    out["faults"].append("source vanished 2 s")
    states, deadline = [], time.monotonic() + 30
    while time.monotonic() < deadline:
        await asyncio.sleep(0.25)
        states.append((await http.get("/api/health")).json()["state"])
        if "error" in states and states[-1] == "running":
            out["recovered"].append("source vanished 2 s")
            break


async def _soak(base: str, args: argparse.Namespace) -> dict:
    start = time.monotonic()
    until = start + args.duration
    clients = [Client(slow=i < args.slow, ack=not args.no_ack) for i in range(args.clients)]
    out: dict = {"rest_ms": [], "states": set(), "bad_inputs": 0, "bad_input_5xx": 0,
                 "bad_input_not_4xx": 0, "faults": [], "recovered": []}  # fmt: skip
    async with httpx.AsyncClient(base_url=base, timeout=10) as http:
        tasks = [c.run(base.replace("http", "ws") + "/ws/live", until) for c in clients]
        tasks += [_poll(http, until, out), _bad_inputs(http, until, out)]
        if args.faults:
            tasks.append(_faults(http, start, args.duration, out))
        await asyncio.gather(*tasks)
        stored: dict[int, list[dict]] = {}
        for session in (await http.get("/api/sessions", params={"limit": 1000})).json():
            reps = (await http.get(f"/api/sessions/{session['id']}")).json()["reps"]
            stored[session["id"]] = reps
    return _report(args, clients, out, stored)


def _report(args, clients: list[Client], out: dict, stored: dict[int, list[dict]]) -> dict:
    gaps = sum(
        len(set(range(1, len(reps) + 1)) - {r["number"] for r in reps}) for reps in stored.values()
    )
    lost = {True: 0, False: 0}  # by slow
    duplicated = expected = 0
    for client in clients:
        got = set(client.reps)
        duplicated += len(client.reps) - len(got)
        for session, reps in stored.items():
            for rep in reps:
                if client.started <= rep["at"] <= client.newest - 1.0:
                    expected += 1
                    lost[client.slow] += (session, rep["id"]) not in got
    fast = [c for c in clients if not c.slow]
    slow = [c for c in clients if c.slow]
    ms = 1000 * np.array([v for c in fast for v in c.latencies] or [np.nan])
    fps = [c.frames / max(c.ended - c.started, 1e-9) for c in clients]
    fps_fast = [f for f, c in zip(fps, clients, strict=True) if not c.slow]
    fps_slow = [f for f, c in zip(fps, clients, strict=True) if c.slow] or [0.0]
    return {
        "bench": "soak",
        "quick": args.quick,
        "duration_s": args.duration,
        "clients": args.clients,
        "slow_clients": args.slow,
        "fps_fast_client_min": round(min(fps_fast), 2),
        "fps_fast_client_mean": round(float(np.mean(fps_fast)), 2),
        "fps_slow_client_mean": round(float(np.mean(fps_slow)), 2),
        "latency_ms_p50": round(float(np.nanpercentile(ms, 50)), 2),
        "latency_ms_p95": round(float(np.nanpercentile(ms, 95)), 2),
        "rest_polls": len(out["rest_ms"]),
        "rest_ms_p95": round(float(np.percentile(out["rest_ms"] or [np.nan], 95)), 2),
        "reps_stored": sum(len(r) for r in stored.values()),
        "rep_deliveries_expected": expected,
        "reps_lost": lost[False] + lost[True],
        "reps_lost_slow_clients": lost[True],
        "slow_client_lag_s": round(max((c.ended - c.newest for c in slow), default=0.0), 1),
        "reps_duplicated": duplicated,
        "rep_number_gaps": gaps,
        "bad_inputs_tried": out["bad_inputs"],
        "bad_inputs_5xx": out["bad_input_5xx"],
        "bad_inputs_not_4xx": out["bad_input_not_4xx"],
        "faults_injected": out["faults"],
        "faults_recovered": out["recovered"],
        "states_seen": sorted(s for s in out["states"] if s),
        "goal_zero_lost_met": sum(lost.values()) == 0 and duplicated == 0 and gaps == 0,
        "goal_faults_survived_met": out["faults"] == out["recovered"],
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=60.0, help="seconds of load")
    parser.add_argument("--quick", action="store_true", help="10 s instead of --duration")
    parser.add_argument("--clients", type=int, default=10)
    parser.add_argument("--slow", type=int, default=2, help="how many clients read slowly")
    parser.add_argument("--no-faults", dest="faults", action="store_false")
    parser.add_argument("--no-ack", action="store_true", help="clients do not acknowledge frames")
    args = parser.parse_args()
    if args.quick:
        args.duration = 10.0
    port = _free_port()
    scratch = tempfile.TemporaryDirectory(prefix="kinefit-soak-")
    data = Path(scratch.name)
    server = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", str(port), "--viser-port",
         str(_free_port()), "--data", str(data)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "KINEFIT_TOKEN": TOKEN},
    )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/api/health", timeout=1).json().get("state") == "running":
                    break
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.3)
        else:
            raise SystemExit("soak: the server did not start within 90 s")
        result = asyncio.run(_soak(base, args))
        result["server_alive_after"] = server.poll() is None
    finally:
        server.terminate()
        server.wait(timeout=15)
        scratch.cleanup()
    print(json.dumps(result))


if __name__ == "__main__":
    main()
