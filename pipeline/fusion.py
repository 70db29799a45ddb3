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
  fit, not after ``outlier_frames``;
- **calibrated bones**: lengths are fitted with the angles during a calibration window
  (paper: in every frame), tied to and then held at the sources' own estimate; the held
  lengths are re-estimated every ``length_update_frames`` from a longer window
  (``length_window``) and stay constant in between. The estimate: per source and side,
  the weighted median of its confidently seen bones; sides and then sources averaged by
  their exposure (share of frames seen, times, for a camera-side source, how squarely
  the bone faced the camera, and, for the SDK, its inverse noise scale), so a bone the
  lift sees end-on or the SDK sees from far counts less; the trunk's bones lean on the
  body's proportions, scaled by the trunk where it is seen and by the spine base to head
  distance where it is not (side on). The pelvis shape (hip
  directions) comes only from observations that see both hips confidently. The body is
  re-calibrated when the person changes (the observed bones a quarter off for two
  seconds, or nobody seen for two seconds);
- **weighted alignment** of Po onto Pk over all shared joints, smoothed over time
  (:mod:`pipeline.align`), into a frame halfway between the sources.
The fuser never raises on missing or NaN input: a frame without observations is bridged by
the prediction for up to ``hold_s`` seconds with decaying confidence, then reported
missing. The fuser is causal (what a live worker needs); a recording can instead be fused
as a whole (``batch=True``, :mod:`pipeline.fusion_batch`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from pipeline.align import root_xy_offset, weighted_offset
from pipeline.energy import FrameEnergy
from pipeline.frame import Frame
from pipeline.io.recording import Recording
from pipeline.kinematics import (
    DEFAULT_REST,
    PARENT_ARRAY,
    BodyModel,
    Kinematics,
    ball_joint_angles,
    mirrored_angles,
)
from pipeline.lift import kinect_style_spine, lift_keypoints
from pipeline.lm import LMSettings
from pipeline.rotations import nearest_equivalent_angles, wrapped_to
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import BONES, JOINTS, KINEFIT15, MIRROR, get_layout, joint_index
from pipeline.visibility import visibility

KINECT, LIFT = "kinect", "lift"
HIPS = (joint_index("left_hip"), joint_index("right_hip"))
SPINE = (joint_index("spine_base"), joint_index("spine_shoulder"))
MIN_LENGTH_FRAMES = 5  # a source's bone needs this many confident frames to count
INFERRED_CONFIDENCE = 0.5  # the SDK's "inferred" tracking state (pipeline.io.kinect_export)
LENGTH_MIN_CONFIDENCE = 0.6  # above the SDK's "inferred" (0.5): a guessed joint's bone lies
# bone lengths: each source misplaces a joint along its bone by a steady few centimetres
# (the SDK by 50-100 mm against motion capture, ../shared/SENSORS.md; what differs between
# the two ends is smaller); the bones hung on the trunk (head, girdle, pelvis) keep their
# proportion to the trunk within about 7 % across people and datasets (UI-PRMD subjects
# 1-5, the KIMORE sample), while the Kinect's limbs against its trunk differ by 10-25 %
SOURCE_BIAS_M = 0.02
PROPORTION_SPREAD = 0.07
LIMB_PROPORTION_SPREAD = 0.2  # a limb's, for the scale only: the limbs keep what was seen
TRUNK_NAMES = ("spine_shoulder", "head", "left_shoulder", "right_shoulder", "left_hip", "right_hip")
TRUNK_BONES = np.isin(np.arange(len(JOINTS)), [joint_index(j) for j in TRUNK_NAMES])
"""By child joint: the trunk and the bones hung on it, which lean on the proportions."""
AVERAGE_LENGTHS = BodyModel.average().lengths  # the proportions, at the average's height
LIMB_PAIRS = tuple(
    np.array([joint_index(f"{side}_{j}") for side in ("left", "right") for j in limb])
    for limb in (("shoulder", "elbow", "hand"), ("hip", "knee", "foot"))
)
"""Both sides of the arms and of the legs: what a detector swaps, a whole limb pair at once."""
SWAP_RATIO = 0.5  # swapped: the other side's prediction at most this share as far ...
SWAP_MIN_M = 0.1  # ... and the joints' own this far on average (no swap within noise)
CHAIN = (joint_index("spine_base"), joint_index("head"))
AVERAGE_CHAIN = float(AVERAGE_LENGTHS[joint_index("spine_shoulder")] + AVERAGE_LENGTHS[CHAIN[1]])
# spine base to head is the trunk plus the neck-head bone, nearly straight (its distance is
# 1.00 of their sum in the simulator, 0.997 in UI-PRMD): of the proportions' spread only the
# neck-head's share of it varies, so it tells the trunk's scale about 3× as precisely
CHAIN_SPREAD = PROPORTION_SPREAD * AVERAGE_LENGTHS[CHAIN[1]] / AVERAGE_CHAIN


@dataclass(frozen=True)
class Observation:
    """One source's kinefit15 skeleton in the depth camera's frame."""

    source: str
    positions: np.ndarray  # (15, 3) metres, NaN where missing
    confidence: np.ndarray  # (15,) in [0, 1]
    eye: np.ndarray | None = None  # the source camera's centre (3,); None: the depth camera's
    rays: np.ndarray | None = None  # (15, 3) unit view rays of joints seen without a position
    ray_confidence: np.ndarray | None = None  # (15,) their confidence; 0 where no ray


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


def kinect_observation(frame: Frame) -> Observation | None:
    """The frame's sensor skeleton as a kinefit15 observation (None if absent)."""
    skeleton = frame.skeleton
    if skeleton is None:
        return None
    positions, confidence = get_layout(skeleton.layout).to_kinefit15(
        skeleton.positions[None].astype(np.float64), skeleton.confidence[None]
    )
    return Observation(KINECT, positions[0], confidence[0])


def lift_observation(frame: Frame) -> Observation | None:
    """The frame's 2D keypoints lifted through its depth image, in the depth frame."""
    if frame.keypoints is None or frame.depth is None:
        return None
    kp = frame.keypoints
    pixels, confidence = get_layout(kp.layout).to_kinefit15(
        kp.pixels[None].astype(np.float64), kp.confidence[None].astype(np.float64)
    )
    lifted = lift_keypoints(pixels[0], confidence[0], frame.depth, frame.camera)
    positions, confidence = kinect_style_spine(
        frame.camera.color_to_depth(lifted.positions), lifted.confidence
    )
    rays, ray_confidence = None, None
    if lifted.rays is not None:  # directions: the extrinsic's rotation only
        rays = lifted.rays @ frame.camera.T_color_depth[:3, :3]
        ray_confidence = np.where(np.isin(np.arange(len(JOINTS)), SPINE), 0.0,
                                  lifted.ray_confidence)  # fmt: skip
    eye = frame.camera.color_to_depth(np.zeros(3))
    return Observation(LIFT, positions, confidence, eye, rays, ray_confidence)


def _sdk_observation(observations: list[Observation]) -> Observation | None:
    """The SDK skeleton among a frame's observations, if there is one."""
    return next((o for o in observations if o.source == KINECT), None)


def _extrapolated(track: list[np.ndarray]) -> np.ndarray | None:
    """The next positions of a track at constant velocity (from its last two), its last
    positions when it has one, None when it is empty."""
    if len(track) >= 2:
        return 2 * track[-1] - track[-2]
    return track[-1] if track else None


def _eye(obs: Observation) -> np.ndarray:
    return np.zeros(3) if obs.eye is None else np.asarray(obs.eye, dtype=np.float64)


def _body_frame(positions: np.ndarray) -> np.ndarray | None:
    """Rotation (3, 3) whose columns are the person's left, up and forward axes, from the
    hips and spine of an observed skeleton; None when they are not seen."""
    left = positions[HIPS[0]] - positions[HIPS[1]]
    up = positions[SPINE[1]] - positions[SPINE[0]]
    if not (np.isfinite(left).all() and np.isfinite(up).all()):
        return None
    left = left / (np.linalg.norm(left) + 1e-12)
    up = up - left * (left @ up)
    up = up / (np.linalg.norm(up) + 1e-12)
    return np.stack([left, up, np.cross(left, up)], axis=1)


def _euler_from_matrix(rot: np.ndarray) -> np.ndarray:
    """(α, β, γ) with rot = Rz(γ)·Ry(β)·Rx(α)."""
    beta = -np.arcsin(np.clip(rot[2, 0], -1.0, 1.0))
    return np.array([np.arctan2(rot[2, 1], rot[2, 2]), beta, np.arctan2(rot[1, 0], rot[0, 0])])


def _weighted_median(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    cumulative = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def view_weight(positions: np.ndarray) -> np.ndarray:
    """(15,) by child joint: how squarely each bone faces a camera at the origin, 1 − cos²
    of the angle between the bone and the view ray to its middle (NaN → 0).

    A camera-side source places a joint precisely across the image (2D keypoints) but
    only roughly along the ray (a surface depth plus a typical radius, the far one of two
    joints often read off the nearer body): a bone seen end-on gets its length from two
    depth errors, a bone square to the view from the precise 2D positions.
    """
    out = np.zeros(len(JOINTS))
    parents, children = np.array([p for p, _ in BONES]), np.array([c for _, c in BONES])
    out[children] = _squareness(positions[parents], positions[children])
    return out


def _squareness(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """(N,) (1 − cos²)² of the angle between each segment start→end (N, 3) and the view
    ray from the origin to its middle; 0 where an end is missing."""
    segment, middle = end - start, 0.5 * (start + end)
    norm = np.linalg.norm(segment, axis=-1) * np.linalg.norm(middle, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.einsum("...i,...i->...", segment, middle) / norm
    return np.nan_to_num(1 - cos**2, nan=0.0) ** 2


def proportional_lengths(
    lengths: np.ndarray,
    weights: np.ndarray | None = None,
    chain: tuple[float, float] | None = None,
) -> np.ndarray:
    """(15,) the average body's lengths scaled to the person by the weighted median ratio
    of the bones known (finite, weight > 0) to the average's, and of the spine-base-to-head
    distance ``chain`` = (length, weight) to the average's; the average body if none is
    known."""
    average = AVERAGE_LENGTHS
    known = np.isfinite(lengths) & (average > 0)
    if weights is not None:
        known &= weights > 0
    ratios = lengths[known] / average[known]
    w = np.ones(known.sum()) if weights is None else weights[known]
    if chain is not None and np.isfinite(chain[0]) and chain[1] > 0:
        ratios, w = np.append(ratios, chain[0] / AVERAGE_CHAIN), np.append(w, chain[1])
    if not len(ratios):
        return average
    return average * _weighted_median(ratios, w)


def observed_lengths(observations: list[Observation], min_confidence: float = 0.5) -> np.ndarray:
    """(15,) confidence-weighted median bone lengths over the observations (NaN if unseen)."""
    out = np.full(len(JOINTS), np.nan)
    for parent, child in BONES:
        values, weights = [], []
        for obs in observations:
            c = min(obs.confidence[parent], obs.confidence[child])
            if c >= min_confidence:
                values.append(np.linalg.norm(obs.positions[child] - obs.positions[parent]))
                weights.append(c)
        if values:
            out[child] = _weighted_median(np.array(values), np.array(weights))
    return out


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
        self.body: BodyModel | None = None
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
        self.tracks: dict[str, list[np.ndarray]] = {}  # by source: its last two observations
        self.anchored = np.zeros(len(JOINTS), bool)  # last frame a source saw it, agreeing

        self.calibration_frames_seen = 0
        self.held_frames = 0  # frames since the lengths were last re-estimated
        # by source: per frame its bone lengths, their weights and how squarely they were seen
        self.seen_lengths: dict[str, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
        self.seen_chains: dict[str, list[tuple[float, float, float]]] = {}  # the same, of CHAIN
        self.pelvis: list[np.ndarray] = []
        self.calibrated = False
        self.mismatch_frames = 0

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
        self._check_person(observations)
        if self.body is None:
            self._start(observations)
        measured = observations  # what the bone estimate may read: no ray-placed joints
        observations = self._on_rays(observations)
        weights, outliers = self._weights(observations, dt)
        prior, prior_weight, blind = self._visibility(observations, weights, seen)
        w_theta, theta_prior = self._angle_prior(observations, blind)
        fit_lengths = not self.calibrated or not self.config.hold_lengths
        if fit_lengths or self.config.length_update_frames > 0:
            self._observe_lengths(measured, weights)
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
            length_prior=self._estimated_lengths() if fit_lengths else None,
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
        self._learn_body(observations, body)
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
        confidence = np.nan_to_num(np.array(obs.confidence, dtype=np.float64))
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
            order = np.arange(len(JOINTS))
            for pair in LIMB_PAIRS:
                seen = pair[
                    (obs.confidence[pair] > 0) & self.anchored[pair] & self.anchored[MIRROR[pair]]
                ]
                if not len(seen):
                    continue
                weight = obs.confidence[seen]
                own = np.linalg.norm(positions[seen] - prediction[seen], axis=1)
                other = np.linalg.norm(positions[seen] - prediction[MIRROR[seen]], axis=1)
                if (
                    weight @ other < SWAP_RATIO * (weight @ own)
                    and np.average(own, weights=weight) > SWAP_MIN_M
                ):
                    order[pair] = MIRROR[pair]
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
        kinect = _sdk_observation(observations)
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
        kinect = _sdk_observation(observations)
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
            eye = _eye(obs) + self.shifts.get(obs.source, np.zeros(3))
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
        return visibility(prediction, np.stack([_eye(o) for o in observations]))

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
        sdk = _sdk_observation(observations)
        out = []
        for s, obs in enumerate(observations):
            if obs.source == KINECT:
                out.append(obs)
                continue
            eye = _eye(obs)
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
        z = np.nanmedian(obs.positions[:, 2]) if np.isfinite(obs.positions[:, 2]).any() else 0
        ratio = max(float(z) / self.config.reference_distance_m, 1.0)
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
        if self.config.confidence_weighting:
            sdk = np.array([o.source == KINECT for o in observations])[:, None]
            guessed = sdk & (conf > 0) & (conf <= INFERRED_CONFIDENCE)
            weights = np.where(guessed, self.config.w_ik * self.config.inferred_weight, weights)
        if self.config.distance_noise:
            weights = weights / np.array([self._noise_scale(o) ** 2 for o in observations])[:, None]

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
        jumped[:] = flagged & (self._left_track(observations) | ((streak > 1) & jumped))
        steady = flagged & ~jumped
        trusted = ((conf > 0) & ~flagged).sum(axis=0) > 0
        lost = ((streak > self.config.outlier_frames) | steady) & ~trusted[None]
        robust = np.where(lost, 1.0, robust)
        self.anchored = trusted
        return weights * robust, int(flagged.sum())

    def _left_track(self, observations: list[Observation]) -> np.ndarray:
        """(S, 15) whether each source's joint is further than ``robust_scale_m`` from its
        own constant-velocity track (the source's last two observations, from whenever it
        was last there; the last one alone where the joint was missing the frame before);
        True where the source has no track of the joint (missing last time, or a new
        source). Records this frame's observations."""
        left = np.ones((len(observations), len(JOINTS)), bool)
        for s, obs in enumerate(observations):
            past = self.tracks.get(obs.source, [])
            if past:
                own = _extrapolated(past)
                own = np.where(np.isfinite(own), own, past[-1])
                step = np.linalg.norm(obs.positions - own, axis=-1)
                left[s] = ~(step <= self.config.robust_scale_m)  # NaN: no track
            self.tracks[obs.source] = [*past[-1:], obs.positions.copy()]
        return left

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
        sdk = _sdk_observation(observations)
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

    # ---- the person's body ---------------------------------------------------------
    def _observe_lengths(self, observations: list[Observation], weights: np.ndarray) -> None:
        """Keep each source's confidently seen bone lengths, the fit's trust in them (the
        weaker end's weight) and how much each source's steady bias is to be trusted: for a
        camera-side source how squarely the bone faced the camera (:func:`view_weight`,
        judged on the SDK's skeleton, else the last fused pose: a bone the lift shortens
        along the ray looks square to the view in the lift itself), for the SDK the inverse
        of its noise scale (its joint placement degrades with distance like its depth), for
        :meth:`_estimated_lengths`."""
        window = self.config.calibration_frames
        if self.config.hold_lengths and self.config.length_update_frames > 0:
            window = max(window, self.config.length_window)
        kinect = _sdk_observation(observations)
        geometry = kinect.positions if kinect is not None else None
        if geometry is None:
            geometry = self.history[-1] if self.history else observations[0].positions
        for obs, w in zip(observations, weights, strict=True):
            bone_weight = np.minimum(w, w[PARENT_ARRAY])
            bone_weight[0] = 0.0
            if obs.source == KINECT:  # its placement errors grow with its depth noise
                view = np.full(len(JOINTS), 1.0 / self._noise_scale(obs))
            else:
                view = view_weight(geometry)
            samples = self.seen_lengths.setdefault(obs.source, [])
            lengths = observed_lengths([obs], LENGTH_MIN_CONFIDENCE)
            samples.append((lengths, bone_weight * view, view))
            del samples[:-window]
            chains = self.seen_chains.setdefault(obs.source, [])
            chains.append(self._chain_sample(obs, w, geometry))
            del chains[:-window]

    def _chain_sample(
        self, obs: Observation, weights: np.ndarray, geometry: np.ndarray
    ) -> tuple[float, float, float]:
        """The spine base to head distance as a bone sample (length, weight, exposure):
        side on the SDK only guesses the spine shoulder and the lift reads it off the far
        shoulder, so no trunk bone is seen, while both ends of this one still are."""
        base, head = CHAIN
        if min(obs.confidence[base], obs.confidence[head]) < LENGTH_MIN_CONFIDENCE:
            return np.nan, 0.0, 0.0
        if obs.source == KINECT:
            view = 1.0 / self._noise_scale(obs)
        else:
            view = float(_squareness(geometry[base], geometry[head]))
        length = float(np.linalg.norm(obs.positions[head] - obs.positions[base]))
        return length, min(weights[base], weights[head]) * view, view

    def _estimated_lengths(self) -> np.ndarray:
        """(15,) the person's bone lengths from what the sources saw so far.

        Per source and side, the weighted median over the window of its confidently seen
        lengths (robust to glitches and to a far limb's guessed joints). Over a long window
        what is left is each source's steady bias (the SDK puts each joint too far up or
        down its limb for a whole session, one hip differently from the other; the lift
        reads a far joint off the nearer body, so bones along the view ray come out short),
        and that bias is what the weights must judge, not the noise: each estimate counts by
        its exposure, the share of frames it was seen times how squarely (for a camera-side
        source) or its inverse noise scale (for the SDK). Left and right (independent biases
        of one symmetric body) are averaged by exposure, then the sources by theirs.

        For the trunk's bones that estimate is then combined with the average body's
        proportions scaled to the person (:func:`proportional_lengths`), each by its
        precision: the seen length's is its exposure over the sources' steady bias as a
        share of the bone (``SOURCE_BIAS_M``: a few centimetres are most of a pelvis bone),
        the proportions' how much people and datasets differ (``PROPORTION_SPREAD``). The
        scale is read off every seen bone, each weighted by how precisely its ratio to the
        average tells it: the trunk's bones when they are seen, else the spine base to head
        distance (``CHAIN``, side on: the trunk plus the neck-head bone), the limbs (whose
        proportion to the trunk differs by 10-25 % between people, datasets and the SDK's
        placement, ``LIMB_PROPORTION_SPREAD``; the trunk is 0.41 of an arm plus a leg in
        UI-PRMD, 0.37 in the average body, 0.33 in the simulator's) only when neither is
        seen. The limbs themselves keep what was seen; a bone nobody saw takes the
        proportions (before, it kept whatever the first frame's guesses made of it: a
        side-on girdle, seen only as the SDK's "inferred" spine shoulder, held at twice its
        length).
        """
        total, exposure = np.zeros(len(JOINTS)), np.zeros(len(JOINTS))
        for samples in self.seen_lengths.values():
            median, share = _source_estimate(
                *(np.array(column) for column in zip(*samples, strict=True))
            )
            sides = share + share[MIRROR]
            symmetric = (median * share + median[MIRROR] * share[MIRROR]) / np.maximum(sides, 1e-12)
            total += symmetric * sides
            exposure += sides
        if not (exposure > 0).any():
            return self.body.lengths
        estimate = np.where(exposure > 0, total / np.maximum(exposure, 1e-12), 0.0)
        measured = exposure * (AVERAGE_LENGTHS / SOURCE_BIAS_M) ** 2
        # each bone's ratio to the average tells the scale within its proportions' spread
        # and its measurement's: the trunk's bones when seen, else spine base to head, else
        # the limbs
        spread = np.where(TRUNK_BONES, PROPORTION_SPREAD, LIMB_PROPORTION_SPREAD)
        scale_weight = 1.0 / (spread**2 + 1.0 / np.maximum(measured, 1e-12))
        chain, chain_exposure = self._chain_estimate()
        chain_measured = chain_exposure * (AVERAGE_CHAIN / SOURCE_BIAS_M) ** 2
        chain_weight = 1.0 / (CHAIN_SPREAD**2 + 1.0 / max(chain_measured, 1e-12))
        prior = proportional_lengths(
            estimate,
            np.where(measured > 0, scale_weight, 0.0),
            (chain, chain_weight if chain_measured > 0 else 0.0),
        )
        proportional = np.where(TRUNK_BONES, 1.0 / PROPORTION_SPREAD**2, 1e-9)
        return (estimate * measured + prior * proportional) / (measured + proportional)

    def _chain_estimate(self) -> tuple[float, float]:
        """The spine base to head distance and its exposure, per source as for a bone in
        :meth:`_estimated_lengths`, the sources averaged by exposure."""
        total = exposure = 0.0
        for samples in self.seen_chains.values():
            median, share = _source_estimate(*np.array(samples, dtype=np.float64).T[..., None])
            total += float(median[0] * share[0])
            exposure += float(share[0])
        return (total / exposure if exposure > 0 else np.nan), exposure

    def session_body(self) -> BodyModel:
        """The body as estimated from every sample kept so far (lengths over the whole
        ``length_window``, pelvis shape over all its confident views)."""
        rest = self.body.rest.copy()
        if self.pelvis:
            rest[list(HIPS)] = _symmetric_pelvis(self.pelvis)
        return BodyModel(self._estimated_lengths(), rest)

    def _start(self, observations: list[Observation]) -> None:
        self.theta = self._initial_theta(observations)
        if self.given_body is not None:
            self.body, self.calibrated = self.given_body, True
            return
        lengths = observed_lengths(observations, LENGTH_MIN_CONFIDENCE)
        lengths = np.where(np.isfinite(lengths), lengths, proportional_lengths(lengths))
        rest = DEFAULT_REST.copy()
        pelvis = self._pelvis_directions(observations)
        if pelvis is not None:
            rest[list(HIPS)] = pelvis
        self.body = BodyModel(lengths, rest)
        self.calibration_frames_seen, self.pelvis = 0, []
        self.seen_lengths, self.seen_chains = {}, {}
        self.calibrated = False

    def _initial_theta(self, observations: list[Observation]) -> np.ndarray:
        best = max(observations, key=lambda o: o.confidence.sum())
        root = best.positions[0] if best.confidence[0] > 0 else np.nanmean(best.positions, axis=0)
        frame = _body_frame(best.positions)
        angles = np.zeros((len(JOINTS), 3))
        if frame is not None:
            angles[0] = _euler_from_matrix(frame)
        else:  # facing the sensor: left at −X, forward toward the sensor (−Z)
            angles[0] = (0.0, np.pi, 0.0)
        return self.kinematics.theta_from_angles(np.nan_to_num(root), angles)

    @staticmethod
    def _pelvis_directions(observations: list[Observation]) -> np.ndarray | None:
        """Hip directions (2, 3) in the body frame, from the most confident observation
        that sees both hips and the spine base confidently: a guessed far hip (the SDK's
        "inferred", the lift's hip read off the near thigh) would set a pelvis shape that
        then holds the far hip 10-20 cm off for the whole session."""
        for obs in sorted(observations, key=lambda o: -o.confidence[list(HIPS)].min()):
            frame = _body_frame(obs.positions)
            seen = min(obs.confidence[list(HIPS)].min(), obs.confidence[0])
            if frame is None or seen < LENGTH_MIN_CONFIDENCE:
                continue
            offsets = obs.positions[list(HIPS)] - obs.positions[0]
            local = offsets @ frame
            return local / np.linalg.norm(local, axis=1, keepdims=True)
        return None

    def _learn_body(self, observations: list[Observation], body: BodyModel) -> None:
        if self.given_body is not None:
            return
        if not self.config.hold_lengths:
            self.body = body
            return
        pelvis = self._pelvis_directions(observations)
        if pelvis is not None:  # kept for a whole-session body (session_body)
            self.pelvis.append(pelvis)
            del self.pelvis[: -max(self.config.length_window, self.config.calibration_frames)]
        if self.calibrated:
            self.held_frames += 1
            if 0 < self.config.length_update_frames <= self.held_frames:
                self.body = self.body.with_lengths(self._estimated_lengths())
                self.held_frames = 0
            return
        self.calibration_frames_seen += 1
        self.body = body
        if self.calibration_frames_seen >= self.config.calibration_frames:
            rest = body.rest.copy()
            if self.pelvis:
                rest[list(HIPS)] = _symmetric_pelvis(self.pelvis)
            self.body = BodyModel(self._estimated_lengths(), rest)
            self.calibrated = True

    def _check_person(self, observations: list[Observation]) -> None:
        """A held body that no longer fits what is seen (bones a quarter off, for two
        seconds) means a new person. Generous, because one source alone misjudges bones in
        some poses (a lifted thigh pointing at the camera looks short)."""
        if not self.calibrated or self.body is None or self.given_body is not None:
            return
        seen = observed_lengths(observations)
        ok = np.isfinite(seen) & (self.body.lengths > 0)
        if ok.sum() < 6:
            return
        ratio = np.median(np.abs(seen[ok] / self.body.lengths[ok] - 1))
        self.mismatch_frames = self.mismatch_frames + 1 if ratio > 0.25 else 0
        if self.mismatch_frames > 60:
            self.reset()


def _source_estimate(
    lengths: np.ndarray, weights: np.ndarray, views: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One source's samples (frames, K) of K lengths, their weights and exposures → per
    column the weighted median of the seen ones and its exposure (the mean over frames of
    seen × exposure); both 0 for a column seen in fewer than ``MIN_LENGTH_FRAMES``."""
    weights = np.where(np.isfinite(lengths), weights, 0.0)
    seen = weights > 0
    ok = (seen.sum(axis=0) >= min(MIN_LENGTH_FRAMES, len(lengths))) & seen.any(axis=0)
    median = np.zeros(lengths.shape[1])
    for j in np.flatnonzero(ok):
        median[j] = _weighted_median(lengths[seen[:, j], j], weights[seen[:, j], j])
    return median, np.where(ok, (seen * views).mean(axis=0), 0.0)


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


def _symmetric_pelvis(samples: list[np.ndarray]) -> np.ndarray:
    """(2, 3) unit hip directions: the median of the samples, made left-right symmetric."""
    median = np.median(samples, axis=0)
    median = 0.5 * (median + median[::-1] * np.array([-1.0, 1.0, 1.0]))
    return median / np.linalg.norm(median, axis=1, keepdims=True)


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
    n = len(frames)
    fused = _fuse_frames(frames, np.arange(n) / seq.fps, np.arange(n), config, batch)
    return _as_sequence(fused, seq.fps, canonical.metadata)
