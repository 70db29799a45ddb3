"""A training session as motion: idle standing, setting up, N reps with rests, and back.

INPUT: a :class:`SessionSpec` (exercise, reps, seed, body, placement, form error).
OUTPUT: a :class:`Motion`: ground-truth Kinect-25 points (T, 25, 3) in the body frame, the
frame ranges of the reps, and the body shape.

Each rep runs phase 0 → 1 → 0 with minimum-jerk transitions (the smooth velocity profile of
practised human reaching, Flash & Hogan 1985), a pause at the peak, and per-rep variation:
tempo ±15 %, range of motion −7 … +5 %, a few degrees of offset per channel. Idle periods
carry slow postural sway (a low-pass random walk of a centimetre and a degree or two). All
randomness comes from the spec's seed, so a spec always gives the same session.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from pipeline.sim.body import K25, POSE_PARAMS, BodyShape, PoseTrack, pose_points
from pipeline.sim.exercises import Channel, Exercise, get_exercise
from pipeline.sim.processes import sway
from pipeline.skeleton import KINECT_V2_25, mirror_permutation

NEUTRAL: dict[str, float] = {
    "left_elev": 8.0,
    "right_elev": 8.0,
    "left_elbow": 10.0,
    "right_elbow": 10.0,
    "left_hip_abd": 4.0,
    "right_hip_abd": 4.0,
}
"""Relaxed standing: arms hanging by the sides, feet a little apart."""

SETUP_SECONDS = 0.9
WALK_SECONDS = 2.6
WALK_OFFSET_M = 1.4


@dataclass(frozen=True)
class SessionSpec:
    """Everything that decides a simulated session; the same spec gives the same session.

    ``height``/``build`` of None are drawn from the seed (1.50-1.95 m, 0.85-1.25).
    ``yaw`` turns the person away from facing the sensor (0 = facing, 90 = side on).
    ``side`` is the working limb of a one-sided exercise. ``tempo`` > 1 is slower.
    """

    exercise: str = "deep_squat"
    reps: int = 10
    seed: int = 0
    distance: float = 2.5
    yaw: float = 0.0
    height: float | None = None
    build: float | None = None
    form_error: str | None = None
    severity: float = 1.0
    side: Literal["right", "left"] = "right"
    tempo: float = 1.0
    rest: float = 0.7
    idle_before: float = 2.0
    idle_after: float = 2.0
    walk_in: bool = False
    fps: float = 30.0

    def __post_init__(self) -> None:
        exercise = get_exercise(self.exercise)
        if self.form_error is not None:
            exercise.form_error(self.form_error)
        if not 0 <= self.severity <= 1:
            raise ValueError(f"severity must lie in [0, 1], got {self.severity}")
        if self.reps < 0 or not 0.3 <= self.tempo <= 3 or self.rest < 0 or self.fps <= 0:
            raise ValueError("reps ≥ 0, tempo in [0.3, 3], rest ≥ 0 and fps > 0 are needed")
        if self.side not in ("left", "right"):
            raise ValueError(f"side must be left or right, got {self.side!r}")

    def body(self) -> BodyShape:
        rng = np.random.default_rng([self.seed, 1])
        height = self.height if self.height is not None else float(rng.uniform(1.50, 1.95))
        build = self.build if self.build is not None else float(rng.uniform(0.85, 1.25))
        return BodyShape(height, build)


@dataclass
class Motion:
    """Ground truth of a session, body frame (see :mod:`pipeline.sim.body`)."""

    spec: SessionSpec
    shape: BodyShape
    points: np.ndarray  # (T, 25, 3) Kinect-25 truth, metres, body frame
    reps: np.ndarray  # (N, 2) first and last frame (inclusive) of each rep
    phase: np.ndarray  # (T,) rep phase 0 … 1, 0 outside reps
    pose: dict[str, np.ndarray] = field(default_factory=dict)  # the angles, (T,) each

    @property
    def n_frames(self) -> int:
        return len(self.points)


def min_jerk(x: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10x³ − 15x⁴ + 6x⁵ on [0, 1] (clipped outside)."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x * x)


def _progress(channel: Channel, phase: np.ndarray) -> np.ndarray:
    lo, hi = channel.window
    return min_jerk((phase - lo) / (hi - lo))


def _rep_phase(n_up: int, n_hold: int, n_down: int) -> np.ndarray:
    up = min_jerk(np.arange(n_up) / n_up)
    down = min_jerk(1 - np.arange(1, n_down + 1) / n_down)
    return np.concatenate([up, np.ones(n_hold), down])


def _timeline(spec: SessionSpec, exercise: Exercise, rng: np.random.Generator):
    """Per-frame rep phase, setup blend, rep index and the rep frame ranges."""
    fps = spec.fps
    frames = lambda seconds: max(1, round(seconds * fps))  # noqa: E731
    phase, setup, rep_index, reps = [], [], [], []
    start = 0

    def hold(n: int, blend: float, idx: int = -1) -> None:
        phase.extend([0.0] * n)
        setup.extend([blend] * n)
        rep_index.extend([idx] * n)

    if spec.walk_in:
        hold(frames(WALK_SECONDS), 0.0)
    hold(frames(spec.idle_before * rng.uniform(0.8, 1.2)), 0.0)
    n_setup = frames(SETUP_SECONDS)
    setup.extend(min_jerk(np.arange(n_setup) / n_setup))
    phase.extend([0.0] * n_setup)
    rep_index.extend([-1] * n_setup)
    for k in range(spec.reps):
        seconds = exercise.rep_seconds * spec.tempo * rng.uniform(0.85, 1.15)
        n_move = frames(seconds - exercise.peak_pause)
        up_share = rng.uniform(0.42, 0.5)  # the lowering is a little slower
        n_up = max(2, round(n_move * up_share))
        rep = _rep_phase(n_up, frames(exercise.peak_pause * rng.uniform(0.6, 1.4)), n_move - n_up)
        start = len(phase)
        phase.extend(rep)
        setup.extend([1.0] * len(rep))
        rep_index.extend([k] * len(rep))
        reps.append((start, len(phase) - 1))
        if k < spec.reps - 1:
            hold(frames(spec.rest * rng.uniform(0.6, 1.5)), 1.0)
    setup.extend(1 - min_jerk(np.arange(1, n_setup + 1) / n_setup))
    phase.extend([0.0] * n_setup)
    rep_index.extend([-1] * n_setup)
    hold(frames(spec.idle_after * rng.uniform(0.8, 1.2)), 0.0)
    return (
        np.array(phase),
        np.array(setup),
        np.array(rep_index),
        np.array(reps, dtype=np.int64).reshape(-1, 2),
    )


FEET_ITERATIONS = 6  # secant steps for planted feet: the ankle's x is smooth in the valgus


def _walk_in(values: dict[str, np.ndarray], n_walk: int, fps: float, sign: float) -> None:
    """Walk in from the side over the first ``n_walk`` frames, turning to face the sensor."""
    t = np.arange(n_walk) / fps
    progress = min_jerk(t / (n_walk / fps))
    values["root_x"][:n_walk] += sign * WALK_OFFSET_M * (1 - progress)
    turn = min_jerk((t - (n_walk / fps - 0.8)) / 0.8)
    values["heading"][:n_walk] += -sign * 90.0 * (1 - turn)
    gait = np.sin(2 * np.pi * 0.9 * t) * (1 - turn)
    for side, s in (("left", 1.0), ("right", -1.0)):
        values[f"{side}_hip_flex"][:n_walk] += 22 * s * gait
        values[f"{side}_knee"][:n_walk] += 35 * np.clip(-s * gait, 0, None)
        values[f"{side}_elev"][:n_walk] += 12 * np.abs(gait)
        values[f"{side}_plane"][:n_walk] += 90 * (s * gait > 0)


def _plant(points: np.ndarray, stance: str, free: np.ndarray) -> np.ndarray:
    """Keep the standing foot (or the feet's mean) in place horizontally, except while
    walking (``free`` frames), by moving the whole body."""
    ankles = {"left": [K25["ankle_left"]], "right": [K25["ankle_right"]]}
    cols = ankles.get(stance, [K25["ankle_left"], K25["ankle_right"]])
    anchor = points[:, cols][:, :, [0, 2]].mean(axis=1)
    reference = anchor[~free][0] if (~free).any() else anchor[0]
    drift = np.where(free[:, None], 0.0, anchor - reference)
    out = points.copy()
    out[..., 0] -= drift[:, None, 0]
    out[..., 2] -= drift[:, None, 1]
    return out


def _keep_feet(
    shape: BodyShape, values: dict[str, np.ndarray], plain: dict[str, np.ndarray]
) -> None:
    """Set each leg's ``knee_valgus`` (in ``values``, per frame) so that its ankle stays as
    far out to the side as in ``plain``, the same movement without the mistake: knees that
    cave in over planted feet angle the shanks out. Solved by the secant method on the
    forward kinematics, both legs at once (each ankle depends on its own leg only), with the
    body unturned (the heading turns both poses alike)."""
    unturned = {"heading": np.zeros_like(values["heading"])}
    ankles = [K25["ankle_left"], K25["ankle_right"]]
    names = ["left_knee_valgus", "right_knee_valgus"]
    out = np.array([[1.0], [-1.0]])  # the left ankle's +x is out, the right's −x

    def outward(pose: dict[str, np.ndarray]) -> np.ndarray:
        return pose_points(shape, PoseTrack({**pose, **unturned}))[:, ankles, 0].T * out

    def miss(valgus: np.ndarray) -> np.ndarray:
        return outward({**values, **dict(zip(names, valgus, strict=True))}) - target

    target = outward(plain)
    low = np.stack([values[n] for n in names])
    high = low + 10.0
    f_low, f_high = miss(low), miss(high)
    for _ in range(FEET_ITERATIONS):
        slope = f_high - f_low
        steady = np.abs(slope) > 1e-12
        step = np.where(steady, f_high * (high - low) / np.where(steady, slope, 1.0), 0.0)
        low, f_low = high, f_high
        high = high - step
        f_high = miss(high)
    values.update(zip(names, high, strict=True))


def generate_motion(spec: SessionSpec) -> Motion:
    """The session of ``spec`` as ground-truth motion (deterministic for the spec)."""
    exercise = get_exercise(spec.exercise)
    rng = np.random.default_rng([spec.seed, 2])
    shape = spec.body()
    phase, setup, rep_index, reps = _timeline(spec, exercise, rng)
    n = len(phase)
    error = exercise.form_error(spec.form_error) if spec.form_error else None
    values = {name: np.full(n, NEUTRAL.get(name, 0.0)) for name in POSE_PARAMS}
    rom = rng.uniform(0.93, 1.05, size=max(spec.reps, 1))[np.maximum(rep_index, 0)]
    for name, channel in exercise.channels.items():
        offsets = rng.normal(0, 2.0, size=max(spec.reps, 1))[np.maximum(rep_index, 0)]
        loss = error.scale.get(name, 0.0) * spec.severity if error else 0.0
        progress = _progress(channel, phase)
        moving = (channel.peak - channel.start) * rom * (1 - loss) * progress
        moving += channel.bump * np.sin(np.pi * phase) * rom + offsets * np.sin(np.pi * phase)
        start = NEUTRAL.get(name, 0.0) + setup * (channel.start - NEUTRAL.get(name, 0.0))
        values[name] = start + moving
    added = {
        n: a * spec.severity * min_jerk(phase) for n, a in (error.add if error else {}).items()
    }
    for name, offset in added.items():
        values[name] = values[name] + offset
    idle = setup < 1
    for name, sigma in (("trunk_side", 1.0), ("trunk_flex", 1.0), ("root_x", 0.008)):
        values[name] = values[name] + sway(rng, n, spec.fps, sigma)
    for side in ("left", "right"):
        values[f"{side}_elev"] += idle * sway(rng, n, spec.fps, 2.0)
    free = np.zeros(n, dtype=bool)
    if spec.walk_in:
        n_walk = round(WALK_SECONDS * spec.fps)
        _walk_in(values, n_walk, spec.fps, sign=1.0 if rng.uniform() < 0.5 else -1.0)
        free[:n_walk] = True
    if error and error.planted_feet:
        _keep_feet(shape, values, {**values, **{n: values[n] - a for n, a in added.items()}})
    points = pose_points(shape, PoseTrack(values))
    points = _plant(points, exercise.stance, free)
    if exercise.one_sided and spec.side == "left":
        points = points[:, mirror_permutation(KINECT_V2_25.joints)] * np.array([-1.0, 1.0, 1.0])
    return Motion(spec, shape, points, reps, phase, pose=values)
