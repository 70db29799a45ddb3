"""Live stream figures: capture-to-browser latency, sustained fps, worker cost per frame.

Starts the real server (``kinefit serve`` on the simulator, free ports, a fresh data folder,
the viser avatar on) and connects 1, then 10 websocket clients on this machine. Latency is
the frame's capture timestamp (wall clock, taken by the worker as the frame is delivered)
to the moment a client has received and decoded it; fps is the frames each client received
per second of wall time; the worker's own cost per frame (fusion + coach + ghost) comes
from its status events. Goals (DESIGN.md): 30 fps sustained, p95 ≤ 50 ms with 10 clients.

Prints one JSON object as its last line. ``--quick`` measures 5 s per case instead of 20.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx2 as httpx
import numpy as np
import websockets


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _client(url: str, seconds: float, out: dict) -> None:
    latencies, frames, costs = [], 0, []
    async with websockets.connect(url, max_queue=64) as ws:
        start = time.monotonic()
        while (elapsed := time.monotonic() - start) < seconds:
            try:
                text = await asyncio.wait_for(ws.recv(), timeout=seconds - elapsed)
            except TimeoutError:
                break
            message = json.loads(text)
            if message["type"] == "frame":
                latencies.append(time.time() - message["t"])
                frames += 1
            elif message["type"] == "status" and message.get("cost_ms"):
                costs.append(message["cost_ms"])
        out.setdefault("latency", []).extend(latencies)
        out.setdefault("fps", []).append(frames / (time.monotonic() - start))
        out.setdefault("cost", []).extend(costs)


async def _case(url: str, clients: int, seconds: float) -> dict:
    out: dict = {}
    await asyncio.gather(*(_client(url, seconds, out) for _ in range(clients)))
    ms = 1000 * np.array(out["latency"])
    return {
        "clients": clients,
        "latency_ms_p50": round(float(np.percentile(ms, 50)), 2),
        "latency_ms_p95": round(float(np.percentile(ms, 95)), 2),
        "latency_ms_max": round(float(ms.max()), 2),
        "fps_per_client_min": round(float(min(out["fps"])), 2),
        "fps_per_client_mean": round(float(np.mean(out["fps"])), 2),
        "worker_ms_per_frame": round(float(np.median(out["cost"])), 2) if out["cost"] else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 s per case instead of 20")
    args = parser.parse_args()
    seconds = 5.0 if args.quick else 20.0
    port = _free_port()
    scratch = tempfile.TemporaryDirectory(prefix="kinefit-bench-")
    data = Path(scratch.name)
    server = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", "--port", str(port), "--viser-port",
         str(_free_port()), "--data", str(data)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        base = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{base}/api/status", timeout=1).json().get("state") == "running":
                    break
            except (httpx.HTTPError, ValueError):
                pass
            time.sleep(0.3)
        time.sleep(2.0)  # past the fuser's calibration and the coach's first model build
        url = f"ws://127.0.0.1:{port}/ws/live"
        cases = [asyncio.run(_case(url, n, seconds)) for n in (1, 10)]
        ten = cases[1]
        result = {
            "bench": "live",
            "quick": args.quick,
            "seconds_per_case": seconds,
            "source": "simulator (Kinect skeleton + 2D keypoints + depth, fused), viser on",
            "cases": cases,
            "goal_fps_30_met": ten["fps_per_client_min"] >= 29.0,
            "goal_p95_50ms_met": ten["latency_ms_p95"] <= 50.0,
        }
    finally:
        server.terminate()
        server.wait(timeout=10)
        scratch.cleanup()
    print(json.dumps(result))


if __name__ == "__main__":
    main()
