"""The body calibration alone: the length estimate's parts, the pelvis shape, holding the
bones and noticing a new person (the fuser's use of it: tests/pipeline/test_fusion.py)."""

import numpy as np
import pytest

from pipeline.body_calibration import (
    NEW_PERSON_FRAMES,
    BodyCalibration,
    observed_lengths,
    pelvis_directions,
    proportional_lengths,
    view_weight,
    weighted_median,
)
from pipeline.kinematics import BodyModel
from pipeline.observation import Observation
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import BONES
from tests.pipeline.numpy_frame import within_last_bit


@pytest.fixture(scope="module")
def truth():
    return SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=6)).truth


def _calibration(**changes) -> BodyCalibration:
    settings = dict(calibration_frames=30, length_window=900, length_update_frames=15)
    return BodyCalibration(**{**settings, "hold_lengths": True, **changes})


def _feed(calibration: BodyCalibration, poses: np.ndarray) -> None:
    """Each pose as a fully confident SDK observation, the fit taken as the body itself."""
    for pose in poses:
        observations = [Observation("kinect", pose, np.ones(15))]
        if calibration.body is None:
            calibration.start(observations)
        calibration.observe(observations, np.ones((1, 15)), pose, lambda obs: 1.0)
        calibration.learn(observations, calibration.body)


def test_proportional_lengths_scale_the_average_body_by_the_weighted_ratio():
    average = BodyModel.average().lengths
    known = np.full(15, np.nan)
    known[[1, 2]] = 1.1 * average[[1, 2]]  # trunk and neck-head 10 % longer
    known[[4, 5]] = 0.8 * average[[4, 5]]  # a short upper arm and forearm
    trunk_trusted = np.where(np.isin(np.arange(15), [1, 2]), 10.0, 1.0)
    np.testing.assert_allclose(proportional_lengths(known, trunk_trusted), 1.1 * average)
    trunk_unseen = np.where(np.isin(np.arange(15), [1, 2]), 0.0, 1.0)
    np.testing.assert_allclose(proportional_lengths(known, trunk_unseen), 0.8 * average)
    np.testing.assert_allclose(proportional_lengths(np.full(15, np.nan)), average)
    chain = 0.95 * (average[1] + average[2])  # spine base to head, trusted above the limbs
    np.testing.assert_allclose(
        proportional_lengths(known, trunk_unseen, (chain, 10.0)), 0.95 * average
    )


def test_observed_lengths_are_the_weighted_median_of_each_bone_over_the_sources(truth):
    """Against the definition, bone by bone: one to three sources, some joints unsure or
    missing (NaN), equal confidences and lengths."""
    rng = np.random.default_rng(4)
    for trial in range(300):
        observations = []
        for _ in range(1 + trial % 3):
            positions = truth[trial % len(truth)] + rng.normal(0, 0.02, (15, 3))
            positions[rng.random(15) < 0.1] = np.nan
            confidence = rng.choice([0.2, 0.5, 0.7, 0.7, 1.0], 15)
            observations.append(Observation("s", positions, confidence))
        if trial % 5 == 0 and len(observations) > 1:  # two sources that agree exactly
            observations[1] = Observation(
                "t", observations[0].positions, observations[0].confidence
            )
        expected = np.full(15, np.nan)
        for parent, child in BONES:
            values, weights = [], []
            for obs in observations:
                c = min(obs.confidence[parent], obs.confidence[child])
                if c >= 0.5:
                    values.append(np.linalg.norm(obs.positions[child] - obs.positions[parent]))
                    weights.append(c)
            if values:
                expected[child] = weighted_median(np.array(values), np.array(weights))
        got = observed_lengths(observations)
        assert within_last_bit(got, expected), (trial, got - expected)


def test_view_weight_favours_bones_square_to_the_camera():
    positions = np.zeros((15, 3))
    positions[:, 2] = 3.0
    positions[4] = (0.0, 0.0, 3.0)
    positions[5] = (0.25, 0.0, 3.0)  # forearm across the view
    positions[7] = (0.0, 0.0, 3.0)
    positions[8] = (0.0, 0.0, 3.25)  # forearm along the view ray
    positions[13] = np.nan
    weight = view_weight(positions)
    assert weight[5] > 0.99 and weight[8] < 0.01
    assert weight[13] == 0.0 and weight[14] == 0.0  # a missing end: no weight


def test_a_guessed_hip_does_not_set_the_pelvis_shape(truth):
    guessed = truth[0].copy()
    guessed[12] += (0.0, -0.15, 0.1)
    confidence = np.ones(15)
    confidence[12] = 0.5  # the SDK's "inferred" far hip
    assert pelvis_directions([Observation("kinect", guessed, confidence)]) is None
    directions = pelvis_directions([Observation("kinect", truth[0], np.ones(15))])
    assert directions is not None and np.isfinite(directions).all()


def test_the_bones_are_held_after_the_window_at_what_was_seen(truth):
    calibration = _calibration()
    _feed(calibration, truth[:29])
    assert not calibration.calibrated and calibration.fit_lengths
    _feed(calibration, truth[29:31])
    assert calibration.calibrated and not calibration.fit_lengths
    assert calibration.samples_wanted  # re-estimates still read the frames
    limbs = [child for _, child in BONES if child not in (1, 2, 3, 6, 9, 12)]  # not the trunk's
    true = {c: np.linalg.norm(truth[0, c] - truth[0, p]) for p, c in BONES if c in limbs}
    held = calibration.body.lengths.copy()
    np.testing.assert_allclose(held[limbs], [true[c] for c in limbs], rtol=0.02)
    _feed(calibration, truth[31:44])
    np.testing.assert_array_equal(calibration.body.lengths, held)  # held until a re-estimate


def test_a_given_body_is_held_from_the_first_frame(truth):
    given = BodyModel.average()
    calibration = _calibration(given=given)
    _feed(calibration, truth[:40])
    assert calibration.body is given and calibration.calibrated
    assert not calibration.person_changed([Observation("kinect", 2 * truth[40], np.ones(15))])


def test_another_person_is_noticed_after_two_seconds_not_at_once(truth):
    calibration = _calibration()
    _feed(calibration, truth[:40])
    bigger = [Observation("kinect", 1.4 * truth[40], np.ones(15))]  # bones 40 % longer
    verdicts = [calibration.person_changed(bigger) for _ in range(NEW_PERSON_FRAMES + 1)]
    assert not any(verdicts[:-1]) and verdicts[-1]
    same = [Observation("kinect", truth[41], np.ones(15))]
    assert not calibration.person_changed(same) and calibration.mismatch_frames == 0
