"""One simulator session through the whole pipeline, every skeleton source side by side.

INPUT: a :class:`~pipeline.evaluation.design.SessionJob`. OUTPUT: a
:class:`SessionResult`: per source the coach's features per frame (T, C), the skeleton's
MPJPE and abnormal-frame rate against the truth, and the compute time per frame of each
stage. The sources are measured on the *same* frames, so they differ only in what they do:
- ``truth``: the simulator's ground truth (the coach's ceiling, no sensor at all);
- ``kinect``: the SDK skeleton alone, mapped to kinefit15;
- ``lift``: the 2D keypoints lifted through the depth image alone;
- ``paper``: both fused as the paper does (:meth:`FusionConfig.paper`);
- ``kinefit``: both fused by Kinefit's defaults, as the live worker does (causal);
- ``kinefit_batch`` (sessions whose job asks for it, :attr:`SessionJob.whole_recording`):
  both fused by Kinefit's whole-recording path (:func:`pipeline.fusion_batch.fuse_batch`:
  the session's own body, forward and backward fits, zero-phase smoothing), what
  ``kinefit fuse --batch`` does with a recording;
- ``paper_lm_only`` (ablation sessions only): the paper's LM without its temporal terms.
The coach scores only :data:`SOURCES`; the whole-recording skeleton is measured (errors,
features for the ablation's recogniser) beside them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from pipeline.coach.features import compute_features
from pipeline.coach.travel import floor_places
from pipeline.evaluation.accuracy import skeleton_errors
from pipeline.evaluation.design import SessionJob
from pipeline.fusion import Fuser, FusionConfig
from pipeline.fusion_batch import fuse_batch
from pipeline.observation import kinect_observation, lift_observation
from pipeline.sim.session import SimulatedSession

SOURCES = ("truth", "kinect", "lift", "paper", "kinefit")
LM_ONLY = "paper_lm_only"
BATCH = "kinefit_batch"
FUSIONS = {
    "paper": FusionConfig.paper(),
    "kinefit": FusionConfig(),
    LM_ONLY: FusionConfig.paper(w_s=0.0, w_d=0.0),
}


@dataclass(frozen=True)
class SessionResult:
    job: SessionJob
    reps: np.ndarray  # (N, 2) first and last frame of each rep (the simulator's truth)
    features: dict[str, np.ndarray]  # source → (T, C) float32
    errors: dict[str, dict[str, float]]  # source → {"mpjpe_mm", "abnormal"}
    ms_per_frame: dict[str, float]  # stage → compute time per frame
    places: dict[str, np.ndarray] = field(default_factory=dict)  # source → (T, 5) float32,
    # where the body stands (coach.travel.floor_places: the live coach's walk test)

    @property
    def n_frames(self) -> int:
        return len(self.features["truth"])


def measure_session(job: SessionJob) -> SessionResult:
    """Simulate ``job``'s session and run every source over its frames."""
    session = SimulatedSession(job.spec)
    frames = [sim.frame for sim in session.frames()]
    n = len(frames)
    clock: dict[str, float] = {}

    def timed(stage: str, make):
        start = time.perf_counter()
        value = make()
        clock[stage] = (time.perf_counter() - start) * 1000 / n
        return value

    kinect = timed("kinect", lambda: [kinect_observation(f) for f in frames])
    lift = timed("lift", lambda: [lift_observation(f) for f in frames])
    skeletons = {
        "truth": (session.truth, np.ones(session.truth.shape[:2])),
        "kinect": _stack(kinect),
        "lift": _stack(lift),
    }
    names = ["paper", "kinefit", *([LM_ONLY] if job.ablation else [])]
    for name in names:
        fuser = Fuser(FUSIONS[name])
        fused = timed(
            name,
            lambda fuser=fuser: [
                fuser.step_observations([o for o in pair if o is not None], f.timestamp, f.index)
                for f, pair in zip(frames, zip(kinect, lift, strict=True), strict=True)
            ],
        )
        skeletons[name] = (
            np.stack([s.positions for s in fused]),
            np.stack([s.confidence for s in fused]),
        )
    if job.whole_recording:
        batch = timed(
            BATCH,
            lambda: fuse_batch(
                [[o for o in pair if o is not None] for pair in zip(kinect, lift, strict=True)],
                np.array([f.timestamp for f in frames]),
                np.array([f.index for f in frames]),
                FUSIONS["kinefit"],
            ),
        )
        skeletons[BATCH] = (
            np.stack([s.positions for s in batch]),
            np.stack([s.confidence for s in batch]),
        )
    features = {
        name: timed(f"features_{name}", lambda p=p, c=c: compute_features(p, c).values)
        for name, (p, c) in skeletons.items()
    }
    clock["features"] = float(np.median([clock.pop(f"features_{k}") for k in skeletons]))
    return SessionResult(
        job,
        session.motion.reps.copy(),
        {k: v.astype(np.float32) for k, v in features.items()},
        {k: skeleton_errors(p, session.truth) for k, (p, _) in skeletons.items() if k != "truth"},
        clock,
        {k: floor_places(p, c).astype(np.float32) for k, (p, c) in skeletons.items()},
    )


def _stack(observations) -> tuple[np.ndarray, np.ndarray]:
    """Positions (T, 15, 3) and confidence (T, 15) of one source; a frame without the
    source is all missing."""
    positions = np.full((len(observations), 15, 3), np.nan)
    confidence = np.zeros((len(observations), 15))
    for i, obs in enumerate(observations):
        if obs is not None:
            positions[i], confidence[i] = obs.positions, obs.confidence
    return positions, confidence
