"""Fusion of a whole recording at once: what a recorded session allows that a live one does
not (issue #4 item 5).

WHY: the streaming :class:`~pipeline.fusion.Fuser` must be causal, so it fits the first
seconds with an immature body (bone lengths and pelvis from a second of samples, refined as
they come) and every frame with only its past. Offline the whole session is at hand:

1. **Body from the whole session**: a first streaming pass over all frames, with a length
   window as long as the recording; each person's (each calibration's) final estimate of
   the held bone lengths and the pelvis shape is kept.
2. **Fit with that body throughout**: a second pass with the body fixed from the first
   frame (no calibration window, no re-estimates), once forward and once backward in time.
3. **Fixed-interval smoothing**: per frame the mean of the forward and the backward fits
   (each direction is a causal fit of its own, their mean has neither's lag), smoothed in
   time by a zero-phase local quadratic fit (Savitzky–Golay, ``SMOOTH_S`` wide: the fits'
   frame-to-frame noise goes, a rep's motion, seconds long, stays), and the pose of the
   fixed body nearest to it (FK fitted by the same LM), so bone lengths stay exact.
   Euler angles cannot be averaged or smoothed directly: one rotation has two branches,
   and the two passes may sit on different ones.
4. **Guided refit** (``GUIDED_ROUNDS``): steps 2-3 again, each direction now judging its
   observations against the previous round's smoothed two-sided fit of the frame instead
   of extrapolating its own past (robust weights, visibility, the occluder test, the tie
   of joints no source sees): a causal fit's prediction lags a turning limb, so it
   down-weighted good observations there and trusted the lagging prediction.

Shape and NaN handling are the streaming fuser's: a frame the streaming pass reports
missing stays missing (NaN), a frame it bridges is bridged (the last fitted pose held).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.signal import savgol_filter

from pipeline.energy import FrameEnergy
from pipeline.fusion import FusedSkeleton, Fuser, FusionConfig
from pipeline.kinematics import N_JOINTS, BodyModel
from pipeline.observation import Observation

# local quadratic window: 0.3-0.5 s are within 0.04 mm on dev seeds, 0.7 s is worse, 1 s
# much worse (a rep's turn gets flattened)
SMOOTH_S = 0.4
GUIDED_ROUNDS = 1  # refits guided by the previous round's fit; a second one gained nothing


class _SessionFuser(Fuser):
    """The streaming fuser that keeps each person's whole-session body when it forgets
    them (a new person, a long gap, the end of the recording)."""

    def __init__(self, config: FusionConfig) -> None:
        self.bodies: list[BodyModel | None] = []  # by person, in order of appearance
        super().__init__(config)

    def reset(self) -> None:
        calibration = getattr(self, "calibration", None)  # None: the first reset, in __init__
        if calibration is not None and calibration.body is not None:
            self.bodies.append(calibration.session_body() if calibration.calibrated else None)
        super().reset()

    def _start(self, observations: list[Observation]) -> None:
        super()._start(observations)
        self.person += 1

    person = -1  # the person the current frame belongs to (-1: nobody yet)


class _GuidedFuser(Fuser):
    """The fixed-body fuser whose picture of where the body is now (the prediction behind
    its robust weights, its visibility, its occluder test and the tie of joints no source
    sees) is the previous round's two-sided fit of this frame, not the constant-velocity
    extrapolation of its own past: a better reference, known offline."""

    def __init__(self, config: FusionConfig, body: BodyModel, guide: dict[int, np.ndarray]):
        self.guide = guide  # by frame index
        self.frame_index: int | None = None
        super().__init__(config, body=body)

    def step_observations(
        self, observations: list[Observation], timestamp: float, index: int = 0
    ) -> FusedSkeleton:
        self.frame_index = index
        return super().step_observations(observations, timestamp, index)

    def _prediction(self) -> np.ndarray | None:
        guide = self.guide.get(self.frame_index)  # type: ignore[arg-type]
        return guide if guide is not None else super()._prediction()


def _run(
    fuser: Fuser,
    frames: list[list[Observation]],
    timestamps: np.ndarray,
    indices: np.ndarray,
    order: np.ndarray,
) -> list[FusedSkeleton]:
    out: list[FusedSkeleton | None] = [None] * len(frames)
    t0 = timestamps[order[0]] if len(order) else 0.0
    for k in order:
        # the backward pass runs on mirrored time, so intervals stay positive
        t = float(timestamps[k]) if order[0] <= order[-1] else float(2 * t0 - timestamps[k])
        out[k] = fuser.step_observations(frames[k], t, int(indices[k]))
    return out  # type: ignore[return-value]


def _runs(frames: np.ndarray) -> list[np.ndarray]:
    """Split sorted frame numbers into runs of consecutive ones (smoothing never bridges a
    gap: the motion across it is unknown)."""
    return np.split(frames, np.flatnonzero(np.diff(frames) > 1) + 1) if len(frames) else []


def _smooth(points: np.ndarray, window: int) -> np.ndarray:
    """(n, 15, 3) joint paths smoothed by a local quadratic fit over ``window`` frames (odd,
    at most the run's length; the ends fit the edge window, so they are not pulled in)."""
    window = min(window, len(points) if len(points) % 2 else len(points) - 1)
    if window < 5:
        return points
    return savgol_filter(points, window, 2, axis=0, mode="interp")


def _fit(
    fuser: Fuser, frame: FusedSkeleton, points: np.ndarray, confidence: np.ndarray,
    body: BodyModel,
) -> FusedSkeleton:  # fmt: skip
    """The pose of the fixed body nearest to ``points``: FK fitted by the same LM, started
    from (and its angles tied to) ``frame``'s fit."""
    energy = FrameEnergy(
        fuser.kinematics, body, points[None], np.full((1, N_JOINTS), 2.0), None, None,
        1 / 30, 0.0, 0.0, w_theta=fuser.config.w_theta, theta_prior=frame.theta,
    )  # fmt: skip
    theta = energy.solve(frame.theta, fuser.config.lm).x
    positions = fuser.kinematics.forward(theta, body).positions
    if not np.isfinite(positions).all():
        return frame
    return replace(frame, positions=positions, confidence=confidence, theta=theta)


def _combine(
    fuser: Fuser,
    ahead: list[FusedSkeleton],
    back: list[FusedSkeleton],
    members: np.ndarray,
    body: BodyModel,
    window: int,
) -> dict[int, FusedSkeleton]:
    """Per member frame: the forward and backward fits' mean, smoothed over each run of
    frames both fitted, as a pose of ``body``; a frame one direction did not fit (it
    bridged) takes the other's fit."""
    out: dict[int, FusedSkeleton] = {}
    both = []
    for k in members:
        a, b = ahead[k], back[k]
        if a.theta is None or b.theta is None:
            out[k] = a if a.theta is not None or b.theta is None else replace(b, index=a.index)
        else:
            both.append(k)
    for run in _runs(np.array(both, dtype=int)):
        mean = np.stack([0.5 * (ahead[k].positions + back[k].positions) for k in run])
        for k, points in zip(run, _smooth(mean, window), strict=True):
            confidence = 0.5 * (ahead[k].confidence + back[k].confidence)
            out[k] = _fit(fuser, ahead[k], points, confidence, body)
    return out


def fuse_batch(
    frames: list[list[Observation]],
    timestamps: np.ndarray,
    indices: np.ndarray,
    config: FusionConfig | None = None,
) -> list[FusedSkeleton]:
    """Fuse a whole recording (per frame its observations, timestamps, frame indices) with
    the session's own body and forward-backward smoothing; see the module docstring."""
    config = config or FusionConfig()
    n = len(frames)
    timestamps, indices = np.asarray(timestamps, dtype=np.float64), np.asarray(indices)
    first = _SessionFuser(replace(config, length_window=max(n, config.length_window)))
    streamed, person = [], np.full(n, -1)
    for k in range(n):
        streamed.append(first.step_observations(frames[k], float(timestamps[k]), int(indices[k])))
        person[k] = first.person
    first.reset()  # keeps the last person's body
    if not config.hold_lengths:
        return streamed
    step = float(np.median(np.diff(timestamps))) if n > 1 else 1 / 30
    window = 2 * round(SMOOTH_S / max(step, 1e-6) / 2) + 1
    out = list(streamed)
    for p, body in enumerate(first.bodies):
        members = np.flatnonzero(person == p)
        if body is None or not len(members):
            continue
        # a frame missing or bridged in streaming stays so
        kept = members[[np.isfinite(streamed[k].positions).all() for k in members]]
        guide: dict[int, np.ndarray] = {}
        for _ in range(1 + GUIDED_ROUNDS):
            ahead = _run(_GuidedFuser(config, body, guide), frames, timestamps, indices, members)
            back = _run(
                _GuidedFuser(config, body, guide), frames, timestamps, indices, members[::-1]
            )
            fused = _combine(first, ahead, back, kept, body, window)
            guide = {int(f.index): f.positions for f in fused.values() if f.theta is not None}
        for k, f in fused.items():
            out[k] = f
    return out
