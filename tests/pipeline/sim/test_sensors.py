"""The simulated sensors: deterministic, independent, within their documented error ranges,
and consistent with each other's geometry."""

import itertools
from dataclasses import replace

import numpy as np
import pytest

from pipeline.fusion import Fuser
from pipeline.io import read_recording, read_sequence, write_recording
from pipeline.sim.depth import render_ideal
from pipeline.sim.exercises import EXERCISES
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import GAP_SECONDS, SimulatedSession, simulate, stream
from pipeline.skeleton import BONE_NAMES, COCO18, KINECT_V2_25, bone_lengths


@pytest.fixture(scope="module")
def squat():
    return SimulatedSession(SessionSpec(exercise="deep_squat", reps=4, seed=11, distance=2.5))


def _k15(positions, state):
    return KINECT_V2_25.to_kinefit15(positions, (state > 0).astype(float))[0]


def test_same_spec_gives_the_same_recording():
    spec = SessionSpec(exercise="lateral_raise", reps=1, seed=3)
    a, b = simulate(spec, with_depth=False), simulate(spec, with_depth=False)
    for name in ("keypoints", "keypoint_confidence", "skeleton", "skeleton_state", "truth"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    s1, s2 = SimulatedSession(spec), SimulatedSession(spec)
    np.testing.assert_array_equal(s1.depth(17), s2.depth(17))
    assert not np.array_equal(s1.depth(17), s1.depth(18))


def test_projected_truth_lands_on_the_depth_silhouette(squat):
    hits = []
    for i in range(0, squat.n_frames, 25):
        _, label, _ = render_ideal(
            squat.cap_a[i], squat.cap_b[i], squat.radii, squat.rig.depth, squat.scene
        )
        uv = np.rint(squat.rig.depth.project(squat.truth_skeleton[i])).astype(int)
        hits.append(label[uv[:, 1], uv[:, 0]] >= 0)
    assert np.mean(hits) > 0.97


def test_depth_frames_show_the_person_at_the_right_distance(squat):
    depth = squat.depth(0)
    assert depth.dtype == np.uint16 and depth.shape == (424, 512)
    uv = np.rint(squat.rig.depth.project(squat.truth_skeleton[0, 0])).astype(int)
    patch = depth[uv[1] - 2 : uv[1] + 3, uv[0] - 2 : uv[0] + 3].astype(float)
    surface = squat.truth_skeleton[0, 0, 2] - squat.radii[0]
    assert np.median(patch[patch > 0]) / 1000 == pytest.approx(surface, abs=0.03)


def test_kinect_errors_stay_within_the_documented_ranges(squat):
    ok = squat.skeleton_state == 2
    assert ok.mean() > 0.97  # facing the sensor at 2.5 m nearly everything is tracked
    err = np.linalg.norm(squat.skeleton - squat.truth_skeleton, axis=-1)[ok] * 1000
    assert 10 < np.median(err) < 80  # Wang et al.: most joints 50-100 mm off mocap
    est = _k15(squat.skeleton, squat.skeleton_state)
    # robust spread (IQR), as glitches are outliers by design
    iqr = lambda x: np.subtract(*np.nanpercentile(x, [75, 25], axis=0)) / 1.35  # noqa: E731
    spread = [iqr(bone_lengths(est[a : b + 1])) * 1000 for a, b in squat.motion.reps]
    spread = np.nanmedian(spread, axis=0)
    # UI-PRMD: 2-24 mm within a deep-squat rep
    assert (spread > 0.5).all() and (spread < 25).all(), dict(zip(BONE_NAMES, spread, strict=True))
    accel = np.nanmedian(np.linalg.norm(np.diff(est, 2, axis=0), axis=-1), axis=0) * 1000
    assert (accel < 20).all()  # UI-PRMD: 2-17 mm/frame², movement included


def test_detector_errors_stay_within_the_documented_ranges(squat):
    truth_px = squat.rig.color.project(
        squat.rig.depth_to_color(
            __import__("pipeline.sim.detector2d", fromlist=["coco_points"]).coco_points(
                squat.truth_skeleton, squat.motion.shape.height
            )
        )
    )
    seen = squat.keypoint_confidence > 0
    assert seen.mean() > 0.95
    assert np.isnan(squat.keypoints[~seen]).all()
    assert ((squat.keypoint_confidence >= 0) & (squat.keypoint_confidence <= 1)).all()
    height_px = np.nanmedian(truth_px[:, COCO18.joints.index("left_ankle"), 1]) - np.nanmedian(
        truth_px[:, 0, 1]
    )
    err = np.linalg.norm(squat.keypoints - truth_px, axis=-1)[seen] / height_px
    assert 0.002 < np.median(err) < 0.02
    assert np.mean(err < 0.2 * 0.3) > 0.95  # PCK-like: nearly all within 1/5 of a torso


def test_sensor_errors_are_independent(squat):
    kinect_err = (squat.skeleton - squat.truth_skeleton)[:, [6, 10], 0]  # wrists, x
    truth_px = squat.rig.color.project(squat.rig.depth_to_color(squat.truth_skeleton[:, [6, 10]]))
    det_idx = [COCO18.joints.index("left_wrist"), COCO18.joints.index("right_wrist")]
    det_err = squat.keypoints[:, det_idx, 0] - truth_px[..., 0]
    # frame-to-frame changes: slow errors of two independent sensors correlate by chance
    dk, dd = np.diff(kinect_err, axis=0), np.diff(det_err, axis=0)
    ok = np.isfinite(dk) & np.isfinite(dd)
    r = np.corrcoef(dk[ok], dd[ok])[0, 1]
    assert abs(r) < 0.1


def test_turning_away_hides_the_far_side_and_swaps_legs():
    side_on = SimulatedSession(SessionSpec(exercise="lateral_raise", reps=3, seed=2, yaw=80))
    inferred = (side_on.skeleton_state < 2).mean(axis=0)
    far = [KINECT_V2_25.joints.index(n) for n in ("elbow_right", "wrist_right", "knee_right")]
    near = [KINECT_V2_25.joints.index(n) for n in ("elbow_left", "wrist_left", "knee_left")]
    assert inferred[far].mean() > inferred[near].mean() + 0.1
    err = np.linalg.norm(side_on.skeleton - side_on.truth_skeleton, axis=-1) * 1000
    facing = SimulatedSession(SessionSpec(exercise="lateral_raise", reps=3, seed=2, yaw=0))
    err0 = np.linalg.norm(facing.skeleton - facing.truth_skeleton, axis=-1) * 1000
    assert np.nanmean(err) > 1.3 * np.nanmean(err0)


def test_too_near_and_too_far():
    near = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=1, distance=1.0))
    feet = [KINECT_V2_25.joints.index(n) for n in ("foot_left", "foot_right", "head")]
    assert (near.skeleton_state[:, feet] < 2).mean() > 0.5  # out of the field of view
    assert (near.keypoint_confidence == 0).mean() > 0.1
    far = SimulatedSession(SessionSpec(exercise="deep_squat", reps=4, seed=1, distance=4.9))
    lost_frames = (far.skeleton_state == 0).all(axis=1)
    assert 0.01 < lost_frames.mean() < 0.9


def test_recording_round_trip_and_sequence_view(tmp_path):
    rec = simulate(SessionSpec(exercise="hurdle_step", reps=2, seed=5), with_depth=True)
    path = tmp_path / "s.npz"
    write_recording(rec, path)
    back = read_recording(path)
    for name in ("keypoints", "skeleton", "skeleton_state", "depth", "truth", "reps"):
        np.testing.assert_array_equal(getattr(back, name), getattr(rec, name), err_msg=name)
    assert back.metadata == rec.metadata and back.camera.to_dict() == rec.camera.to_dict()
    seq = read_sequence(path)
    assert seq.layout == "kinect_v2_25" and seq.n_frames == rec.n_frames
    assert seq.metadata["exercise"] == "hurdle_step" and len(seq.metadata["reps"]) == 2


def test_stream_matches_the_session_and_loops_on():
    spec = SessionSpec(exercise="lateral_raise", reps=1, seed=9)
    session = SimulatedSession(spec)
    frames = list(stream(spec, with_depth=False))
    assert len(frames) == session.n_frames
    np.testing.assert_array_equal(frames[40].truth, session.truth[40])
    np.testing.assert_array_equal(frames[40].frame.skeleton.positions, session.skeleton[40])
    assert not hasattr(frames[40].frame, "truth")
    gap = round(GAP_SECONDS * spec.fps)
    looped = list(
        itertools.islice(stream(spec, loop=True, with_depth=False), session.n_frames + gap + 5)
    )
    assert [f.frame.index for f in looped] == list(range(session.n_frames + gap + 5))
    timestamps = np.array([f.frame.timestamp for f in looped])
    np.testing.assert_allclose(np.diff(timestamps), 1 / spec.fps)
    # the next person steps in after nobody has been seen for longer than the fuser waits
    nobody = looped[session.n_frames : session.n_frames + gap]
    assert all(f.frame.skeleton is None and f.frame.keypoints is None for f in nobody)
    assert gap / spec.fps > 2.0 and np.isnan(nobody[0].truth).all()
    following = SimulatedSession(replace(spec, seed=spec.seed + 1))
    np.testing.assert_array_equal(looped[session.n_frames + gap].truth, following.truth[0])
    fuser = Fuser()
    fused = [fuser.step(f.frame) for f in looped]
    assert not fused[session.n_frames - 1].calibrating
    assert fused[session.n_frames + gap].calibrating  # the next person's bones are their own


@pytest.mark.parametrize(
    ("exercise", "error"),
    [(name, None) for name in sorted(EXERCISES)]
    + [(name, e.name) for name, ex in sorted(EXERCISES.items()) for e in ex.form_errors],
)
def test_every_exercise_and_form_error_renders(exercise, error):
    session = SimulatedSession(SessionSpec(exercise=exercise, reps=1, seed=6, form_error=error))
    start, end = session.motion.reps[0]
    peak = start + int(np.argmax(session.motion.phase[start:end]))
    _, label, _ = render_ideal(
        session.cap_a[peak], session.cap_b[peak], session.radii, session.rig.depth, session.scene
    )
    assert (label >= 0).sum() > 2000  # the person covers thousands of pixels at 2.5 m
    assert (session.depth(peak) > 0).mean() > 0.3
    assert np.isfinite(session.keypoints[peak]).all(axis=1).mean() > 0.8
