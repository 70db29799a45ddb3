"""Fuse the sensor skeleton Pk and the lifted skeleton Po into one kinefit15 skeleton per
frame by Levenberg–Marquardt over the kinematic tree (paper §3), and go past the paper.

INPUT per frame: a :class:`~pipeline.frame.Frame` (SDK skeleton and/or 2D keypoints +
depth) or ready :class:`Observation` s. OUTPUT: a :class:`FusedSkeleton` in the depth
camera's frame (Kinect v2 camera space, where the SDK skeleton and recorded datasets live).

Per frame: observations (Pk mapped to kinefit15; keypoints lifted through the depth image
and moved into the depth frame) → alignment of Po onto Pk → per-joint weights → LM on
E = ωIK·EIK + ωS·ES + ωD·ED (:mod:`pipeline.energy`), warm-started from the last frame.
Beyond the paper (each can be switched off; :meth:`FusionConfig.paper` switches all off):
- **confidence-weighted** EIK: each joint of each source weighs by its confidence (tracking
  state for the SDK, 2D confidence × depth support for the lift; a joint the SDK only
  "inferred" weighs ``inferred_weight`` of a tracked one), and by how its noise grows with
  distance (the SDK's ∝ z², the lift's ∝ z; see ``_noise_scale``); the motion terms ωS,
  ωD fall with the least noisy source's weight (``_motion_scale``), so far away they do
  not outweigh the observations and a fast hand does not lag;
- **visibility** (:mod:`pipeline.visibility`): on the predicted pose, a joint hidden from
  a source's camera behind another body part weighs ``hidden_weight`` of a seen one, and
  a joint hidden from every source is tied to its own constant-velocity prediction
  (weight ``blind_weight``, a pseudo observation), so it follows its motion instead of the
  sources' two guesses, and where the other side is seen, its angles are also tied to
  that side's, mirrored (weight ``mirror_weight``: most exercises move both sides alike);
- **occluders**: a lifted joint more than ``occluder_margin_m`` (``hidden_margin_m`` where
  the predicted pose hides it from the camera) nearer to its camera than the fit predicts
  was read off the body part hiding it; it keeps its keypoint's view ray and takes the
  predicted depth along it;
- **view rays**: a joint the 2D model finds but the depth image cannot place (beyond the
  depth camera's range, as the far side of a person at 4.5 m is, or without usable depth
  pixels) is put on its keypoint's view ray where the ray passes nearest the SDK's joint
  (else the prediction), with ``ray_weight`` of its 2D confidence, so it still fixes the
  joint's direction from the camera;
- **unswapped limbs**: a source's arms (or legs) that sit where the prediction has the
  other side's are exchanged back before anything else reads them (a 2D model swaps left
  and right in side views, the SDK its legs);
- **robust** weights: a joint far from both its constant-velocity prediction and the other
  source (a glitch, a swap, a wrong guess) is down-weighted by a Cauchy weight, so it
  cannot drag the fit; but a joint that got "far" without leaving its own
  track (a glitch jumps; this is the fit running off, e.g. a fast hand extrapolated while
  the other source drops out) is followed again at once when no source agrees with the
  fit, not after ``outlier_frames``; and an SDK joint that jumped off its own track,
  stretching its bone, is not followed at all while no other source sees that joint;
- **calibrated bones** (:mod:`pipeline.body_calibration`): lengths are fitted with the
  angles during a calibration window (paper: in every frame), then held at the sources'
  own robust estimate, re-estimated now and then, and started afresh for a new person;
- **weighted alignment** of Po onto Pk over all shared joints, smoothed over time
  (:mod:`pipeline.align`), into a frame halfway between the sources.
The fuser never raises on missing or NaN input: a frame without observations is bridged by
the prediction for up to ``hold_s`` seconds with decaying confidence, then reported
missing. The fuser is causal (what a live worker needs); a recording can instead be fused
as a whole (``batch=True``, :mod:`pipeline.fusion_batch`).
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from pipeline.align import root_xy_offset, weighted_offset
from pipeline.body_calibration import BodyCalibration, measuring_geometry
from pipeline.energy import FrameEnergy
from pipeline.frame import Frame
from pipeline.frame_kernels import swapped_pairs
from pipeline.io.recording import Recording
from pipeline.kinematics import BodyModel, Kinematics, ball_joint_angles, mirrored_angles
from pipeline.lm import LMSettings
from pipeline.observation import (
    INFERRED_CONFIDENCE,
    KINECT,
    Observation,
    body_frame,
    eye_of,
    kinect_observation,
    lift_observation,
    sdk_observation,
)
from pipeline.rotations import nearest_equivalent_angles, wrapped_to
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import JOINTS, KINEFIT15, MIRROR, PARENTS, joint_index
from pipeline.visibility import visibility

PARENT_OR_ROOT = np.maximum(np.array(PARENTS), 0)  # the root's own index for the root
LIMB_PAIRS = np.array(
    [
        [joint_index(f"{side}_{j}") for side in ("left", "right") for j in limb]
        for limb in (("shoulder", "elbow", "hand"), ("hip", "knee", "foot"))
    ]
)
"""Both sides of the arms and of the legs, a row each: what a detector swaps, a whole limb
pair at once (:func:`pipeline.frame_kernels.swapped_pairs`)."""
SWAP_RATIO = 0.5  # swapped: the other side's prediction at most this share as far ...
SWAP_MIN_M = 0.1  # ... and the joints' own this far on average (no swap within noise)


@dataclass(frozen=True)
class FusedSkeleton:
    """The fused kinefit15 skeleton of one frame, depth-camera frame (metres)."""

    index: int
    timestamp: float
    positions: np.ndarray  # (15, 3); NaN when nothing was seen for too long
    confidence: np.ndarray  # (15,)
    lengths: np.ndarray  # (15,) bone lengths by child joint, [0] unused
    cost: float = 0.0
    iterations: int = 0
    calibrating: bool = False
    sources: tuple[str, ...] = ()
    outliers: int = 0  # observed joints down-weighted as outliers
    theta: np.ndarray | None = None  # the fitted parameters; None when not fitted (bridged)


@dataclass(frozen=True)
class FusionConfig:
    """Weights and switches of the fusion; see the module docstring.

    ω: ``w_ik`` on the observations, ``w_s`` on velocity ((m/s)²), ``w_d`` on depth
    acceleration ((m/s²)²); only their ratios matter. The paper's coefficient calibration
    (:mod:`pipeline.fusion_calibration`) on simulator truth gives ωS = ωD = 1e-2, which
    over-smooths real, noisy input (46-146 mm MPJPE on simulator sessions); the defaults
    are where a sweep on noisy simulator sessions flattens out (README, "Fusion").
    """

    w_ik: float = 1.0
    w_s: float = 1e-4
    w_d: float = 1e-8
    w_theta: float = 1e-2  # angle tie to the last frame, keeps unseen rotations still
    w_length: float = 200.0  # while bones are fitted: tie to the lengths seen so far
    distance_noise: bool = True  # weigh sources by how their noise grows with distance
    distance_motion: bool = True  # ωS, ωD follow the least noisy source's distance weight
    reference_distance_m: float = 2.5
    confidence_weighting: bool = True
    inferred_weight: float = 0.25  # an SDK joint it only guessed, against a tracked one (1)
    robust: bool = True
    occluder_margin_m: float = 0.1  # a lifted joint this much nearer than the fit: on the occluder
    robust_scale_m: float = 0.06  # Cauchy scale; also: a joint further off its own track jumped
    outlier_frames: int = 8  # longer than a glitch: a joint this long "far" is re-acquired
    alignment: Literal["paper", "weighted"] = "weighted"
    align_smoothing: float = 0.05  # EWMA factor per frame for the weighted offset
    align_share: float = 0.5  # 1: the SDK's frame; 0.5: halfway to the camera-side sources
    hold_lengths: bool = True
    calibration_frames: int = 30
    length_window: int = 900  # frames of bone samples behind the held lengths (30 s)
    length_update_frames: int = 15  # held lengths re-estimated this often; 0: never
    hold_s: float = 0.5
    visibility: bool = True  # weigh joints by whether the fit says each camera sees them
    hidden_weight: float = 0.6  # a joint hidden from a source's camera, against a seen one
    blind_weight: float = 0.5  # tie of a joint hidden from every source to the prediction
    hidden_margin_m: float = 0.03  # occluder margin for a joint the fit hides from the camera
    ray_weight: float = 0.5  # a joint seen in 2D without depth: its view ray, × 2D confidence
    mirror_weight: float = 1e-2  # tie of a limb no source sees to the other side's angles
    unswap: bool = True  # exchange a source's left and right limbs back where they are swapped
    lm: LMSettings = field(default_factory=LMSettings)

    @classmethod
    def paper(cls, **changes) -> FusionConfig:
        """Li et al. as published: root x/y alignment, fixed ω, every joint weighted alike
        (whatever its confidence or distance), no outlier handling, bone lengths fitted in
        every frame."""
        base = cls(
            confidence_weighting=False,
            robust=False,
            occluder_margin_m=np.inf,
            alignment="paper",
            align_share=1.0,
            hold_lengths=False,
            distance_noise=False,
            distance_motion=False,
            visibility=False,
            ray_weight=0.0,
            mirror_weight=0.0,
            unswap=False,
        )
        return replace(base, **changes)


def _extrapolated(track: list[np.ndarray]) -> np.ndarray | None:
    """The next positions of a track at constant velocity (from its last two), its last
    positions when it has one, None when it is empty."""
    if len(track) >= 2:
        return 2 * track[-1] - track[-2]
    return track[-1] if track else None


def _euler_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(α, β, γ) with rot = Rz(γ)·Ry(β)·Rx(α)."""
    beta = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), beta, np.arctan2(rot[1, 0], rot[0, 0])])


class Fuser:
    """Per-frame fusion with state (warm start, temporal terms, calibrated body).

    ``step(frame)`` is what a live worker calls; :func:`fuse_recording` runs it over a
    recorded sequence. Sources may come and go frame by frame.
    """

    def __init__(self, config: FusionConfig | None = None, body: BodyModel | None = None) -> None:
        """``body``: the person's shape when it is known beforehand (a recording's own,
        :mod:`pipeline.fusion_batch`): held from the first frame, never re-estimated."""
        self.config = config or FusionConfig()
        self.kinematics = Kinematics()
        self.mirror_partner, self.mirror_sign = mirrored_angles(self.kinematics.angle_index)
        self.ball_angles = ball_joint_angles(self.kinematics.angle_index)
        self.given_body = body
        self.reset()

    def reset(self) -> None:
        """Forget the person: the next frame starts a new calibration."""
        self.theta: np.ndarray | None = None
        self.theta_step: np.ndarray | None = None  # θ change over the last frame
        self.last_problem: tuple[FrameEnergy, np.ndarray] | None = None  # for benchmarks
        self.history: list[np.ndarray] = []  # last two fused positions, newest last
        self.last_time: float | None = None
        self.last_seen: float | None = None
        self.offsets: dict[str, np.ndarray] = {}  # per camera-side source, to the SDK's frame
        self.shifts: dict[str, np.ndarray] = {}  # by source: the shift _align applied last
        self.outlier_streak: dict[int, np.ndarray] = {}  # by number of sources
        self.outlier_jumped: dict[int, np.ndarray] = {}  # ... and off its own track since
        self.outlier_leapt: dict[int, np.ndarray] = {}  # ... seen to jump off it
        self.tracks: dict[str, list[np.ndarray]] = {}  # by source: its last two observations
        self.anchored = np.zeros(len(JOINTS), bool)  # last frame a source saw it, agreeing
        self.calibration = BodyCalibration(
            calibration_frames=self.config.calibration_frames,
            length_window=self.config.length_window,
            length_update_frames=self.config.length_update_frames,
            hold_lengths=self.config.hold_lengths,
            given=self.given_body,
        )

    @property
    def body(self) -> BodyModel | None:
        """The person's body as held now (None before their first frame)."""
        return self.calibration.body

    @property
    def calibrated(self) -> bool:
        """Whether the bone lengths are held (the calibration window is over)."""
        return self.calibration.calibrated

    # ---- per frame ---------------------------------------------------------------
    def step(self, frame: Frame, extra: tuple[Observation, ...] = ()) -> FusedSkeleton:
        """Fuse the frame's own sources (SDK skeleton, depth lift) and any ``extra`` ones
        the caller made from it (e.g. a webcam-only 3D skeleton)."""
        observations = [
            obs for obs in (kinect_observation(frame), lift_observation(frame)) if obs is not None
        ]
        return self.step_observations([*observations, *extra], frame.timestamp, frame.index)

    def step_observations(
        self, observations: list[Observation], timestamp: float, index: int = 0
    ) -> FusedSkeleton:
        observations = [o for o in observations if (np.asarray(o.confidence) > 0).any()]
        observations = [self._clean(o) for o in observations]
        dt = self._advance_clock(timestamp)
        if not observations or sum((o.confidence > 0).sum() for o in observations) < 3:
            return self._bridge(index, timestamp)
        observations = self._unswap(observations)
        observations = self._align(observations)
        seen = self._seen(observations)
        observations = self._behind_occluders(observations, seen)
        if self.calibration.person_changed(observations):
            self.reset()
        if self.body is None:
            self._start(observations)
        measured = observations  # what the bone estimate may read: no ray-placed joints
        observations = self._on_rays(observations)
        weights, outliers = self._weights(observations, dt)
        prior, prior_weight, blind = self._visibility(observations, weights, seen)
        w_theta, theta_prior = self._angle_prior(observations, blind)
        fit_lengths = self.calibration.fit_lengths
        if self.calibration.samples_wanted:
            geometry = measuring_geometry(measured, self.history[-1] if self.history else None)
            self.calibration.observe(measured, weights, geometry, self._noise_scale)
        motion = self._motion_scale(observations)
        energy = FrameEnergy(
            self.kinematics,
            self.body,
            np.concatenate([np.stack([o.positions for o in observations]), prior[None]]),
            np.concatenate([weights, prior_weight[None]]),
            self.history[-1] if self.history else None,
            self.history[-2] if len(self.history) > 1 else None,
            dt,
            self.config.w_s * motion,
            self.config.w_d * motion,
            fit_lengths=fit_lengths,
            w_theta=w_theta,
            theta_prior=theta_prior,
            w_length=self.config.w_length,
            length_prior=self.calibration.estimated_lengths() if fit_lengths else None,
        )
        start = energy.pack(self._predicted_theta())
        self.last_problem = (energy, start)
        result = energy.solve(start, self.config.lm)
        theta = result.x[: self.kinematics.n_params]
        body = self.body
        if fit_lengths:
            body = body.with_lengths(np.concatenate([[0.0], np.abs(result.x[len(theta) :])]))
        positions = self.kinematics.forward(theta, body).positions
        if not np.isfinite(positions).all():  # never hand on a broken fit
            self.reset()
            return self._bridge(index, timestamp)
        self.theta_step = theta - self.theta if self.history else None
        self.theta = theta
        self.calibration.learn(observations, body)
        self.history = [*self.history[-1:], positions]
        self.last_seen = timestamp
        confidence = self._confidence(observations, weights)
        return FusedSkeleton(
            index,
            timestamp,
            positions,
            confidence,
            body.lengths.copy(),
            result.cost,
            result.iterations,
            not self.calibrated,
            tuple(o.source for o in observations),
            outliers,
            theta.copy(),
        )

    # ---- helpers -----------------------------------------------------------------
    @staticmethod
    def _clean(obs: Observation) -> Observation:
        positions = np.array(obs.positions, dtype=np.float64)
        confidence = np.asarray(obs.confidence, dtype=np.float64)
        # NaN → 0, ±inf → 1 and 0 by the clip (np.nan_to_num's: ~25 µs, this ~3)
        confidence = np.where(np.isnan(confidence), 0.0, confidence)
        bad = ~np.isfinite(positions).all(axis=1)
        positions[bad] = np.nan
        confidence[bad] = 0.0
        return replace(obs, positions=positions, confidence=np.clip(confidence, 0.0, 1.0))

    def _advance_clock(self, timestamp: float) -> float:
        dt = 1 / 30 if self.last_time is None else timestamp - self.last_time
        self.last_time = timestamp
        if not 0 < dt <= self.config.hold_s:
            self.history = []  # a gap: velocity and acceleration terms no longer apply
            dt = 1 / 30
        return float(dt)

    def _bridge(self, index: int, timestamp: float) -> FusedSkeleton:
        """No usable observation: hold the last pose for a while, then report missing."""
        self.anchored = np.zeros(len(JOINTS), bool)
        lengths = self.body.lengths.copy() if self.body is not None else np.zeros(len(JOINTS))
        seen = self.last_seen
        if self.history and seen is not None and timestamp - seen <= self.config.hold_s:
            decay = 1 - (timestamp - seen) / self.config.hold_s
            return FusedSkeleton(
                index, timestamp, self.history[-1].copy(), np.full(len(JOINTS), 0.5 * decay),
                lengths, calibrating=not self.calibrated,
            )  # fmt: skip
        if seen is not None and timestamp - seen > 2.0:
            self.reset()  # nobody for two seconds: the next person calibrates afresh
        return FusedSkeleton(
            index, timestamp, np.full((len(JOINTS), 3), np.nan), np.zeros(len(JOINTS)), lengths
        )

    def _unswap(self, observations: list[Observation]) -> list[Observation]:
        """Exchange a source's left and right arms (legs) where they sit by the other
        side's prediction: a 2D model swaps a limb pair in side views for up to a second,
        with full confidence. Robust weights reject the first frames, but a joint "far" for
        longer is taken as re-acquired, so the fit followed the swap (a lateral raise at
        60°: the near hand 1.3 m off for 30 frames, both sources right). The test is
        against the fit's own prediction, whole pair at once, confidence-weighted, on the
        joints whose prediction and mirror's are both anchored (seen and agreed with last
        frame): a limb no source saw for a while has drifted, and sent to the other side
        by it the observation would be wrong twice."""
        prediction = self._prediction()
        if prediction is None or not self.config.unswap:
            return observations
        out = []
        for obs in observations:
            positions = obs.positions + self.shifts.get(obs.source, np.zeros(3))
            order = swapped_pairs(
                positions, obs.confidence, self.anchored, prediction, LIMB_PAIRS, MIRROR,
                SWAP_RATIO, SWAP_MIN_M,
            )  # fmt: skip
            out.append(obs if (order == np.arange(len(JOINTS))).all() else _reorder(obs, order))
        return out

    def _align(self, observations: list[Observation]) -> list[Observation]:
        """Move each camera-side source onto the SDK skeleton; each source keeps its own
        offset (a lift and a webcam estimate are off in different ways). Then, with
        ``align_share`` < 1, move all of them part of the way back: each source's steady
        offset from the truth is its own (the SDK's joint placement, the lift's
        surface-to-centre depths), so a frame between them halves their independent
        offsets instead of inheriting the SDK's whole (dev seeds 11-15, 60 sessions:
        MPJPE 35.7 mm at share 1, 33.4 at 0.5, 33.7-33.9 at 0.3 and 0.7)."""
        kinect = sdk_observation(observations)
        out = []
        for obs in observations:
            if obs.source == KINECT:
                out.append(obs)
                continue
            offset = self.offsets.get(obs.source)
            if kinect is not None and self.config.alignment == "paper":
                offset = root_xy_offset(
                    obs.positions, obs.confidence, kinect.positions, kinect.confidence
                )
            elif kinect is not None:
                current = weighted_offset(
                    obs.positions, obs.confidence, kinect.positions, kinect.confidence
                )
                if current is not None:
                    a = 1.0 if offset is None else self.config.align_smoothing
                    offset = current if offset is None else (1 - a) * offset + a * current
                    self.offsets[obs.source] = offset
            # without the SDK: keep the learned offset; never learned: as observed
            out.append(obs if offset is None else replace(obs, positions=obs.positions + offset))
            self.shifts[obs.source] = np.zeros(3) if offset is None else offset
        if self.offsets and self.config.align_share < 1:
            # the common frame lies between the sources: neither is the reference
            shift = (1 - self.config.align_share) * np.mean(list(self.offsets.values()), axis=0)
            out = [replace(o, positions=o.positions - shift) for o in out]
            self.shifts = {o.source: self.shifts.get(o.source, np.zeros(3)) - shift for o in out}
        return out

    def _on_rays(self, observations: list[Observation]) -> list[Observation]:
        """A joint a camera-side source saw in 2D but could not place in depth (beyond the
        depth camera's range or image) is put on its view ray, with ``ray_weight`` × its 2D
        confidence, where the ray passes nearest the SDK's joint (else the prediction): it
        constrains the fit across the ray and leaves the depth along it to the SDK (dev
        seeds 11-15: 28.11 mm with the prediction's depth, 27.97 with the SDK's; a causal
        prediction lags)."""
        prediction = self._prediction()
        if prediction is None or self.config.ray_weight <= 0:
            return observations
        kinect = sdk_observation(observations)
        if kinect is not None:
            prediction = np.where((kinect.confidence > 0)[:, None], kinect.positions, prediction)
        out = []
        for obs in observations:
            if obs.rays is None or obs.ray_confidence is None:
                out.append(obs)
                continue
            use = (obs.ray_confidence > 0) & (obs.confidence <= 0) & np.isfinite(obs.rays).all(1)
            if not use.any():
                out.append(obs)
                continue
            eye = eye_of(obs) + self.shifts.get(obs.source, np.zeros(3))
            with np.errstate(invalid="ignore"):
                along = np.einsum("ij,ij->i", np.nan_to_num(prediction - eye), obs.rays)
            use &= along > 0  # never a point behind the camera
            positions, confidence = obs.positions.copy(), obs.confidence.copy()
            positions[use] = eye + obs.rays[use] * along[use, None]
            confidence[use] = self.config.ray_weight * obs.ray_confidence[use]
            out.append(replace(obs, positions=positions, confidence=confidence))
        return out

    def _seen(self, observations: list[Observation]) -> np.ndarray | None:
        """(S, 15) how plainly each source's camera sees each joint of the predicted pose
        (:func:`pipeline.visibility.visibility`); None without a prediction or visibility."""
        prediction = self._prediction()
        if prediction is None or not self.config.visibility:
            return None
        return visibility(prediction, np.stack([eye_of(o) for o in observations]))

    def _behind_occluders(
        self, observations: list[Observation], seen: np.ndarray | None
    ) -> list[Observation]:
        """A camera-side joint far nearer to its camera than the fit predicts was read off
        whatever hides it (the far shoulder lifted onto the chest at yaw): its keypoint
        (the view ray) is still right, its depth is not. Such a joint is moved along its
        ray to the fit's predicted depth, so it constrains the fit across the ray only.
        "Far nearer" is ``occluder_margin_m``, or ``hidden_margin_m`` for a joint the
        predicted pose hides from that camera (:mod:`pipeline.visibility`). Not a joint the
        SDK tracks within ``robust_scale_m`` of it: two sources that agree outvote the fit
        (else a fit gone 13 cm deep at the far hip moved the lift's hip, right but nearer,
        there, where it then "agreed" with the fit, which held it for the rest of a session)."""
        prediction = self._prediction()
        if prediction is None or not np.isfinite(self.config.occluder_margin_m):
            return observations
        sdk = sdk_observation(observations)
        out = []
        for s, obs in enumerate(observations):
            if obs.source == KINECT:
                out.append(obs)
                continue
            eye = eye_of(obs)
            margin = np.full(len(JOINTS), self.config.occluder_margin_m)
            if seen is not None:
                hidden = seen[s] < 0.5
                margin[hidden] = min(self.config.hidden_margin_m, self.config.occluder_margin_m)
            distance = np.linalg.norm(obs.positions - eye, axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                ray = (obs.positions - eye) / distance[:, None]
                predicted = np.einsum("ij,ij->i", prediction - eye, ray)
                behind = predicted - distance > margin
                if sdk is not None:
                    gap = np.linalg.norm(obs.positions - sdk.positions, axis=1)
                    tracked = sdk.confidence > INFERRED_CONFIDENCE
                    behind &= ~(tracked & (gap < self.config.robust_scale_m))
            if not behind.any():
                out.append(obs)
                continue
            positions = obs.positions.copy()
            positions[behind] = eye + ray[behind] * predicted[behind, None]
            out.append(replace(obs, positions=positions))
        return out

    def _predicted_theta(self) -> np.ndarray:
        """Where LM starts: the last θ moved on by its last change (a constant-velocity
        guess is nearer this frame's minimum than the last pose, so fewer iterations)."""
        if self.theta_step is None or not self.history:
            return self.theta
        return self.theta + self.theta_step

    def _prediction(self) -> np.ndarray | None:
        return _extrapolated(self.history)

    def _noise_scale(self, obs: Observation) -> float:
        """How much noisier than at the reference distance a source is now (σ ratio).

        The SDK computes its skeleton from depth, whose noise grows with z² (Fankhauser et
        al. 2015); a lifted keypoint's error is mostly the 2D error, and a pixel spans z/f
        metres, so it grows with z. Both are equal at ``reference_distance_m``.
        """
        z = obs.positions[:, 2]
        seen = z[np.isfinite(z)].tolist()  # statistics.median: np.nanmedian's value, 20x faster
        distance = statistics.median(seen) if seen else 0.0
        ratio = max(distance / self.config.reference_distance_m, 1.0)
        return ratio**2 if obs.source == KINECT else ratio

    def _motion_scale(self, observations: list[Observation]) -> float:
        """The distance weight of the least noisy source, for the motion terms ωS, ωD.

        The observations' weights fall with distance (``_noise_scale``); motion terms that
        did not would outweigh them far away, and a fast hand at 4.5 m would lag its
        sources by centimetres. Scaled alike, the balance stays what it is at the reference
        distance, where ω were chosen.
        """
        if not (self.config.distance_noise and self.config.distance_motion):
            return 1.0
        return 1.0 / min(self._noise_scale(o) ** 2 for o in observations)

    def _weights(self, observations: list[Observation], dt: float) -> tuple[np.ndarray, int]:
        conf = np.stack([o.confidence for o in observations])
        weights = self.config.w_ik * (
            conf if self.config.confidence_weighting else (conf > 0) * 1.0
        )
        sdk = np.array([o.source == KINECT for o in observations])[:, None]
        if self.config.confidence_weighting:
            guessed = sdk & (conf > 0) & (conf <= INFERRED_CONFIDENCE)
            weights = np.where(guessed, self.config.w_ik * self.config.inferred_weight, weights)
        noise = np.array([self._noise_scale(o) for o in observations])[:, None]
        if self.config.distance_noise:
            weights = weights / noise**2

        if not self.config.robust:
            self.anchored = (conf > 0).any(axis=0)
            return weights, 0
        prediction = self._prediction()
        positions = np.stack([o.positions for o in observations])
        scores = np.full(conf.shape, np.inf)
        if prediction is not None:
            scores = np.linalg.norm(positions - prediction, axis=-1)
        for s in range(len(observations)):
            for t in range(len(observations)):
                if s != t:
                    to_other = np.linalg.norm(positions[s] - positions[t], axis=-1)
                    scores[s] = np.fmin(scores[s], to_other)
        scores = np.where(np.isfinite(scores), scores, 0.0)
        robust = 1.0 / (1.0 + (scores / self.config.robust_scale_m) ** 2)
        flagged = (robust < 0.5) & (conf > 0)
        # a joint flagged frame after frame is not glitching, the fit has lost it: trust the
        # observation again (a glitch lasts a few frames; a fast limb keeps being "far") —
        # unless another source sees that joint and agrees with the fit: then this source
        # is the one that is wrong there (an occluded joint lifted onto the occluder)
        streak = self.outlier_streak.setdefault(len(observations), np.zeros(conf.shape, int))
        streak[:] = np.where(flagged, streak + 1, 0)
        # ... and a joint flagged without ever leaving its own track was not a glitch
        # either: the fit ran off (a fast hand extrapolated while the other source
        # dropped out ran 30 cm away from a lone, steady lift within 8 frames)
        jumped = self.outlier_jumped.setdefault(len(observations), np.zeros(conf.shape, bool))
        leapt = self.outlier_leapt.setdefault(len(observations), np.zeros(conf.shape, bool))
        step = self._track_steps(observations)
        margin = self.config.robust_scale_m * noise
        off_track = (step > margin) & self._broken_bones(positions, margin)
        jumped[:] = flagged & (~(step <= self.config.robust_scale_m) | ((streak > 1) & jumped))
        leapt[:] = flagged & (off_track | ((streak > 1) & leapt))
        steady = flagged & ~jumped
        trusted = ((conf > 0) & ~flagged).sum(axis=0) > 0
        lost = ((streak > self.config.outlier_frames) | steady) & ~trusted[None]
        robust = np.where(lost, 1.0, robust)
        # an SDK glitch (reported as tracked) on a joint no other source sees is not heeded
        # at all while it lasts: even Cauchy-weighted, the lone jump pulled the fit a
        # little each frame, the prediction followed, and the weight rose as the gap
        # closed (a foot at 1.5 m, below the colour image: 19 cm off within 4 frames).
        # Not for the lift: alone at 4.5 m its jumps are mostly its noise, and holding
        # the prediction through them was worse (development seeds)
        alone = (conf > 0).sum(axis=0) == 1
        robust = np.where(sdk & leapt & ~lost & alone[None], 0.0, robust)
        self.anchored = trusted
        return weights * robust, int(flagged.sum())

    def _broken_bones(self, positions: np.ndarray, margin: np.ndarray) -> np.ndarray:
        """(S, 15) whether each source's bone to a joint is more than ``margin`` (S, 1)
        off its held length: a glitch moves one joint and stretches its bone, a movement
        keeps it. False where no length is held or the bone is not seen."""
        if self.body is None:
            return np.zeros(positions.shape[:2], bool)
        seen = np.linalg.norm(positions - positions[:, PARENT_OR_ROOT], axis=-1)
        return np.abs(seen - self.body.lengths) > margin

    def _track_steps(self, observations: list[Observation]) -> np.ndarray:
        """(S, 15) how far each source's joint is from its own constant-velocity track (the
        source's last two observations, from whenever it was last there; the last one
        alone where the joint was missing the frame before); NaN where the source has no
        track of the joint (missing last time, or a new source). Records this frame's
        observations."""
        steps = np.full((len(observations), len(JOINTS)), np.nan)
        for s, obs in enumerate(observations):
            past = self.tracks.get(obs.source, [])
            if past:
                own = _extrapolated(past)
                own = np.where(np.isfinite(own), own, past[-1])
                steps[s] = np.linalg.norm(obs.positions - own, axis=-1)
            self.tracks[obs.source] = [*past[-1:], obs.positions.copy()]
        return steps

    def _visibility(
        self, observations: list[Observation], weights: np.ndarray, seen: np.ndarray | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Scale each source's joint weights by how plainly its camera sees the joint on
        the predicted pose (``seen``, :meth:`_seen`; in place), and return a pseudo
        observation: the prediction, weighted where every source is blind, so such a joint
        follows its own motion instead of the sources' guesses; and that blindness (15,)
        in [0, 1]."""
        prediction = self._prediction()  # None if _check_person just forgot the person
        if seen is None or prediction is None:
            return np.zeros((len(JOINTS), 3)), np.zeros(len(JOINTS)), np.zeros(len(JOINTS))
        weights *= self.config.hidden_weight + (1 - self.config.hidden_weight) * seen
        blind = 1 - np.max(
            np.where(np.stack([o.confidence for o in observations]) > 0, seen, 0.0), axis=0
        )
        return prediction, self.config.w_ik * self.config.blind_weight * blind, blind

    def _angle_prior(
        self, observations: list[Observation], blind: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Per angle, the tie's weight and centre: every angle to its last value
        (``w_theta``), and the angles that place a joint no source sees also to the other
        side's predicted angles, mirrored (``mirror_weight`` × its blindness × how plainly
        the other side is seen). Most exercises move both sides alike, and behind the body
        the sources only guess (side on, the SDK's far leg 16-19 cm off, the lift's 24-32
        cm). "Sees": the fit's visibility (``blind``), except where the SDK says it tracks
        the joint (on real Kinect data it tracks many a joint the geometry calls hidden;
        mirrored there, UI-PRMD's one-sided moves left the raw skeleton 17.5 → 19.6 mm).
        The mirrored angles are taken nearest the limb's own (by whole turns, and either
        Euler triplet of a ball joint): two fits of one pose may lie a turn apart."""
        weight = np.full(self.kinematics.n_params, self.config.w_theta)
        sdk = sdk_observation(observations)
        if sdk is not None:
            blind = blind * (sdk.confidence <= INFERRED_CONFIDENCE)
        if self.theta is None or self.config.mirror_weight <= 0 or not blind.any():
            return weight, self.theta
        bone = self.kinematics.angle_index[:, 0]
        mirror = self.config.mirror_weight * blind[bone] * (1 - blind[MIRROR[bone]])
        paired = self.mirror_partner >= 0
        mirror[~paired] = 0.0
        partner = np.where(paired, self.mirror_partner, np.arange(len(bone)))
        mirrored = self.mirror_sign * self._predicted_theta()[6:][partner]
        mirrored = wrapped_to(mirrored, self.theta[6:])
        balls = self.ball_angles  # a ball joint's three angles: either triplet, the nearer
        mirrored[balls] = nearest_equivalent_angles(mirrored[balls], self.theta[6:][balls])
        centre = self.theta.copy()
        centre[6:] = (self.config.w_theta * self.theta[6:] + mirror * mirrored) / (
            self.config.w_theta + mirror
        )
        weight[6:] += mirror
        return weight, centre

    def _confidence(self, observations: list[Observation], weights: np.ndarray) -> np.ndarray:
        per_source = np.clip(weights / max(self.config.w_ik, 1e-12), 0, 1)
        return 1 - np.prod(1 - per_source, axis=0)

    def _start(self, observations: list[Observation]) -> None:
        """The person's first frame: a starting pose and a first body."""
        self.theta = self._initial_theta(observations)
        self.calibration.start(observations)

    def _initial_theta(self, observations: list[Observation]) -> np.ndarray:
        best = max(observations, key=lambda o: o.confidence.sum())
        root = best.positions[0] if best.confidence[0] > 0 else np.nanmean(best.positions, axis=0)
        frame = body_frame(best.positions)
        angles = np.zeros((len(JOINTS), 3))
        if frame is not None:
            angles[0] = _euler_from_matrix(frame)
        else:  # facing the sensor: left at −X, forward toward the sensor (−Z)
            angles[0] = (0.0, np.pi, 0.0)
        return self.kinematics.theta_from_angles(np.nan_to_num(root), angles)


def _reorder(obs: Observation, order: np.ndarray) -> Observation:
    """The observation with its joints taken in ``order`` (positions, confidence, rays)."""
    rays = None if obs.rays is None else obs.rays[order]
    ray_confidence = None if obs.ray_confidence is None else obs.ray_confidence[order]
    return replace(
        obs,
        positions=obs.positions[order],
        confidence=obs.confidence[order],
        rays=rays,
        ray_confidence=ray_confidence,
    )


def _as_sequence(fused: list[FusedSkeleton], fps: float, metadata: dict) -> SkeletonSequence:
    return SkeletonSequence(
        fps,
        KINEFIT15,
        np.stack([f.positions for f in fused]),
        np.stack([f.confidence for f in fused]),
        {**metadata, "fused": True},
    )


def _fuse_frames(
    frames: list[list[Observation]],
    timestamps: np.ndarray,
    indices: np.ndarray,
    config: FusionConfig | None,
    batch: bool,
) -> list[FusedSkeleton]:
    """One causal Fuser over the frames in order, or (``batch``) the whole-recording fusion
    of :func:`pipeline.fusion_batch.fuse_batch`."""
    if batch:
        from pipeline.fusion_batch import fuse_batch  # it builds on this module's Fuser

        return fuse_batch(frames, timestamps, indices, config)
    fuser = Fuser(config)
    return [
        fuser.step_observations(obs, float(t), int(i))
        for obs, t, i in zip(frames, timestamps, indices, strict=True)
    ]


def fuse_recording(
    recording: Recording,
    config: FusionConfig | None = None,
    *,
    sources: Literal["both", "kinect", "camera"] = "both",
    batch: bool = False,
) -> SkeletonSequence:
    """Fusion of a session recording: as the live worker would (causal), or with
    ``batch`` using the whole recording (:mod:`pipeline.fusion_batch`)."""
    frames, timestamps, indices = [], [], []
    for frame in recording.frames():
        observations = []
        if sources in ("both", "kinect"):
            observations.append(kinect_observation(frame))
        if sources in ("both", "camera"):
            observations.append(lift_observation(frame))
        frames.append([o for o in observations if o is not None])
        timestamps.append(frame.timestamp)
        indices.append(frame.index)
    fused = _fuse_frames(frames, np.array(timestamps), np.array(indices), config, batch)
    return _as_sequence(fused, recording.fps, recording.metadata)


def fuse_observed(
    frames: list[list[Observation]],
    timestamps: np.ndarray,
    fps: float,
    config: FusionConfig | None = None,
    *,
    batch: bool = False,
    metadata: dict | None = None,
) -> SkeletonSequence:
    """Fusion of observations made frame by frame elsewhere (e.g. a RealSense recording's,
    by :func:`pipeline.pose2d.frames.observations_of`); ``batch`` as in
    :func:`fuse_recording`."""
    indices = np.arange(len(frames))
    fused = _fuse_frames(frames, np.asarray(timestamps, dtype=np.float64), indices, config, batch)
    return _as_sequence(fused, fps, metadata or {})


def fuse_sequence(
    seq: SkeletonSequence, config: FusionConfig | None = None, *, batch: bool = False
) -> SkeletonSequence:
    """Run one skeleton source through the kinematic fit: the fuser as a filter (rigid,
    calibrated bones; glitches down-weighted; missing frames bridged); ``batch`` as in
    :func:`fuse_recording`."""
    canonical = seq.to_kinefit15()
    frames = [
        [Observation(KINECT, p, c)]
        for p, c in zip(canonical.positions, canonical.confidence, strict=True)
    ]
    timestamps = np.arange(len(frames)) / seq.fps
    return fuse_observed(frames, timestamps, seq.fps, config, batch=batch,
                         metadata=canonical.metadata)  # fmt: skip
