"""Fusion accuracy and speed on simulator sessions, and as a kinematic filter on UI-PRMD.

Simulator (ground truth known): for every exercise at distances 1.5-4.5 m and yaw 0-60°
over several seeds, MPJPE (mm) and the abnormal-frame rate (any joint > 100 mm from truth
or any bone > 20 % off its true length) of: the raw SDK skeleton, the raw lift, the paper's
fusion (root x/y alignment, fixed ω, all joints alike, bones fitted per frame) and
Kinefit's fusion (confidence weights + robust + calibrated bones + weighted alignment +
visibility + view rays of keypoints without depth), both as the live worker runs it
(``kinefit``: the causal streaming ``Fuser``) and as a recording can be fused
(``kinefit_batch``: :func:`pipeline.fusion_batch.fuse_batch`, the session's own body,
forward-backward fits, zero-phase smoothing and a guided refit), by distance and yaw,
whether issue #4's accuracy goals are met for each, and what makes their abnormal frames
(the share of frames each bone is > 20 % off and each joint > 100 mm off).
Speed, in the same run and on the same frames: our LM's time per frame (median, one
thread) against ``scipy.optimize.least_squares(method="lm")`` (MINPACK) started from the
same point on the same energy, with its default tolerances (1e-8) and with 1e-12 (about
our stopping rule), and how often our final energy is not higher.
UI-PRMD (real Kinect, subjects 1-5, correct reps; fusion as a kinematic filter on the one
source): bone-length std within a rep and frame-to-frame jitter (median |second difference|)
before/after, and the MPJPE of the filtered skeleton to the raw input, for the streaming
fuser and for the batch path (``fuse_sequence(batch=True)``, each rep as one recording).

    python bench/fusion.py [--quick] [--seed 1]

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
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from pipeline.evaluation.accuracy import ABNORMAL_BONE_RATIO, ABNORMAL_JOINT_MM, skeleton_errors
from pipeline.fusion import Fuser, FusionConfig, fuse_sequence
from pipeline.fusion_batch import fuse_batch
from pipeline.io import read_sequence
from pipeline.observation import Observation, kinect_observation, lift_observation
from pipeline.sim.exercises import PAPER_EXERCISES
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import BONE_NAMES, JOINTS, bone_lengths

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ui-prmd"
METHODS = ("kinect", "lift", "paper", "kinefit", "kinefit_batch")


def run_session(spec: SessionSpec) -> dict:
    session = SimulatedSession(spec)
    frames = [sim.frame for sim in session.frames()]
    obs = [(kinect_observation(f), lift_observation(f)) for f in frames]
    out = {
        "kinect": skeleton_errors(np.stack([o[0].positions for o in obs]), session.truth),
        "lift": skeleton_errors(np.stack([o[1].positions for o in obs]), session.truth),
    }
    for name, config in (("paper", FusionConfig.paper()), ("kinefit", FusionConfig())):
        fuser = Fuser(config)
        fused = [
            fuser.step_observations(list(o), f.timestamp, f.index)
            for o, f in zip(obs, frames, strict=True)
        ]
        positions = np.stack([r.positions for r in fused])
        out[name] = skeleton_errors(positions, session.truth)
        if name == "kinefit":
            out["causes"] = abnormal_causes(positions, session.truth)
    batch = fuse_batch(
        [[o for o in pair if o is not None] for pair in obs],
        np.array([f.timestamp for f in frames]),
        np.array([f.index for f in frames]),
    )
    positions = np.stack([r.positions for r in batch])
    out["kinefit_batch"] = skeleton_errors(positions, session.truth)
    out["causes_batch"] = abnormal_causes(positions, session.truth)
    out["spec"] = {
        "exercise": spec.exercise,
        "distance": spec.distance,
        "yaw": spec.yaw,
        "seed": spec.seed,
    }
    return out


def abnormal_causes(estimate: np.ndarray, truth: np.ndarray) -> dict[str, np.ndarray]:
    """Share of frames in which each bone is > 20 % off and each joint > 100 mm off: what
    makes the abnormal frames."""
    err = np.linalg.norm(estimate - truth, axis=-1) * 1000
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = np.abs(bone_lengths(estimate) / bone_lengths(truth) - 1)
    return {
        "bones": (rel > ABNORMAL_BONE_RATIO).mean(axis=0),
        "joints": (err > ABNORMAL_JOINT_MM).mean(axis=0),
    }


def speed(spec: SessionSpec, n_frames: int) -> dict:
    """Our LM against scipy's MINPACK LM on the energies of real fusion frames."""
    session = SimulatedSession(spec)
    frames = [sim.frame for sim in session.frames()]
    fuser = Fuser(FusionConfig())
    problems = []
    for f in frames:
        observations = [o for o in (kinect_observation(f), lift_observation(f)) if o is not None]
        fused = fuser.step_observations(observations, f.timestamp, f.index)
        if not fused.calibrating and fuser.last_problem is not None:
            problems.append(fuser.last_problem)
        if len(problems) >= n_frames:
            break
    times: dict[str, list[float]] = {"ours": [], "scipy": [], "scipy_tight": []}
    costs: dict[str, list[float]] = {"ours": [], "scipy": [], "scipy_tight": []}
    iterations = []
    for p, start in problems:
        t = time.perf_counter()
        result = p.solve(start, fuser.config.lm)
        times["ours"].append(time.perf_counter() - t)
        costs["ours"].append(result.cost)
        iterations.append(result.iterations)
        for name, tol in (("scipy", 1e-8), ("scipy_tight", 1e-12)):
            t = time.perf_counter()
            ref = least_squares(
                p.residuals, start, jac=p.jacobian, method="lm", ftol=tol, xtol=tol, gtol=tol
            )
            times[name].append(time.perf_counter() - t)
            costs[name].append(0.5 * float(ref.fun @ ref.fun))
    med = {k: statistics.median(v) * 1000 for k, v in times.items()}
    ours_cost = np.array(costs["ours"])
    return {
        "frames": len(problems),
        "lm_ms_median": med["ours"],
        "lm_iterations_median": statistics.median(iterations),
        "scipy_lm_ms_median": med["scipy"],
        "scipy_lm_tight_ms_median": med["scipy_tight"],
        "speedup_vs_scipy_default": med["scipy"] / med["ours"],
        "speedup_vs_scipy_tight": med["scipy_tight"] / med["ours"],
        "frames_energy_not_higher_than_scipy_default": float(
            np.mean(ours_cost <= np.array(costs["scipy"]) * (1 + 1e-12))
        ),
        "frames_energy_not_higher_than_scipy_tight": float(
            np.mean(ours_cost <= np.array(costs["scipy_tight"]) * (1 + 1e-12))
        ),
    }


def uiprmd(files: list[str]) -> dict:
    def stats(seq: np.ndarray) -> tuple[float, float]:
        spread = np.nanstd(bone_lengths(seq), axis=0).mean() * 1000
        jitter = np.nanmedian(np.linalg.norm(np.diff(seq, 2, axis=0), axis=-1)) * 1000
        return spread, jitter

    before, after, to_raw, batch_after, batch_to_raw = [], [], [], [], []
    for path in files:
        seq = read_sequence(path).to_kinefit15()
        config = FusionConfig(calibration_frames=min(30, seq.n_frames // 2))
        fuser = Fuser(config)
        fused = np.stack(
            [
                fuser.step_observations([Observation("kinect", p, c)], i / seq.fps, i).positions
                for i, (p, c) in enumerate(zip(seq.positions, seq.confidence, strict=True))
            ]
        )
        # the batch path (the whole rep at once) on the same frames as the streaming one
        batch = fuse_sequence(seq, config, batch=True).positions[config.calibration_frames :]
        held = fused[config.calibration_frames :]
        raw = seq.positions[config.calibration_frames :]
        before.append(stats(raw))
        after.append(stats(held))
        batch_after.append(stats(batch))
        to_raw.append(np.nanmean(np.linalg.norm(held - raw, axis=-1)) * 1000)
        batch_to_raw.append(np.nanmean(np.linalg.norm(batch - raw, axis=-1)) * 1000)
    b, a, ba = np.median(before, axis=0), np.median(after, axis=0), np.median(batch_after, axis=0)
    return {
        "files": len(files),
        "bone_std_mm_before": float(b[0]),
        "bone_std_mm_after": float(a[0]),
        "bone_std_reduction": float(b[0] / a[0]),
        "jitter_mm_before": float(b[1]),
        "jitter_mm_after": float(a[1]),
        "mpjpe_to_raw_mm": float(np.median(to_raw)),
        "batch_bone_std_mm_after": float(ba[0]),
        "batch_jitter_mm_after": float(ba[1]),
        "batch_mpjpe_to_raw_mm": float(np.median(batch_to_raw)),
    }


def _mean_by(sessions: list[dict], key: str, values: tuple, figure: str) -> dict:
    """{value: {method: mean figure}} over the sessions whose spec[key] is that value."""
    return {
        str(v): {
            m: float(np.mean([s[m][figure] for s in sessions if s["spec"][key] == v]))
            for m in METHODS
        }
        for v in values
    }


def _causes(sessions: list[dict], key: str) -> dict:
    """{"bones"/"joints": {name: share of all frames it is abnormal}} (shares ≥ 0.1 %)."""
    return {
        kind: {
            name: round(float(share), 4)
            for name, share in zip(
                BONE_NAMES if kind == "bones" else JOINTS,
                np.mean([s[key][kind] for s in sessions], axis=0),
                strict=True,
            )
            if share >= 0.001
        }
        for kind in ("bones", "joints")
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument(
        "--seed", type=int, default=1,
        help="first session seed (the bench's figures: 1; development runs: 11, disjoint)",
    )  # fmt: skip
    args = parser.parse_args()
    distances = (2.5, 4.0) if args.quick else (1.5, 2.0, 3.0, 3.5, 4.0, 4.5)
    yaws = (0.0, 45.0) if args.quick else (0.0, 30.0, 60.0)
    seeds = (args.seed,)
    reps = 2
    specs = [
        SessionSpec(exercise=ex, reps=reps, seed=seed + i, distance=d, yaw=y)
        for i, ex in enumerate(PAPER_EXERCISES)
        for d in distances
        for y in yaws
        for seed in seeds
    ]
    with ProcessPoolExecutor(max_workers=2) as pool:
        sessions = list(pool.map(run_session, specs))
    summary = {
        m: {
            "mpjpe_mm": float(np.mean([s[m]["mpjpe_mm"] for s in sessions])),
            "abnormal": float(np.mean([s[m]["abnormal"] for s in sessions])),
        }
        for m in METHODS
    }
    best_raw = min(summary["kinect"]["mpjpe_mm"], summary["lift"]["mpjpe_mm"])
    ratios = {m: summary[m]["mpjpe_mm"] / best_raw for m in ("paper", "kinefit", "kinefit_batch")}
    result = {
        "bench": "fusion",
        "sessions": len(sessions),
        "seeds": f"{args.seed}-{args.seed + len(PAPER_EXERCISES) - 1}",
        "simulator": summary,
        "kinefit_over_best_raw": ratios["kinefit"],
        "kinefit_batch_over_best_raw": ratios["kinefit_batch"],
        "paper_over_best_raw": ratios["paper"],
        # issue #4's goals, judged for the live (streaming) fuser and the recordings' batch path
        "goals": {
            m: {
                "mpjpe_le_0.6_best_raw": bool(ratios[m] <= 0.6),
                "abnormal_le_2pct": bool(summary[m]["abnormal"] <= 0.02),
            }
            for m in ("kinefit", "kinefit_batch")
        },
        "by_distance": _mean_by(sessions, "distance", distances, "mpjpe_mm"),
        "by_yaw": _mean_by(sessions, "yaw", yaws, "mpjpe_mm"),
        "abnormal_by_distance": _mean_by(sessions, "distance", distances, "abnormal"),
        "abnormal_by_yaw": _mean_by(sessions, "yaw", yaws, "abnormal"),
        "kinefit_abnormal_causes": _causes(sessions, "causes"),
        "kinefit_batch_abnormal_causes": _causes(sessions, "causes_batch"),
        "speed": speed(
            SessionSpec(exercise="deep_squat", reps=2, seed=3), 60 if args.quick else 200
        ),
    }
    files = sorted(glob.glob(str(SHARED / "correct" / "Positions" / "*.txt.gz")))
    if files:
        result["uiprmd"] = uiprmd(files[:: 10 if args.quick else 2])
    print(json.dumps(result))


if __name__ == "__main__":
    main()
