"""``kinefit eval sim``: every session of a plan through the pipeline, then the tables.

Two stages, each spread over worker processes whose BLAS runs on one thread
(:func:`one_thread`), so each takes one core: the sessions (simulate,
lift, fuse — the paper's way, Kinefit's live fuser and Kinefit's whole-recording
path — features), then per source the coach (enrol the template people,
score the test people's reps, stream their sessions) and the paper's recogniser for the
ablation. The result is one JSON-able dict (:func:`pipeline.evaluation.tables.build`).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from threadpoolctl import threadpool_limits

from pipeline.evaluation.ablation import paper_recogniser
from pipeline.evaluation.design import Plan, jobs
from pipeline.evaluation.recognition import SourceSession, score_source
from pipeline.evaluation.sessions import BATCH, LM_ONLY, SOURCES, SessionResult, measure_session
from pipeline.evaluation.tables import build

ABLATION_VARIANTS = {  # row → (skeleton source, comparison)
    "lm_dtw": ("paper", "dtw"),
    "lm_only": (LM_ONLY, "dtw"),
    "dtw_only": ("kinect", "dtw"),
    "lm_euclidean": ("paper", "euclidean"),
    "kinefit": ("kinefit", "dtw"),
    "kinefit_batch": (BATCH, "dtw"),
}


def one_thread() -> None:
    """A worker process's BLAS (NumPy's OpenBLAS) on one thread. Left to itself each
    worker's BLAS starts a thread per core, and two workers on two cores then contend in
    every matrix product: the raw lift's recognition p95 over the full plan's 612 reps was
    0.060 s with two such workers at once against 0.031 s with one thread each (median
    0.027 / 0.024 s; one worker alone 0.031-0.040 s either way)."""
    threadpool_limits(1)


def _slim(results: list[SessionResult], source: str) -> list[tuple[int, SourceSession]]:
    return [
        (i, SourceSession(r.job, r.reps, r.features[source], r.places.get(source)))
        for i, r in enumerate(results)
        if source in r.features
    ]


def _score(task: tuple) -> tuple:
    source, templates, tests, stream = task
    with warnings.catch_warnings():  # all-NaN channels of unseen joints are expected
        warnings.simplefilter("ignore", RuntimeWarning)
        return score_source(source, templates, tests, stream=stream)


def _ablate(task: tuple) -> tuple[str, dict]:
    name, templates, tests, measure = task
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return name, paper_recogniser(templates, tests, measure)


def run_plan(
    plan: Plan, *, workers: int = 2, progress: Callable[[str], None] | None = None
) -> dict:
    """Run ``plan`` and return the tables (see :mod:`pipeline.evaluation.tables`)."""
    say = progress or (lambda _: None)
    load_before = os.getloadavg()[0]
    all_jobs = jobs(plan)
    say(f"{len(all_jobs)} sessions")
    with ProcessPoolExecutor(max_workers=workers, initializer=one_thread) as pool:
        results = list(pool.map(measure_session, all_jobs))
        say("sessions done; scoring")
        score_tasks = []
        for source in SOURCES:
            sessions = _slim(results, source)
            templates = [s for _, s in sessions if s.job.role == "template"]
            tests = [(i, s) for i, s in sessions if s.job.role != "template"]
            for half in (tests[0::2], tests[1::2]):
                score_tasks.append((source, templates, half, source in plan.live_sources))
        ablation_tasks = []
        for name, (source, measure) in ABLATION_VARIANTS.items():
            sessions = [s for _, s in _slim(results, source) if s.job.ablation]
            templates = [s for s in sessions if s.job.role == "template"]
            tests = [s for s in sessions if s.job.role != "template"]
            ablation_tasks.append((name, templates, tests, measure))
        scored = pool.map(_score, score_tasks)
        ablated = pool.map(_ablate, ablation_tasks)
        reps, live = [], []
        for rep_records, live_records in scored:
            reps.extend(rep_records)
            live.extend(live_records)
        ablation = dict(ablated)
    out = build(plan, results, reps, live, ablation)
    out["machine"] = {
        "cores": os.cpu_count(),
        "workers": workers,
        "load_before": load_before,
        "load_after": os.getloadavg()[0],
    }
    return out
