"""The simulated body and its motion: determinism, rigid bones, reps, every exercise/error."""

from dataclasses import replace

import numpy as np
import pytest

from pipeline.sim.body import K25, BodyShape
from pipeline.sim.exercises import EXERCISES, PAPER_EXERCISES
from pipeline.sim.motion import SessionSpec, generate_motion
from pipeline.skeleton import KINECT_V2_25, bone_lengths, joint_index


def _k15(points):
    return KINECT_V2_25.to_kinefit15(points, np.ones(points.shape[:2]))[0]


def test_same_spec_same_motion_other_seed_other_motion():
    spec = SessionSpec(exercise="deep_squat", reps=3, seed=7)
    a, b = generate_motion(spec), generate_motion(spec)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.reps, b.reps)
    c = generate_motion(SessionSpec(exercise="deep_squat", reps=3, seed=8))
    assert a.points.shape != c.points.shape or not np.allclose(a.points, c.points)


@pytest.mark.parametrize("exercise", sorted(EXERCISES))
def test_bones_keep_their_length_in_every_exercise(exercise):
    motion = generate_motion(SessionSpec(exercise=exercise, reps=2, seed=1, walk_in=True))
    lengths = bone_lengths(_k15(motion.points))
    assert np.isfinite(lengths).all()
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-9)


def test_height_scales_the_body_and_seed_draws_it_in_range():
    tall = generate_motion(SessionSpec(reps=1, height=1.95))
    short = generate_motion(SessionSpec(reps=1, height=1.50))
    top = lambda m: m.points[0, K25["head"], 1]  # noqa: E731
    assert top(tall) / top(short) == pytest.approx(1.95 / 1.50, rel=0.01)
    heights = [SessionSpec(seed=s).body().height for s in range(40)]
    assert min(heights) >= 1.50 and max(heights) <= 1.95
    with pytest.raises(ValueError):
        BodyShape(height=2.5)


def test_feet_stay_on_the_floor_and_planted():
    motion = generate_motion(SessionSpec(exercise="deep_squat", reps=3, seed=2))
    ankles = motion.points[:, [K25["ankle_left"], K25["ankle_right"]]]
    height = motion.shape.lengths["ankle_height"]
    np.testing.assert_allclose(ankles[..., 1].min(axis=1), height, atol=1e-9)
    mean_xz = ankles[..., [0, 2]].mean(axis=1)
    assert np.abs(mean_xz - mean_xz[0]).max() < 1e-9


@pytest.mark.parametrize("walk_in", (False, True))  # walking in turns the body
def test_knees_caving_in_leave_the_feet_where_they_stand(walk_in):
    """The knees go in over planted feet (a fixed valgus slid each foot ~13 cm out)."""
    spec = SessionSpec(exercise="deep_squat", reps=2, seed=7, walk_in=walk_in)
    good = generate_motion(spec)
    bad = generate_motion(replace(spec, form_error="knees_caving"))
    feet = [K25["ankle_left"], K25["ankle_right"]]
    np.testing.assert_allclose(bad.points[:, feet, 0], good.points[:, feet, 0], atol=1e-4)
    np.testing.assert_allclose(bad.points[:, feet], good.points[:, feet], atol=0.005)
    mid = sum(bad.reps[0]) // 2
    knees = [K25["knee_left"], K25["knee_right"]]
    width = [m.points[mid, knees, 0] @ [1.0, -1.0] for m in (bad, good)]
    assert width[1] - width[0] > 0.25  # the knees 17 cm in, each


@pytest.mark.parametrize("exercise", (*PAPER_EXERCISES, "sit_to_stand"))
def test_rep_boundaries_match_the_trajectory(exercise):
    motion = generate_motion(SessionSpec(exercise=exercise, reps=5, seed=3))
    assert motion.reps.shape == (5, 2)
    assert (np.diff(motion.reps.ravel()) > 0).all()
    inside = np.zeros(motion.n_frames, dtype=bool)
    for start, end in motion.reps:
        inside[start : end + 1] = True
        assert motion.phase[start] < 0.02 and motion.phase[end] < 0.02
        assert motion.phase[start : end + 1].max() == pytest.approx(1.0)
    assert (motion.phase[~inside] == 0).all()
    # between reps the body is still; within a rep it moves
    speed = np.linalg.norm(np.diff(_k15(motion.points), axis=0), axis=-1).max(axis=1)
    start, end = motion.reps[0]
    assert speed[start:end].max() > 5 * speed[: start - 30].max()


def test_a_squat_goes_down_and_a_press_goes_up():
    squat = generate_motion(SessionSpec(exercise="deep_squat", reps=1, seed=0))
    base = _k15(squat.points)[:, joint_index("spine_base"), 1]
    start, end = squat.reps[0]
    assert base[start] - base[start:end].min() > 0.35
    press = generate_motion(SessionSpec(exercise="shoulder_press", reps=1, seed=0))
    wrist = _k15(press.points)[:, joint_index("left_hand"), 1]
    head = _k15(press.points)[:, joint_index("head"), 1]
    start, end = press.reps[0]
    assert wrist[start:end].max() > head[start] + 0.2


@pytest.mark.parametrize(
    ("exercise", "error"),
    [(name, e.name) for name, ex in sorted(EXERCISES.items()) for e in ex.form_errors],
)
def test_every_form_error_changes_the_movement(exercise, error):
    base = SessionSpec(exercise=exercise, reps=2, seed=4)
    good = generate_motion(base)
    bad = generate_motion(SessionSpec(exercise=exercise, reps=2, seed=4, form_error=error))
    mild = generate_motion(
        SessionSpec(exercise=exercise, reps=2, seed=4, form_error=error, severity=0.3)
    )
    assert good.points.shape == bad.points.shape  # same timeline, only the pose differs
    diff = lambda m: np.abs(_k15(m.points) - _k15(good.points)).max()  # noqa: E731
    assert diff(bad) > 0.04 and diff(mild) < diff(bad)


def test_unknown_names_and_bad_values_are_refused():
    with pytest.raises(KeyError, match="known: lateral_raise"):
        SessionSpec(exercise="burpee")
    with pytest.raises(KeyError, match="no form error"):
        SessionSpec(exercise="deep_squat", form_error="elbows_flared")
    with pytest.raises(ValueError, match="severity"):
        SessionSpec(severity=2.0)


def test_left_side_mirrors_a_one_sided_movement():
    right = generate_motion(SessionSpec(exercise="standing_shoulder_abduction", reps=1, seed=5))
    left = generate_motion(
        SessionSpec(exercise="standing_shoulder_abduction", reps=1, seed=5, side="left")
    )
    start, end = right.reps[0]
    lift = lambda m, j: _k15(m.points)[start:end, joint_index(j), 1].max()  # noqa: E731
    assert lift(right, "right_hand") > lift(right, "left_hand") + 0.5
    assert lift(left, "left_hand") > lift(left, "right_hand") + 0.5
