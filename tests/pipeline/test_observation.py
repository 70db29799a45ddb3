"""Observations from a simulated frame: the SDK skeleton and the depth lift as kinefit15,
and the body frame both the fuser and the body calibration read."""

from dataclasses import replace

import numpy as np
import pytest

from pipeline.observation import (
    KINECT,
    LIFT,
    body_frame,
    eye_of,
    kinect_observation,
    lift_observation,
    sdk_observation,
)
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession


@pytest.fixture(scope="module")
def sim_frame():
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=8, distance=2.5))
    return next(iter(session.frames()))


def test_both_sources_give_the_person_in_the_depth_frame(sim_frame):
    kinect, lift = kinect_observation(sim_frame.frame), lift_observation(sim_frame.frame)
    assert kinect.source == KINECT and lift.source == LIFT
    for obs in (kinect, lift):
        assert obs.positions.shape == (15, 3) and obs.confidence.shape == (15,)
        seen = obs.confidence > 0
        error = np.linalg.norm(obs.positions[seen] - sim_frame.truth[seen], axis=1)
        assert seen.sum() >= 12 and np.median(error) < 0.06
    assert np.linalg.norm(eye_of(lift)) > 0.01  # the colour camera sits beside the depth one
    assert np.array_equal(eye_of(kinect), np.zeros(3))
    assert sdk_observation([lift, kinect]) is kinect and sdk_observation([lift]) is None


def test_a_frame_without_a_source_gives_no_observation(sim_frame):
    assert kinect_observation(replace(sim_frame.frame, skeleton=None)) is None
    assert lift_observation(replace(sim_frame.frame, depth=None)) is None
    assert lift_observation(replace(sim_frame.frame, keypoints=None)) is None


def test_the_body_frame_is_a_rotation_with_the_persons_axes(sim_frame):
    frame = body_frame(sim_frame.truth)
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-9)
    assert np.linalg.det(frame) > 0.999
    assert frame[1, 1] > 0.9  # up is up (camera space, +Y up)
    assert frame[2, 2] < -0.9  # facing the sensor: forward is toward it (−Z)
    hipless = sim_frame.truth.copy()
    hipless[9] = np.nan
    assert body_frame(hipless) is None
