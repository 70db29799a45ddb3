"""DTW cost of the coach: per call, per rep against 50 templates, and the own kernel vs C.

Goal (coach issue): a rep's result ≤ 50 ms after it is segmented, with 10 exercises × 5
templates enrolled, on one core. Measures, on one fixed set of seeded random pairs (30–180
frames, 30 channels, smooth rep-like curves):

- the median time per call of ``paper_dtw`` and ``aligned_dtw``, beside dtaidistance's own C
  routines on the same pairs as the same-process reference (``dtw.distance_fast`` once per
  channel with |x − y|, no path; ``dtw_ndim.distance_fast`` on the weighted channels);
- the own compiled kernels against dtaidistance's C on the same NaN-free pairs: the paper's
  30 channels in one pass (``_dp``, which ``paper_dtw`` uses for a channel with NaN) against
  ``warping_path`` per channel (what it uses otherwise), and one joint path (the cost matrix
  terms by matrix products and ``_path_kernel``, what ``aligned_dtw`` uses for every pair) against
  ``warping_path_ndim`` (what it used until session 33); and both public functions on the
  same pairs with a few missing values;
- scoring one rep against 50 templates (10 synthetic exercises that share a common movement,
  × 5 time-warped, noisy templates each): ``nearest`` (screen + ≤ 8 alignments with early
  abandoning) plus the paper's value of the nearest, the same with a few missing values,
  ``nearest`` aligning all 50 (exact), plain ``aligned_dtw`` and ``paper_dtw`` over all 50,
  and how often the screen makes ``nearest`` miss the exhaustive nearest template
  (``screen_miss_rate``).

    python bench/dtw.py [--quick]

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
from collections.abc import Callable

import numpy as np
from dtaidistance import dtw, dtw_cc, dtw_ndim

from pipeline.coach.dtw import (
    TemplateBank,
    _cost_terms,
    _dp,
    _path_kernel,
    aligned_dtw,
    nearest,
    paper_dtw,
)

CHANNELS = 30


def curve(rng: np.random.Generator, base: np.ndarray, frames: int, noise: float) -> np.ndarray:
    """One rep: ``base`` (3, C) Fourier coefficients, played through a random monotone time
    warp at ``frames`` frames, plus smooth noise of amplitude ``noise``."""
    s = np.linspace(0, 1, frames)
    t = s + rng.uniform(-0.12, 0.12) * np.sin(np.pi * s)  # non-uniform tempo, ends fixed
    harmonics = np.stack([np.sin(np.pi * (h + 1) * t) for h in range(3)], 1)
    wobble = np.stack([np.sin(np.pi * s + p) for p in rng.uniform(0, 2 * np.pi, CHANNELS)], 1)
    return harmonics @ base + noise * rng.normal(size=CHANNELS) * wobble


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1000


def per_pair_ms(fn: Callable[[np.ndarray, np.ndarray], object], pairs: list) -> float:
    return statistics.median(median_ms(lambda a=a, b=b: fn(a, b), 3) for a, b in pairs)


def with_gaps(rng: np.random.Generator, x: np.ndarray) -> np.ndarray:
    x = x.copy()
    x[rng.integers(0, len(x), 3), rng.integers(0, CHANNELS, 3)] = np.nan
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    n_pairs, n_reps = (8, 10) if args.quick else (30, 40)
    rng = np.random.default_rng(0)
    w = rng.uniform(0.5, 1.5, CHANNELS)
    wn = w / w.sum()

    pairs = [
        tuple(
            curve(rng, rng.normal(size=(3, CHANNELS)), int(rng.integers(30, 181)), 0.1)
            for _ in range(2)
        )
        for _ in range(n_pairs)
    ]
    gappy = [(with_gaps(rng, a), with_gaps(rng, b)) for a, b in pairs]
    split = [(a.T.copy(), b.T.copy()) for a, b in pairs]
    scaled = [(a * np.sqrt(wn), b * np.sqrt(wn)) for a, b in pairs]

    def dtai_1d(i: int) -> None:
        for x, y in zip(*split[i], strict=True):
            dtw.distance_fast(x, y, use_pruning=False, inner_dist="euclidean")

    def dtai_paths(i: int) -> None:
        for x, y in zip(*split[i], strict=True):
            dtw_cc.warping_path(x, y, include_distance=True, inner_dist=1)

    def own_paper(i: int) -> None:
        a, b = pairs[i]
        _dp(np.abs(a[:, None, :] - b[None, :, :]), None, np.inf)

    def own_aligned(i: int) -> None:
        a, b = pairs[i]
        _path_kernel(*_cost_terms(a, b, wn, complete=True), -len(b), len(a), np.inf)

    idx = [(i, None) for i in range(n_pairs)]
    result: dict[str, object] = {
        "bench": "dtw",
        "pairs": n_pairs,
        "channels": CHANNELS,
        "frames": [min(len(x) for p in pairs for x in p), max(len(x) for p in pairs for x in p)],
        "paper_dtw_ms": per_pair_ms(lambda a, b: paper_dtw(a, b, w), pairs),
        "dtai_distance_1d_x30_ms": per_pair_ms(lambda i, _: dtai_1d(i), idx),
        "aligned_dtw_ms": per_pair_ms(lambda a, b: aligned_dtw(a, b, w), pairs),
        "dtai_ndim_distance_ms": per_pair_ms(dtw_ndim.distance_fast, scaled),
        "own_kernel_paper_ms": per_pair_ms(lambda i, _: own_paper(i), idx),
        "dtai_warping_path_1d_x30_ms": per_pair_ms(lambda i, _: dtai_paths(i), idx),
        "own_kernel_aligned_ms": per_pair_ms(lambda i, _: own_aligned(i), idx),
        "dtai_warping_path_ndim_ms": per_pair_ms(
            lambda a, b: dtw_cc.warping_path_ndim(a, b, ndim=CHANNELS, include_distance=True),
            scaled,
        ),
        "paper_dtw_nan_ms": per_pair_ms(lambda a, b: paper_dtw(a, b, w), gappy),
        "aligned_dtw_nan_ms": per_pair_ms(lambda a, b: aligned_dtw(a, b, w), gappy),
    }

    common = rng.normal(size=(3, CHANNELS))
    bases = [common + 0.3 * rng.normal(size=(3, CHANNELS)) for _ in range(10)]
    templates = [
        curve(rng, base, int(rng.integers(28, 181)), 0.3) for base in bases for _ in range(5)
    ]
    reps = [
        curve(rng, bases[int(rng.integers(10))], int(rng.integers(28, 181)), 0.3)
        for _ in range(n_reps)
    ]

    bank = TemplateBank(templates)  # as the coach holds its templates

    def score(rep: np.ndarray) -> None:
        best = nearest(rep, bank, w)[0]
        paper_dtw(rep, templates[best.index], w)

    misses = 0
    for rep in reps:
        exhaustive = min(range(50), key=lambda i, rep=rep: aligned_dtw(rep, templates[i], w).value)
        misses += nearest(rep, templates, w)[0].index != exhaustive
    score_ms = [median_ms(lambda rep=rep: score(rep), 3) for rep in reps]
    gappy_reps = [with_gaps(rng, rep) for rep in reps]
    score_nan_ms = [median_ms(lambda rep=rep: score(rep), 3) for rep in gappy_reps]
    result |= {
        "score_rep_50_ms": statistics.median(score_ms),
        "score_rep_50_ms_max": max(score_ms),
        "score_rep_50_nan_ms": statistics.median(score_nan_ms),
        "score_rep_50_nan_ms_max": max(score_nan_ms),
        "nearest_all_50_ms": statistics.median(
            median_ms(lambda rep=rep: nearest(rep, bank, w, keep=50), 1) for rep in reps
        ),
        "aligned_dtw_all_50_ms": statistics.median(
            median_ms(lambda rep=rep: [aligned_dtw(rep, t, w) for t in templates], 1)
            for rep in reps[:5]
        ),
        "paper_dtw_all_50_ms": statistics.median(
            median_ms(lambda rep=rep: [paper_dtw(rep, t, w) for t in templates], 1)
            for rep in reps[:5]
        ),
        "screen_miss_rate": misses / n_reps,
        "goal_score_rep_ms": 50,
    }
    print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in result.items()}))


if __name__ == "__main__":
    main()
