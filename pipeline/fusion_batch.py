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
3. **Fixed-interval smoothing**: per frame, the pose of the fixed body nearest to the mean
   of the forward and the backward fits (FK fitted to both by the same LM), so bone lengths
   stay exact; each direction is a causal fit of its own, their mean has neither's lag.

Shape and NaN handling are the streaming fuser's: a frame the streaming pass reports
missing stays missing (NaN), a frame it bridges is bridged (the last fitted pose held).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from pipeline.energy import FrameEnergy
from pipeline.fusion import FusedSkeleton, Fuser, FusionConfig, Observation
from pipeline.kinematics import N_JOINTS, BodyModel


class _SessionFuser(Fuser):
    """The streaming fuser that keeps each person's whole-session body when it forgets
    them (a new person, a long gap, the end of the recording)."""

    def __init__(self, config: FusionConfig) -> None:
        self.bodies: list[BodyModel | None] = []  # by person, in order of appearance
        super().__init__(config)

    def reset(self) -> None:
        if getattr(self, "body", None) is not None:
            self.bodies.append(self.session_body() if self.calibrated else None)
        super().reset()

    def _start(self, observations: list[Observation]) -> None:
        super()._start(observations)
        self.person += 1

    person = -1  # the person the current frame belongs to (-1: nobody yet)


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


def _average(fuser: Fuser, a: FusedSkeleton, b: FusedSkeleton, body: BodyModel) -> FusedSkeleton:
    """The pose nearest to both directions' fits of one frame: FK with the fixed body fitted
    to their two point sets (so to their mean) by the same LM, started from the forward
    fit. Their parameters cannot be averaged directly: Euler angles of one rotation have
    two branches, and the two passes may sit on different ones."""
    if a.theta is None or b.theta is None:
        return a if a.theta is not None or b.theta is None else replace(b, index=a.index)
    energy = FrameEnergy(
        fuser.kinematics, body, np.stack([a.positions, b.positions]), np.ones((2, N_JOINTS)),
        None, None, 1 / 30, 0.0, 0.0, w_theta=fuser.config.w_theta, theta_prior=a.theta,
    )  # fmt: skip
    theta = energy.solve(a.theta, fuser.config.lm).x
    positions = fuser.kinematics.forward(theta, body).positions
    if not np.isfinite(positions).all():
        return a
    confidence = 0.5 * (a.confidence + b.confidence)
    return replace(a, positions=positions, confidence=confidence, theta=theta)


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
    out = list(streamed)
    for p, body in enumerate(first.bodies):
        members = np.flatnonzero(person == p)
        if body is None or not len(members):
            continue
        ahead = _run(Fuser(config, body=body), frames, timestamps, indices, members)
        back = _run(Fuser(config, body=body), frames, timestamps, indices, members[::-1])
        for k in members:
            if not np.isfinite(streamed[k].positions).all():
                continue  # missing or bridged in streaming: stays so
            out[k] = _average(first, ahead[k], back[k], body)
    return out
