import numpy as np
import pytest

from pipeline.coach.features import CHANNELS, compute_features, fill_gaps
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import joint_index, mirror_positions


@pytest.fixture(scope="module")
def raise_truth():
    return SimulatedSession(
        SessionSpec(exercise="standing_shoulder_abduction", reps=1, seed=1)
    ).truth


def _rotate_about_y(points, degrees, pivot):
    a = np.radians(degrees)
    rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return (points - pivot) @ rot.T + pivot


def test_features_ignore_where_the_person_stands_and_faces(raise_truth):
    base = compute_features(raise_truth).values
    moved = _rotate_about_y(raise_truth + np.array([0.7, 0.0, 1.2]), 50, np.array([0, 0, 3.0]))
    np.testing.assert_allclose(compute_features(moved).values, base, atol=1e-9)


def test_mirror_features_equal_the_features_of_the_mirrored_body(raise_truth):
    f = compute_features(raise_truth)
    np.testing.assert_allclose(
        f.mirrored().values, compute_features(mirror_positions(raise_truth)).values, atol=1e-12
    )


def test_a_side_raise_shows_in_the_right_channels(raise_truth):
    f = compute_features(raise_truth).values
    up = CHANNELS.index("right_upper_arm_y")
    assert f[:, up].min() < -0.9 and f[:, up].max() > 0.5  # from hanging to overhead
    still = CHANNELS.index("left_upper_arm_y")
    assert np.ptp(f[:, still]) < 0.2


def test_missing_joints_give_nan_only_where_they_matter(raise_truth):
    conf = np.ones(raise_truth.shape[:2])
    conf[10:20, 5] = 0  # left wrist unseen
    f = compute_features(raise_truth, conf).values
    hit = [CHANNELS.index(c) for c in ("left_elbow_angle", "left_forearm_x")]
    assert np.isnan(f[10:20, hit]).all()
    assert np.isfinite(f[10:20, CHANNELS.index("right_elbow_angle")]).all()
    assert np.isfinite(np.delete(f, range(10, 20), axis=0)).all()


def test_short_gaps_are_filled_and_long_ones_kept():
    values = np.tile(np.arange(40.0)[:, None], (1, 3))
    values[3:6, 0] = np.nan  # a joint lost for 3 frames: interpolated
    values[:2, 1] = np.nan  # not yet seen at the start: held at the first seen value
    values[10:30, 2] = np.nan  # lost for 20 frames: stays unseen
    filled = fill_gaps(values, max_frames=15)
    np.testing.assert_allclose(filled[:, 0], np.arange(40.0))
    np.testing.assert_allclose(filled[:2, 1], [2.0, 2.0])
    assert np.isnan(filled[10:30, 2]).all() and np.isfinite(filled[:10, 2]).all()
    assert np.isnan(fill_gaps(np.full((5, 1), np.nan))).all()


def _stance(positions):
    f = compute_features(positions).values
    return f[:, [CHANNELS.index(f"stance_{axis}") for axis in "xz"]]


def test_the_stance_is_in_trunk_lengths_and_tells_feet_apart_from_feet_in_line(raise_truth):
    pivot = raise_truth[:, :1].mean(axis=0)  # any fixed point: scaling about it keeps shape
    np.testing.assert_allclose(
        _stance(pivot + 1.2 * (raise_truth - pivot)), _stance(raise_truth), atol=1e-9
    )  # a person 20 % taller standing the same way
    in_line = raise_truth.copy()
    lf, rf, lh, rh = (joint_index(j) for j in ("left_foot", "right_foot", "left_hip", "right_hip"))
    middle = (in_line[:, lf] + in_line[:, rf]) / 2
    forward = np.cross(in_line[:, lh] - in_line[:, rh], [0.0, 1.0, 0.0])  # hips' left × up
    forward /= np.linalg.norm(forward, axis=1, keepdims=True)
    in_line[:, lf], in_line[:, rf] = middle + 0.3 * forward, middle - 0.3 * forward
    apart, ahead = _stance(raise_truth), _stance(in_line)
    assert np.all(apart[:, 0] > 0.2) and np.all(np.abs(apart[:, 1]) < 0.1)
    assert np.all(np.abs(ahead[:, 0]) < 0.01) and np.all(ahead[:, 1] > 0.5)


def test_a_frame_alone_has_the_features_it_has_in_its_sequence(raise_truth):
    """The live coach computes one frame at a time, the coach's references whole
    sequences: each frame's channels are its own, to the bit, and an empty sequence has
    every channel and no frame."""
    positions = raise_truth[::7].copy()
    positions[3, joint_index("left_hand")] = np.nan
    whole = compute_features(positions).values
    alone = np.concatenate([compute_features(p[None]).values for p in positions])
    np.testing.assert_array_equal(alone, whole, strict=True)
    assert np.isnan(whole[3]).any() and not np.isnan(whole[2]).any()
    assert compute_features(positions[:0]).values.shape == (0, len(CHANNELS))
