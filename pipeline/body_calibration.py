"""The person's body as the fuser holds it: bone lengths and pelvis shape estimated from
what the sources see, held, re-estimated, and started afresh for a new person.

WHY: the paper fits bone lengths in every frame, so each frame's noise reshapes the body.
Here lengths are fitted with the angles during a calibration window, tied to and then held
at the sources' own estimate; the held lengths are re-estimated every
``length_update_frames`` from a longer window (``length_window``) and stay constant in
between. The estimate (:meth:`BodyCalibration.estimated_lengths`): per source and side,
the weighted median of its confidently seen bones; sides and then sources averaged by their
exposure (share of frames seen, times, for a camera-side source, how squarely the bone
faced the camera, and, for the SDK, its inverse noise scale), so a bone the lift sees
end-on or the SDK sees from far counts less; the trunk's bones lean on the body's
proportions, scaled by the trunk where it is seen and by the spine base to head distance
where it is not (side on). The pelvis shape (hip directions) comes only from observations
that see both hips confidently. The body is re-calibrated when the person changes (the
observed bones a quarter off for two seconds; the fuser also starts afresh when nobody was
seen for two seconds).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable

import numpy as np

from pipeline.frame_kernels import (
    bone_lengths,
    distance,
    source_estimate,
    view_weights,
    weighted_median,
)
from pipeline.kinematics import DEFAULT_REST, PARENT_ARRAY, BodyModel
from pipeline.observation import HIPS, KINECT, Observation, body_frame, sdk_observation
from pipeline.skeleton import BONES, JOINTS, MIRROR, joint_index

MIN_LENGTH_FRAMES = 5  # a source's bone needs this many confident frames to count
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
CHAIN = (joint_index("spine_base"), joint_index("head"))
AVERAGE_CHAIN = float(AVERAGE_LENGTHS[joint_index("spine_shoulder")] + AVERAGE_LENGTHS[CHAIN[1]])
# spine base to head is the trunk plus the neck-head bone, nearly straight (its distance is
# 1.00 of their sum in the simulator, 0.997 in UI-PRMD): of the proportions' spread only the
# neck-head's share of it varies, so it tells the trunk's scale about 3× as precisely
CHAIN_SPREAD = PROPORTION_SPREAD * AVERAGE_LENGTHS[CHAIN[1]] / AVERAGE_CHAIN
NEW_PERSON_RATIO = 0.25  # observed bones this far off the held ones (median) ...
NEW_PERSON_FRAMES = 60  # ... for longer than this: another person

BONE_PARENTS, BONE_CHILDREN = np.array([p for p, _ in BONES]), np.array([c for _, c in BONES])
ChainSample = tuple[float, float, float]  # length, weight, exposure of spine base to head


class SampleWindow:
    """One source's last ``size`` frames of K lengths, their weights and exposures, kept in
    arrays the estimate reads as they are (restacking a window of 900 frames of samples
    every re-estimate cost more than the estimate), each quantity's frames contiguous for
    NumPy's sort."""

    def __init__(self, size: int, width: int) -> None:
        if size < 1:
            raise ValueError(f"a window of samples holds at least one frame, got {size}")
        self.size = size
        self._data = np.empty((3, width, 2 * size))  # room for a window's worth ahead
        self._start = self._end = 0

    def append(
        self, lengths: np.ndarray | float, weights: np.ndarray | float, views: np.ndarray | float
    ) -> None:
        if self._end == self._data.shape[2]:  # full: the window moves to the front
            keep = self.size - 1
            self._data[..., :keep] = self._data[..., self._end - keep : self._end]
            self._start, self._end = 0, keep
        frame = self._data[..., self._end]
        frame[0], frame[1], frame[2] = lengths, weights, views
        self._end += 1
        self._start = max(self._start, self._end - self.size)

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """Per column the weighted median of the seen lengths and its exposure
        (:func:`pipeline.frame_kernels.source_estimate`)."""
        lengths, weights, views = self._data[..., self._start : self._end]
        # NumPy's sort is several times numba's, but a third as fast again with NaN in
        # the way, so the unseen lengths sort last as infinities
        order = np.argsort(np.where(np.isnan(lengths), np.inf, lengths), axis=1)
        return source_estimate(lengths, weights, views, order, MIN_LENGTH_FRAMES)


def view_weight(positions: np.ndarray) -> np.ndarray:
    """(15,) by child joint: how squarely each bone faces a camera at the origin, (1 − cos²)²
    of the angle between the bone and the view ray to its middle (NaN → 0; compiled,
    :func:`pipeline.frame_kernels.view_weights`).

    A camera-side source places a joint precisely across the image (2D keypoints) but
    only roughly along the ray (a surface depth plus a typical radius, the far one of two
    joints often read off the nearer body): a bone seen end-on gets its length from two
    depth errors, a bone square to the view from the precise 2D positions.
    """
    return view_weights(np.asarray(positions, dtype=np.float64), BONE_PARENTS, BONE_CHILDREN)


def _segment_squareness(start: np.ndarray, end: np.ndarray) -> float:
    """:func:`view_weight` of one segment start→end (each (3,)) as NumPy computes it for
    one: in scalar arithmetic, which is Python's floats', its ``**`` libm's ``pow`` (a
    last bit off the compiled square about once in a thousand), so the chain's samples
    keep the bits they had; ~2 µs against NumPy's ~100 for one segment."""
    (s0, s1, s2), (e0, e1, e2) = start.tolist(), end.tolist()
    d0, d1, d2 = e0 - s0, e1 - s1, e2 - s2
    m0, m1, m2 = 0.5 * (s0 + e0), 0.5 * (s1 + e1), 0.5 * (s2 + e2)
    norm = math.sqrt((d0 * d0 + d1 * d1) + d2 * d2) * math.sqrt((m0 * m0 + m1 * m1) + m2 * m2)
    dot = (d0 * m0 + d2 * m2) + d1 * m1  # NumPy's einsum: the first and third, then the second
    if norm == 0.0:  # NumPy's division: 0 / 0 is NaN, x / 0 infinite
        cos = math.nan if dot == 0.0 or math.isnan(dot) else math.copysign(math.inf, dot)
    else:
        cos = dot / norm
    try:
        value = 1 - cos**2
        return 0.0 if math.isnan(value) else value**2
    except OverflowError:  # NumPy's square of a huge value: infinity
        return math.inf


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
    return average * weighted_median(ratios, w)


def observed_lengths(observations: list[Observation], min_confidence: float = 0.5) -> np.ndarray:
    """(15,) confidence-weighted median bone lengths over the observations (NaN if unseen)."""
    if len(observations) == 1:  # the fuser's samples, every frame: no copies
        positions, confidence = observations[0].positions[None], observations[0].confidence[None]
    else:
        positions = np.stack([obs.positions for obs in observations])
        confidence = np.stack([obs.confidence for obs in observations])
    # one compiled kernel for every source: a float32 one's lengths are summed in float64
    positions = np.asarray(positions, dtype=np.float64)
    confidence = np.asarray(confidence, dtype=np.float64)
    return bone_lengths(positions, confidence, min_confidence, BONE_PARENTS, BONE_CHILDREN)


class BodyCalibration:
    """One person's body while the fuser follows them (see the module docstring).

    The fuser starts it on the person's first frame (:meth:`start`), hands it each frame's
    measured observations before the fit (:meth:`observe`) and the fitted body after it
    (:meth:`learn`), and asks it whether the person changed (:meth:`person_changed`).
    """

    def __init__(
        self,
        *,
        calibration_frames: int,
        length_window: int,
        length_update_frames: int,
        hold_lengths: bool,
        given: BodyModel | None = None,
    ) -> None:
        """``given``: the person's shape when it is known beforehand (a recording's own,
        :mod:`pipeline.fusion_batch`): held from the first frame, never re-estimated."""
        self.calibration_frames = calibration_frames
        self.length_window = length_window
        self.length_update_frames = length_update_frames
        self.hold_lengths = hold_lengths
        self.given = given
        # frames of samples kept: the calibration's, or the re-estimates' longer window
        self.sample_frames = calibration_frames
        if hold_lengths and length_update_frames > 0:
            self.sample_frames = max(calibration_frames, length_window)
        self.body: BodyModel | None = None
        self.calibrated = False
        self.calibration_frames_seen = 0
        self.held_frames = 0  # frames since the lengths were last re-estimated
        self.mismatch_frames = 0
        # by source: per frame its bone lengths, their weights and how squarely they were seen
        self.seen_lengths: dict[str, SampleWindow] = {}
        self.seen_chains: dict[str, SampleWindow] = {}  # the same, of CHAIN
        self.pelvis: list[np.ndarray] = []

    @property
    def fit_lengths(self) -> bool:
        """Whether this frame's fit moves the bone lengths (calibrating, or never held)."""
        return not self.calibrated or not self.hold_lengths

    @property
    def samples_wanted(self) -> bool:
        """Whether this frame's bones are worth keeping (for the fit or a re-estimate)."""
        return self.fit_lengths or self.length_update_frames > 0

    def start(self, observations: list[Observation]) -> None:
        """The body of the person's first frame: its seen bones, the proportions for the
        rest, the pelvis shape where both hips are seen."""
        if self.given is not None:
            self.body, self.calibrated = self.given, True
            return
        lengths = observed_lengths(observations, LENGTH_MIN_CONFIDENCE)
        lengths = np.where(np.isfinite(lengths), lengths, proportional_lengths(lengths))
        rest = DEFAULT_REST.copy()
        pelvis = pelvis_directions(observations)
        if pelvis is not None:
            rest[list(HIPS)] = pelvis
        self.body = BodyModel(lengths, rest)
        self.calibration_frames_seen, self.pelvis = 0, []
        self.seen_lengths, self.seen_chains = {}, {}
        self.calibrated = False

    def observe(
        self,
        observations: list[Observation],
        weights: np.ndarray,
        geometry: np.ndarray,
        noise_scale: Callable[[Observation], float],
    ) -> None:
        """Keep each source's confidently seen bone lengths, the fit's trust in them (the
        weaker end's weight, ``weights`` (S, 15)) and how much each source's steady bias is
        to be trusted: for a camera-side source how squarely the bone faced the camera
        (:func:`view_weight` on ``geometry``, the SDK's skeleton, else the last fused pose:
        a bone the lift shortens along the ray looks square to the view in the lift
        itself), for the SDK the inverse of its ``noise_scale`` (its joint placement
        degrades with distance like its depth)."""
        for obs, w in zip(observations, weights, strict=True):
            bone_weight = np.minimum(w, w[PARENT_ARRAY])
            bone_weight[0] = 0.0
            sdk_view = 1.0 / noise_scale(obs) if obs.source == KINECT else None
            view = view_weight(geometry) if sdk_view is None else np.full(len(JOINTS), sdk_view)
            lengths = observed_lengths([obs], LENGTH_MIN_CONFIDENCE)
            if obs.source not in self.seen_lengths:
                self.seen_lengths[obs.source] = SampleWindow(self.sample_frames, len(JOINTS))
                self.seen_chains[obs.source] = SampleWindow(self.sample_frames, 1)
            self.seen_lengths[obs.source].append(lengths, bone_weight * view, view)
            self.seen_chains[obs.source].append(*_chain_sample(obs, w, geometry, sdk_view))

    def estimated_lengths(self) -> np.ndarray:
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
            median, share = samples.estimate()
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
        :meth:`estimated_lengths`, the sources averaged by exposure."""
        total = exposure = 0.0
        for samples in self.seen_chains.values():
            median, share = samples.estimate()
            total += float(median[0] * share[0])
            exposure += float(share[0])
        return (total / exposure if exposure > 0 else np.nan), exposure

    def session_body(self) -> BodyModel:
        """The body as estimated from every sample kept so far (lengths over the whole
        ``length_window``, pelvis shape over all its confident views)."""
        rest = self.body.rest.copy()
        if self.pelvis:
            rest[list(HIPS)] = _symmetric_pelvis(self.pelvis)
        return BodyModel(self.estimated_lengths(), rest)

    def learn(self, observations: list[Observation], fitted: BodyModel) -> None:
        """After a frame's fit: while calibrating, take the fitted body and, at the window's
        end, hold the estimate; once held, re-estimate every ``length_update_frames``."""
        if self.given is not None:
            return
        if not self.hold_lengths:
            self.body = fitted
            return
        pelvis = pelvis_directions(observations)
        if pelvis is not None:  # kept for a whole-session body (session_body)
            self.pelvis.append(pelvis)
            del self.pelvis[: -max(self.length_window, self.calibration_frames)]
        if self.calibrated:
            self.held_frames += 1
            if 0 < self.length_update_frames <= self.held_frames:
                self.body = self.body.with_lengths(self.estimated_lengths())
                self.held_frames = 0
            return
        self.calibration_frames_seen += 1
        self.body = fitted
        if self.calibration_frames_seen >= self.calibration_frames:
            self.body, self.calibrated = self.session_body(), True

    def person_changed(self, observations: list[Observation]) -> bool:
        """Whether a held body no longer fits what is seen (bones a quarter off, for two
        seconds): a new person. Generous, because one source alone misjudges bones in some
        poses (a lifted thigh pointing at the camera looks short)."""
        if not self.calibrated or self.body is None or self.given is not None:
            return False
        seen = observed_lengths(observations)
        ok = np.isfinite(seen) & (self.body.lengths > 0)
        if ok.sum() < 6:
            return False
        # statistics.median: np.median's value for numbers, in a ninth of its time
        ratio = statistics.median(np.abs(seen[ok] / self.body.lengths[ok] - 1).tolist())
        self.mismatch_frames = self.mismatch_frames + 1 if ratio > NEW_PERSON_RATIO else 0
        return self.mismatch_frames > NEW_PERSON_FRAMES


def pelvis_directions(observations: list[Observation]) -> np.ndarray | None:
    """Hip directions (2, 3) in the body frame, from the most confident observation that
    sees both hips and the spine base confidently: a guessed far hip (the SDK's "inferred",
    the lift's hip read off the near thigh) would set a pelvis shape that then holds the far
    hip 10-20 cm off for the whole session."""
    for obs in sorted(observations, key=lambda o: -o.confidence[list(HIPS)].min()):
        if min(obs.confidence[list(HIPS)].min(), obs.confidence[0]) < LENGTH_MIN_CONFIDENCE:
            continue
        frame = body_frame(obs.positions)
        if frame is None:
            continue
        offsets = obs.positions[list(HIPS)] - obs.positions[0]
        local = offsets @ frame
        return local / np.linalg.norm(local, axis=1, keepdims=True)
    return None


def measuring_geometry(observations: list[Observation], last_pose: np.ndarray | None) -> np.ndarray:
    """The pose that judges how squarely a camera-side source saw each bone: the SDK's
    skeleton, else the last fused pose, else the first observation."""
    kinect = sdk_observation(observations)
    if kinect is not None:
        return kinect.positions
    return last_pose if last_pose is not None else observations[0].positions


def _chain_sample(
    obs: Observation, weights: np.ndarray, geometry: np.ndarray, sdk_view: float | None
) -> ChainSample:
    """The spine base to head distance as a bone sample (length, weight, exposure): side
    on the SDK only guesses the spine shoulder and the lift reads it off the far shoulder,
    so no trunk bone is seen, while both ends of this one still are."""
    base, head = CHAIN
    if min(obs.confidence[base], obs.confidence[head]) < LENGTH_MIN_CONFIDENCE:
        return np.nan, 0.0, 0.0
    view = _segment_squareness(geometry[base], geometry[head]) if sdk_view is None else sdk_view
    length = distance(*np.asarray(obs.positions[list(CHAIN)], dtype=np.float64))
    return length, min(weights[base], weights[head]) * view, view


def _symmetric_pelvis(samples: list[np.ndarray]) -> np.ndarray:
    """(2, 3) unit hip directions: the median of the samples, made left-right symmetric."""
    median = np.median(samples, axis=0)
    median = 0.5 * (median + median[::-1] * np.array([-1.0, 1.0, 1.0]))
    return median / np.linalg.norm(median, axis=1, keepdims=True)
