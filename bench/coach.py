"""Coach cost: per-frame segmentation, the live coach end to end, and per-rep scoring.

Goals (coach issue): ≤ 1 ms per frame with 10 exercises × 5 templates enrolled; a rep's
result ready ≤ 50 ms after the rep is segmented. Templates: 5 correct UI-PRMD reps of each
of the 10 movements (subjects 1-4); reps scored: subject 5's (correct and incorrect), so
the rep is never one of the templates. Without ../shared/data the simulator provides 8
exercises instead. As the same-process reference it times the paper's per-channel DTW
(``paper_dtw``) of one rep against the same 50 templates. ``live_ms_per_frame`` is the
whole live path (``LiveCoach``: template segmenter with 20 detectors, recognition while it
looks for the exercise, scoring at every rep's end; frames placed on the coach's 30 Hz grid
by their times, as the worker pushes them) over the scored reps joined end to end.

    python bench/coach.py [--quick]

Prints one JSON object as its last line.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import glob
import json
import statistics
import time
from pathlib import Path

import numpy as np

from pipeline.coach.coach import Coach
from pipeline.coach.dtw import paper_dtw
from pipeline.coach.features import compute_features
from pipeline.coach.live import LiveCoach
from pipeline.coach.recognition import Recognition
from pipeline.coach.segmentation import TemplateSegmenter
from pipeline.coach.templates import Template
from pipeline.io import read_sequence
from pipeline.io.uiprmd import MOVEMENTS
from pipeline.sim.exercises import EXERCISES
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ui-prmd"


def _features(seq) -> np.ndarray:
    k15 = seq.to_kinefit15()
    return compute_features(k15.positions, k15.confidence).values


def load(per_exercise: int) -> tuple[list[tuple[Template, np.ndarray]], list[np.ndarray], str]:
    items, tests = [], []
    if DATA.is_dir():
        for m, name in MOVEMENTS.items():
            files = sorted(glob.glob(str(DATA / "correct" / "Positions" / f"m{m:02d}_s0[1-4]_*")))
            for k, path in enumerate(files[:: max(1, len(files) // per_exercise)][:per_exercise]):
                seq = read_sequence(path)
                t = Template(f"{name}-{k}", name, True, None, seq.n_frames, 30.0, path, f"s{k}")
                items.append((t, _features(seq)))
            for label in ("correct", "incorrect"):
                tests += [
                    _features(read_sequence(p))
                    for p in sorted(glob.glob(str(DATA / label / "Positions" / f"m{m:02d}_s05_*")))[
                        :2
                    ]
                ]
        return items, tests, "ui-prmd"
    for name in EXERCISES:
        for seed in range(per_exercise):
            session = SimulatedSession(SessionSpec(exercise=name, reps=1, seed=seed))
            a, b = session.motion.reps[0]
            values = compute_features(session.truth[a : b + 1]).values
            items.append(
                (
                    Template(f"{name}-{seed}", name, True, None, len(values), 30.0, "", f"s{seed}"),
                    values,
                )
            )
        session = SimulatedSession(SessionSpec(exercise=name, reps=1, seed=99))
        a, b = session.motion.reps[0]
        tests.append(compute_features(session.truth[a : b + 1]).values)
    return items, tests, "simulator"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    items, tests, source = load(5)
    if args.quick:
        tests = tests[::4]
    t = time.perf_counter()
    coach = Coach.from_features(items)
    build_s = time.perf_counter() - t

    stream = np.concatenate(tests)
    segmenter = TemplateSegmenter(coach.motion_axes(), lambda a, b, strict: Recognition(None))
    t = time.perf_counter()
    for row in stream:
        segmenter.push(row)
    segment_ms = (time.perf_counter() - t) / len(stream) * 1000
    live = LiveCoach(coach)
    t = time.perf_counter()
    for i, row in enumerate(stream):
        live.push_features_at(i / 30, row)  # as the worker pushes: by time, onto the grid
    live_ms = (time.perf_counter() - t) / len(stream) * 1000

    score_ms, paper_ms = [], []
    for values in tests:
        t = time.perf_counter()
        coach.score_features_array(values)
        score_ms.append((time.perf_counter() - t) * 1000)
        t = time.perf_counter()
        for _, template in items:
            paper_dtw(values, template, np.ones(values.shape[1]))
        paper_ms.append((time.perf_counter() - t) * 1000)
    frames_per_rep = statistics.median(len(v) for v in tests)
    per_frame = segment_ms + statistics.median(score_ms) / frames_per_rep
    print(
        json.dumps(
            {
                "bench": "coach",
                "templates": len(items),
                "exercises": len({t.exercise for t, _ in items}),
                "source": source,
                "reps_scored": len(tests),
                "model_build_s": round(build_s, 3),
                "segmenter_ms_per_frame": round(segment_ms, 4),
                "score_rep_ms_median": round(statistics.median(score_ms), 2),
                "score_rep_ms_max": round(max(score_ms), 2),
                "coach_ms_per_frame": round(per_frame, 4),
                "live_ms_per_frame": round(live_ms, 4),
                "live_reps": len(live.results),
                "paper_dtw_all_templates_ms_median": round(statistics.median(paper_ms), 2),
                "goal_ms_per_frame": 1.0,
                "goal_rep_result_ms": 50,
            }
        )
    )


if __name__ == "__main__":
    main()
