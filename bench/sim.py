"""Simulator throughput: frames per second generated with and without depth images.

Goal (simulator issue): with depth ≥ 60 fps on one core. Measures, on a fixed set of
sessions (seeded): the per-frame cost of motion + Kinect + 2D models (whole sessions are
generated at once), the depth render per frame (median), and the end-to-end stream rate.
As a same-process reference for noisy machines it also times one fixed numpy workload
(a 424×512 float32 normal draw plus a square root, the size of one depth frame), and
reports the depth render as a multiple of it.

    python bench/sim.py [--quick]

Prints one JSON object as its last line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import statistics
import time

import numpy as np

from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession, stream


def reference_ms(rng: np.random.Generator, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        np.sqrt(np.abs(rng.standard_normal((424, 512), dtype=np.float32)))
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1000


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    reps = 2 if args.quick else 6
    specs = [
        SessionSpec(exercise=ex, reps=reps, seed=seed, distance=d, yaw=y)
        for seed, (ex, d, y) in enumerate(
            [("deep_squat", 2.5, 0), ("shoulder_press", 1.5, 30), ("deadlift", 4.0, 60)]
        )
    ]
    rng = np.random.default_rng(0)
    ref = reference_ms(rng, 50)

    build_s, n_frames, render_ms = 0.0, 0, []
    for spec in specs:
        t = time.perf_counter()
        session = SimulatedSession(spec)
        build_s += time.perf_counter() - t
        n_frames += session.n_frames
        for i in range(0, session.n_frames, 1 if not args.quick else 4):
            t = time.perf_counter()
            session.depth(i)
            render_ms.append((time.perf_counter() - t) * 1000)

    def stream_fps(with_depth: bool) -> float:
        t, count = time.perf_counter(), 0
        for _ in stream(specs[0], with_depth=with_depth):
            count += 1
        return count / (time.perf_counter() - t)

    result = {
        "bench": "sim",
        "frames": n_frames,
        "models_ms_per_frame": round(build_s / n_frames * 1000, 3),
        "depth_ms_median": round(statistics.median(render_ms), 3),
        "depth_ms_p95": round(float(np.percentile(render_ms, 95)), 3),
        "fps_without_depth": round(stream_fps(False), 1),
        "fps_with_depth": round(stream_fps(True), 1),
        "reference_ms": round(ref, 3),
        "depth_over_reference": round(statistics.median(render_ms) / ref, 2),
        "goal_fps_with_depth": 60,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
