"""The fuser on simulator sessions (ground truth) and on broken input."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.energy import FrameEnergy
from pipeline.fusion import Fuser, FusionConfig, fuse_recording, fuse_sequence
from pipeline.fusion_batch import fuse_batch
from pipeline.kinematics import BodyModel, Kinematics
from pipeline.observation import (
    INFERRED_CONFIDENCE,
    Observation,
    kinect_observation,
    lift_observation,
)
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import MIRROR, bone_lengths, joint_index


@pytest.fixture(scope="module")
def session():
    return SimulatedSession(SessionSpec(exercise="shoulder_press", reps=2, seed=4))


@pytest.fixture(scope="module")
def observations(session):
    frames = [sim.frame for sim in session.frames()]
    return frames, [(kinect_observation(f), lift_observation(f)) for f in frames]


def _run(config, frames, observations, use=(0, 1)):
    fuser = Fuser(config)
    return fuser, [
        fuser.step_observations([obs[u] for u in use], f.timestamp, f.index)
        for f, obs in zip(frames, observations, strict=True)
    ]


def _mpjpe(positions, truth):
    return float(np.nanmean(np.linalg.norm(positions - truth, axis=-1)))


def test_fusion_beats_both_raw_sources(session, observations):
    frames, obs = observations
    _, fused = _run(FusionConfig(), frames, obs)
    fused_err = _mpjpe(np.stack([f.positions for f in fused]), session.truth)
    kinect_err = _mpjpe(np.stack([o[0].positions for o in obs]), session.truth)
    lift_err = _mpjpe(np.stack([o[1].positions for o in obs]), session.truth)
    assert fused_err < 0.9 * min(kinect_err, lift_err)


def test_bones_are_held_after_calibration(observations):
    frames, obs = observations
    fuser, fused = _run(FusionConfig(length_update_frames=0), frames, obs)
    assert fused[0].calibrating and not fused[-1].calibrating
    held = np.stack([f.positions for f in fused[fuser.config.calibration_frames + 1 :]])
    lengths = bone_lengths(held)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-9)
    left, right = fuser.body.lengths[[4, 5, 10, 11]], fuser.body.lengths[[7, 8, 13, 14]]
    np.testing.assert_allclose(left, right)  # symmetric


def test_held_bones_change_only_at_re_estimates_and_little(observations):
    frames, obs = observations
    fuser, fused = _run(FusionConfig(), frames, obs)
    start, every = fuser.config.calibration_frames, fuser.config.length_update_frames
    lengths = np.stack([f.lengths for f in fused[start:]])
    steps = np.abs(np.diff(lengths, axis=0)).max(axis=1)
    changed = np.flatnonzero(steps > 1e-12) + 1  # frame offsets from the calibration's end
    assert changed.size > 0 and (changed % every == 0).all()
    assert np.abs(lengths[every:] - lengths[-1]).max() < 0.02  # settles: within 2 cm
    np.testing.assert_allclose(
        fuser.body.lengths[[4, 5, 10, 11]], fuser.body.lengths[[7, 8, 13, 14]]
    )


def test_lengths_are_re_estimated_from_the_longer_window(session):
    """A forearm seen 30 % long during the calibration second, right afterwards: the held
    length follows the longer window; without re-estimates it keeps the first second's
    (halved by the other, true forearm and pulled a little toward the body's proportions)."""
    truth = session.truth[:150]
    seen = truth.copy()
    forearm = seen[:30, 5] - seen[:30, 4]
    seen[:30, 5] = seen[:30, 4] + 1.3 * forearm
    true_forearm = np.median(bone_lengths(truth)[:, 4])
    final = {}
    for every in (0, 15):
        fuser = Fuser(FusionConfig(length_update_frames=every))
        for i in range(150):
            fuser.step_observations([Observation("kinect", seen[i], np.ones(15))], i / 30, i)
        final[every] = fuser.body.lengths[5] / true_forearm
    assert abs(final[15] - 1) < 0.05
    assert final[0] > 1.08 and final[0] - 1 > 2 * abs(final[15] - 1)


def test_a_bone_seen_only_as_a_guess_takes_the_bodys_proportions(session):
    """The SDK guesses the spine shoulder 15 cm off for a whole session (side on, it is
    "inferred"): the girdle bones are never seen confidently, so they come from the body's
    proportions, not from the first frame's guess (before: 2× their length, for good). No
    trunk bone is seen either, and the simulated body's limbs are 5-10 % longer against its
    trunk than the average body's: scaled by them the trunk was held 8 % long; the spine
    base and head, still seen, give the trunk plus the neck-head bone."""
    truth = session.truth[:120]
    seen = truth.copy()
    seen[:, 1] += np.array([0.15, 0.0, 0.0])
    confidence = np.ones(15)
    confidence[1] = 0.5  # inferred
    fuser = Fuser()
    for i in range(len(seen)):
        fuser.step_observations([Observation("kinect", seen[i], confidence)], i / 30, i)
    true_lengths = np.median(bone_lengths(truth), axis=0)
    guessed = np.median(bone_lengths(seen), axis=0)
    girdle = [2, 5]  # spine_shoulder-left_shoulder, spine_shoulder-right_shoulder
    held = fuser.body.lengths[[3, 6]]  # by child joint: the shoulders
    assert np.all(np.abs(held / true_lengths[girdle] - 1) < 0.1)
    assert np.all(np.abs(guessed[girdle] / true_lengths[girdle] - 1) > 0.3)
    assert abs(fuser.body.lengths[1] / true_lengths[0] - 1) < 0.03  # the trunk
    assert abs(fuser.body.lengths[2] / true_lengths[1] - 1) < 0.05  # the neck-head bone


@pytest.mark.parametrize("unswap", [True, False])
def test_a_source_with_its_arms_swapped_does_not_take_the_fit_along(session, unswap):
    """For a second the camera-side source has left and right arms exchanged, confidently
    (a 2D model in a side view), while the SDK only guesses them 20 cm off. Rejected as
    outliers at first, the swapped arms were taken as re-acquired after eight frames and
    the fit followed them; exchanged back, they are what they should be."""
    truth = session.truth[:100]
    arms = [
        joint_index(f"{s}_{j}") for s in ("left", "right") for j in ("shoulder", "elbow", "hand")
    ]
    swap = np.zeros(len(truth), bool)
    swap[40:70] = True
    lift = truth.copy()
    lift[np.ix_(swap, arms)] = truth[:, MIRROR][np.ix_(swap, arms)]
    sdk = truth.copy()
    sdk_confidence = np.ones((len(truth), 15))
    sdk[np.ix_(swap, arms)] += (0.0, 0.0, 0.2)
    sdk_confidence[np.ix_(swap, arms)] = 0.5  # inferred
    fuser = Fuser(FusionConfig(visibility=False, unswap=unswap))
    hands = [joint_index("left_hand"), joint_index("right_hand")]
    errors = []
    for i in range(len(truth)):
        observations = [
            Observation("kinect", sdk[i], sdk_confidence[i]),
            Observation("lift", lift[i], np.full(15, 0.9)),
        ]
        fused = fuser.step_observations(observations, i / 30, i)
        errors.append(np.linalg.norm(fused.positions[hands] - truth[i, hands], axis=1).max())
    worst = max(errors[40:70])
    if unswap:
        assert worst < 0.06
    else:  # the old behaviour, so the test shows the rule is what holds the fit
        assert worst > 0.2


def test_a_short_bone_leans_on_the_proportions_a_long_one_on_what_is_seen(session):
    """Both hips and both thighs seen 25 % long all session: a steady bias of a few
    centimetres is most of a pelvis bone but little of a thigh, so the held hips move
    most of the way back to the body's proportions and the thighs mostly keep what was
    seen."""
    truth = session.truth[:120]
    seen = truth.copy()
    for hip, knee in ((9, 10), (12, 13)):
        hip_offset = seen[:, hip] - seen[:, 0]
        seen[:, hip] = seen[:, 0] + 1.25 * hip_offset
        seen[:, knee] = seen[:, hip] + 1.25 * (truth[:, knee] - truth[:, hip])
        seen[:, knee + 1] = seen[:, knee] + truth[:, knee + 1] - truth[:, knee]
    fuser = Fuser()
    for i in range(len(seen)):
        fuser.step_observations([Observation("kinect", seen[i], np.ones(15))], i / 30, i)
    true_lengths = np.median(bone_lengths(truth), axis=0)
    hips = fuser.body.lengths[[9, 12]] / true_lengths[[8, 11]]
    thighs = fuser.body.lengths[[10, 13]] / true_lengths[[9, 12]]
    assert np.all(hips < 1.12) and np.all(thighs > 1.15)


@pytest.mark.parametrize("use", [(0,), (1,)])
def test_either_source_alone_works(session, observations, use):
    frames, obs = observations
    _, fused = _run(FusionConfig(), frames, obs, use)
    positions = np.stack([f.positions for f in fused])
    assert np.isfinite(positions).all()
    assert _mpjpe(positions, session.truth) < 0.06


def test_paper_mode_runs_and_fits_bones_every_frame(observations):
    frames, obs = observations
    _, fused = _run(FusionConfig.paper(), frames[:60], obs[:60])
    lengths = bone_lengths(np.stack([f.positions for f in fused]))
    assert np.isfinite(lengths).all() and lengths[30:].std(axis=0).max() > 1e-4


def test_nan_and_missing_input_never_raise(session):
    fuser = Fuser()
    rng = np.random.default_rng(0)
    truth = session.truth
    for i in range(120):
        positions = truth[i] + rng.normal(scale=0.01, size=(15, 3))
        confidence = np.ones(15)
        positions[rng.uniform(size=15) < 0.3] = np.nan
        confidence[rng.uniform(size=15) < 0.1] = np.nan
        if i % 17 == 0:
            positions[:] = np.inf
        observations = [] if i % 23 == 0 else [Observation("kinect", positions, confidence)]
        result = fuser.step_observations(observations, i / 30, i)
        assert result.positions.shape == (15, 3)
    assert np.isfinite(result.positions).all()
    # nobody for a while: bridged for hold_s, then reported missing
    held = fuser.step_observations([], 120 / 30 + 0.1, 121)
    assert np.isfinite(held.positions).all() and (held.confidence < 0.5).all()
    gone = fuser.step_observations([], 120 / 30 + 1.0, 122)
    assert np.isnan(gone.positions).all() and (gone.confidence == 0).all()


def test_a_new_person_is_recalibrated(session):
    fuser = Fuser()
    for i in range(60):
        fuser.step_observations([Observation("kinect", session.truth[i], np.ones(15))], i / 30, i)
    first = fuser.body.lengths.copy()
    bigger = session.truth * 1.4  # a much larger person (scaled about the camera)
    for i in range(60, 200):
        fuser.step_observations([Observation("kinect", bigger[i], np.ones(15))], i / 30, i)
    assert np.median(fuser.body.lengths[1:] / first[1:]) > 1.3


def test_energy_normal_equations_match_the_stacked_form():
    kin, body = Kinematics(), BodyModel.average()
    rng = np.random.default_rng(2)
    theta = rng.normal(scale=0.3, size=kin.n_params)
    theta[:3] = (0, 0, 2.5)
    p = kin.forward(theta, body).positions
    observed = np.stack([p + rng.normal(scale=0.02, size=p.shape) for _ in range(2)])
    energy = FrameEnergy(
        kin, body, observed, rng.uniform(0.2, 1, (2, 15)), p + 0.01, p - 0.01, 1 / 30, 1e-4, 1e-8,
        fit_lengths=True, w_theta=1e-2, theta_prior=theta, w_length=200.0,
        length_prior=body.lengths * 1.05,
    )  # fmt: skip
    x = energy.pack(theta) + rng.normal(scale=0.01, size=kin.n_params + 14)
    cost, state = energy.evaluate(x)
    a, g = energy.normal(x, state)
    f, jac = energy.residuals(x), energy.jacobian(x)
    assert cost == pytest.approx(0.5 * f @ f)
    np.testing.assert_allclose(jac.T @ jac, a, atol=1e-10)
    np.testing.assert_allclose(jac.T @ f, g, atol=1e-10)
    numeric = np.array(
        [
            (energy.evaluate(x + d)[0] - energy.evaluate(x - d)[0]) / 2e-7
            for d in np.eye(len(x)) * 1e-7
        ]
    )
    np.testing.assert_allclose(g, numeric, atol=1e-7)


def test_batch_functions(session):
    rec = session.recording(with_depth=True)
    fused = fuse_recording(rec, sources="kinect")
    assert fused.layout == "kinefit15" and fused.n_frames == rec.n_frames
    filtered = fuse_sequence(rec.sensor_sequence())
    assert filtered.metadata["fused"] and np.isfinite(filtered.positions).all()
    batch = fuse_sequence(rec.sensor_sequence(), batch=True)
    assert batch.positions.shape == filtered.positions.shape
    assert np.isfinite(batch.positions).all()


def test_the_batch_path_is_no_worse_than_streaming_and_keeps_its_gaps(session, observations):
    """Over a recording with a 1 s gap (nobody seen: bridged, then missing, then a fresh
    calibration), the batch path has the streaming fuser's shape and missing frames, its
    bones are the session's own from the first frame, and its error is lower."""
    frames, obs = observations
    gap = range(200, 230)
    pairs = [[] if i in gap else [o for o in pair if o is not None] for i, pair in enumerate(obs)]
    timestamps = np.array([f.timestamp for f in frames])
    indices = np.array([f.index for f in frames])
    fuser = Fuser()
    streamed = [
        fuser.step_observations(p, t, i) for p, t, i in zip(pairs, timestamps, indices, strict=True)
    ]
    batch = fuse_batch(pairs, timestamps, indices)
    stream_pos = np.stack([f.positions for f in streamed])
    batch_pos = np.stack([f.positions for f in batch])
    assert batch_pos.shape == stream_pos.shape
    np.testing.assert_array_equal(np.isnan(batch_pos), np.isnan(stream_pos))
    assert np.isnan(stream_pos).any()  # the gap outlasted the bridge
    assert [f.index for f in batch] == list(indices)
    before = np.arange(len(frames)) < gap.start
    first_person = bone_lengths(batch_pos[before])
    assert np.ptp(first_person, axis=0).max() < 1e-6  # held from the first frame
    seen = ~np.isnan(stream_pos).any(axis=(1, 2))
    assert _mpjpe(batch_pos[seen], session.truth[seen]) < _mpjpe(
        stream_pos[seen], session.truth[seen]
    )


def _two_sources(kinect, lift, frames=120):
    """Fused positions (frames, 15, 3) of two fully confident sources."""
    fuser = Fuser()
    fused = [
        fuser.step_observations(
            [
                Observation("kinect", kinect[i], np.ones(15)),
                Observation("lift", lift[i], np.ones(15)),
            ],
            i / 30,
            i,
        )
        for i in range(frames)
    ]
    return np.stack([f.positions for f in fused])


def test_a_guessed_joint_does_not_spoil_the_held_bones(session):
    truth = session.truth[:60]
    guessed = truth.copy()
    guessed[:, 12] += (0.0, -0.15, 0.1)  # the SDK's inferred far hip, well off
    confidence = np.ones(15)
    confidence[12] = 0.5  # "inferred"
    fuser = Fuser()
    for i in range(60):
        fuser.step_observations([Observation("kinect", guessed[i], confidence)], i / 30, i)
    true_pelvis = bone_lengths(truth[0])[[8, 11]]
    np.testing.assert_allclose(fuser.body.lengths[[9, 12]], true_pelvis, rtol=0.1)


def test_a_joint_only_one_source_gets_wrong_stays_down_weighted(session):
    truth = session.truth
    lift = truth.copy()
    ray = truth[40:, 6] / np.linalg.norm(truth[40:, 6], axis=-1, keepdims=True)
    lift[40:, 6] -= 0.25 * ray  # lifted onto the occluding chest (its keypoint, the ray, is right)
    fused = _two_sources(truth, lift)
    assert np.linalg.norm(fused[-20:, 6] - truth[100:120, 6], axis=-1).max() < 0.05


def test_a_steady_lone_source_is_followed_when_the_fit_runs_off_a_jump_is_not():
    """At 4.5 m (observations weigh little against the motion terms) the SDK drops out and
    the lift alone sees a fast shoulder press, exactly: the extrapolated hand ran 31 cm off
    it, and the lift, "far" from the fit, was down-weighted for ``outlier_frames``. It
    never left its own track, so it is followed at once; a jump off it (a 25 cm glitch of
    4 frames) still is not."""
    truth = SimulatedSession(
        SessionSpec(exercise="shoulder_press", reps=2, seed=4, distance=4.5)
    ).truth[:100]
    lift = truth.copy()
    lift[95:99, 8] += (0.25, 0.0, 0.0)
    fuser = Fuser()
    fused = []
    for i in range(len(truth)):
        sources = [Observation("lift", lift[i], np.ones(15))]
        if i < 60:
            sources.insert(0, Observation("kinect", truth[i], np.ones(15)))
        fused.append(fuser.step_observations(sources, i / 30, i).positions)
    error = np.linalg.norm(np.array(fused) - truth, axis=-1)
    assert error[60:95].max() < 0.1
    assert error[95:99, 8].max() < 0.12  # under half the glitch


def test_a_glitch_of_the_one_source_that_sees_a_joint_is_not_followed():
    """At 1.5 m the feet are at the colour image's bottom edge, so the SDK alone reports
    them, and it reports a glitch (a foot 26 cm off for 8 frames) as tracked. Cauchy-
    weighted, the lone glitch still pulled the fit a little each frame, the prediction
    followed, and within 4 frames the fused foot was 19 cm off: a jump off the SDK's own
    track that stretches the bone is now not heeded at all while it lasts."""
    spec = SessionSpec(exercise="deadlift", reps=1, seed=1, distance=1.5)
    truth = SimulatedSession(spec).truth[:120]
    foot = joint_index("left_foot")
    kinect = truth.copy()
    kinect[76:84, foot] += (0.08, -0.08, -0.23)  # the shank 10 cm longer
    unseen_foot = np.ones(15)
    unseen_foot[foot] = 0.0
    fuser = Fuser()
    fused = []
    for i in range(len(truth)):
        sources = [
            Observation("kinect", kinect[i], np.ones(15)),
            Observation("lift", truth[i], unseen_foot),
        ]
        fused.append(fuser.step_observations(sources, i / 30, i).positions)
    error = np.linalg.norm(np.array(fused)[:, foot] - truth[:, foot], axis=-1)
    assert error[76:90].max() < 0.05


def test_motion_terms_keep_their_balance_with_the_observations_far_away():
    """The observations weigh less far away (their noise grows); the motion terms follow
    the least noisy source's weight, so a fast press seen exactly from 4.5 m lags less than
    with fixed ωS, ωD, and the energy's ωS to observation-weight ratio is the 2.5 m one."""
    ratios, lag = {}, {}
    for distance, scaled in ((2.5, True), (4.5, True), (4.5, False)):
        truth = SimulatedSession(
            SessionSpec(exercise="shoulder_press", reps=2, seed=4, distance=distance)
        ).truth
        fuser = Fuser(FusionConfig(distance_motion=scaled))
        fused = []
        for i in range(len(truth)):
            sources = [Observation(s, truth[i], np.ones(15)) for s in ("kinect", "lift")]
            fused.append(fuser.step_observations(sources, i / 30, i).positions)
        energy = fuser.last_problem[0]
        ratios[distance, scaled] = energy.w_s / energy.weights[:2].max()
        hands = np.linalg.norm(np.array(fused)[40:] - truth[40:], axis=-1)[:, [8, 11]]
        lag[distance, scaled] = hands.max()
    np.testing.assert_allclose(ratios[4.5, True], ratios[2.5, True], rtol=1e-9)
    assert ratios[4.5, False] > 3 * ratios[4.5, True]
    assert lag[4.5, True] < 0.85 * lag[4.5, False]


def test_the_common_frame_lies_between_the_sources(session):
    truth = session.truth[:90]
    kinect_offset, lift_offset = np.array([0.02, 0.0, 0.0]), np.array([0.0, 0.0, -0.03])
    fused = _two_sources(truth + kinect_offset, truth + lift_offset, frames=90)
    offset = (fused[60:] - truth[60:]).mean(axis=(0, 1))
    np.testing.assert_allclose(offset, 0.5 * (kinect_offset + lift_offset), atol=3e-3)


def test_a_joint_lifted_onto_its_occluder_is_put_back_behind_it(session):
    """At yaw the far shoulder's keypoint is right but its depth is the chest's, and the SDK
    only guesses the joint: moved along its ray to the fit's depth, the lift's ray places it."""
    truth = session.truth[:120]
    ray = truth[:, 6] / np.linalg.norm(truth[:, 6], axis=-1, keepdims=True)
    lift = truth.copy()
    lift[:, 6] -= 0.25 * ray
    kinect = truth.copy()
    kinect[:, 6] += (0.12, 0.0, 0.0)  # the SDK's guess, off for as long as it is hidden
    kinect_conf = np.ones(15)
    kinect_conf[6] = 0.5
    error = {}
    for margin in (0.1, np.inf):
        fuser = Fuser(FusionConfig(occluder_margin_m=margin))
        fused = np.stack(
            [
                fuser.step_observations(
                    [
                        Observation("kinect", kinect[i], kinect_conf),
                        Observation("lift", lift[i], np.full(15, 0.9)),
                    ],
                    i / 30,
                    i,
                ).positions
                for i in range(120)
            ]
        )
        error[margin] = np.linalg.norm(fused[60:, 6] - truth[60:, 6], axis=-1).mean()
    assert error[0.1] < 0.04
    assert error[0.1] < 0.5 * error[np.inf]


@pytest.mark.parametrize("sdk_confidence", [1.0, 0.5])
def test_a_lifted_joint_the_sdk_tracks_alike_is_not_moved_behind_a_fit_gone_deep(
    session, sdk_confidence
):
    """The fit's left hip 13 cm too deep, both sources where the hip is: the lifted hip is
    not taken for one read off an occluder while the SDK tracks it there too (two agreeing
    sources outvote the fit); against an SDK that only guesses it, it is."""
    truth = session.truth[0]
    deep = truth.copy()
    deep[9] += 0.13 * truth[9] / np.linalg.norm(truth[9])
    fuser = Fuser()
    fuser.history = [deep, deep]
    confidence = np.ones(15)
    confidence[9] = sdk_confidence
    kinect = Observation("kinect", truth, confidence)
    lift = Observation("lift", truth + 0.01, np.ones(15))
    moved = fuser._behind_occluders([kinect, lift], None)[1].positions[9]
    if sdk_confidence > INFERRED_CONFIDENCE:
        np.testing.assert_allclose(moved, lift.positions[9])
    else:
        assert np.linalg.norm(moved - deep[9]) < 0.02


def test_a_keypoint_without_depth_constrains_the_fit_across_its_ray(session):
    """Beyond the depth camera's range a joint has a 2D keypoint but no depth, and the SDK
    only guesses it: placed on its view ray at the predicted depth, the keypoint pulls the
    fit to the right direction from the camera; without it the guess wins."""
    truth = session.truth[:120]
    eye = np.array([0.052, 0.0, 0.0])
    kinect = truth.copy()
    kinect[:, 8] += (0.12, 0.05, 0.0)
    kinect_conf = np.ones(15)
    kinect_conf[8] = 0.5
    lift_conf = np.full(15, 0.9)
    lift_conf[8] = 0.0
    rays = (truth - eye) / np.linalg.norm(truth - eye, axis=-1, keepdims=True)
    ray_conf = np.where(lift_conf > 0, 0.0, 0.9)
    error = {}
    for weight in (0.0, 1.0):
        fuser = Fuser(FusionConfig(ray_weight=weight))
        lift = truth.copy()
        lift[:, 8] = np.nan
        fused = np.stack(
            [
                fuser.step_observations(
                    [
                        Observation("kinect", kinect[i], kinect_conf),
                        Observation("lift", lift[i], lift_conf, eye, rays[i], ray_conf),
                    ],
                    i / 30,
                    i,
                ).positions
                for i in range(120)
            ]
        )
        offset = fused[60:, 8] - truth[60:, 8]
        across = offset - np.einsum("ij,ij->i", offset, rays[60:, 8])[:, None] * rays[60:, 8]
        error[weight] = np.linalg.norm(across, axis=-1).mean()
    assert error[1.0] < 0.5 * error[0.0]


def test_joints_hidden_behind_the_body_weigh_less_and_lean_on_the_prediction(session):
    """Turned side on, the far shoulder is behind the torso for both cameras (judged on the
    fit's own predicted pose): both sources' weights there drop to ``hidden_weight`` and
    the prediction takes over with ``blind_weight``; joints in plain view are untouched."""
    truth = session.truth[:40]
    turn = Rotation.from_euler("y", 85, degrees=True).as_matrix()
    truth = (truth - truth[:, :1]) @ turn.T + truth[:, :1]
    eye = np.array([0.052, 0.0, 0.0])
    fuser = Fuser()
    for i in range(len(truth)):
        observations = [
            Observation("kinect", truth[i], np.ones(15)),
            Observation("lift", truth[i], np.ones(15), eye),
        ]
        fuser.step_observations(observations, i / 30, i)
    prediction = fuser._prediction()
    far = 3 if prediction[3, 2] > prediction[6, 2] else 6
    near = 9 - far
    weights = np.ones((2, 15))
    prior, prior_weight, blind = fuser._visibility(observations, weights, fuser._seen(observations))
    config = fuser.config
    np.testing.assert_allclose(weights[:, far], config.hidden_weight)
    np.testing.assert_allclose(weights[:, near], 1.0)
    assert prior_weight[far] == pytest.approx(config.blind_weight)
    assert prior_weight[near] == 0 and prior_weight[2] == 0  # the head is in view
    np.testing.assert_allclose(prior, prediction)
    assert blind[far] == pytest.approx(1.0) and blind[near] == 0


@pytest.mark.parametrize("mirror_weight", [1e-2, 0.0])
def test_an_arm_no_source_reports_follows_the_other_one_mirrored(mirror_weight):
    """Side on in a lateral raise, neither source reports the far elbow and hand: with the
    mirror tie they follow the near arm (both arms raise alike), without it they stay
    about where they were."""
    session = SimulatedSession(SessionSpec(exercise="lateral_raise", reps=2, seed=4))
    turn = Rotation.from_euler("y", 85, degrees=True).as_matrix()
    truth = (session.truth - session.truth[:, :1]) @ turn.T + session.truth[:, :1]
    side = "left" if truth[0, 3, 2] > truth[0, 6, 2] else "right"
    far = [joint_index(f"{side}_elbow"), joint_index(f"{side}_hand")]
    seen = np.ones(15)
    seen[far] = 0.0
    fuser = Fuser(FusionConfig(mirror_weight=mirror_weight))
    errors = []
    for i, pose in enumerate(truth):
        observed = np.where(seen[:, None] > 0, pose, np.nan)
        observations = [
            Observation("kinect", observed, seen),
            Observation("lift", observed, seen, np.array([0.052, 0.0, 0.0])),
        ]
        fused = fuser.step_observations(observations, i / 30, i)
        errors.append(np.linalg.norm(fused.positions[far[1]] - pose[far[1]]))
    if mirror_weight:
        assert np.mean(errors) < 0.12  # measured 0.095 m
    else:
        assert np.mean(errors) > 0.2  # measured 0.28 m
    # where the SDK says it tracks the joint, the geometry's "hidden" does not mirror it
    blind = fuser._visibility(observations, np.ones((2, 15)), fuser._seen(observations))[2]
    tracked = [Observation("kinect", pose, np.ones(15)), observations[1]]
    for sources, mirrored in ((observations, mirror_weight > 0), (tracked, False)):
        weight, _ = fuser._angle_prior(sources, blind)
        assert (weight > fuser.config.w_theta).any() == mirrored


def test_the_mirror_tie_never_pulls_across_a_turn(session):
    """A thigh turned by β = 3.24 and its mirror's by −3.03 (the same pose a turn apart,
    as a deep squat's fit had them): the tie's centre stays by 3.24, not halfway at 0.1."""
    fuser = Fuser()
    for i, pose in enumerate(session.truth[:5]):
        lift = Observation("lift", pose, np.ones(15), np.array([0.052, 0.0, 0.0]))
        fuser.step_observations([lift], i / 30, i)
    index = {tuple(row): k + 6 for k, row in enumerate(fuser.kinematics.angle_index.tolist())}
    left, right = index[(joint_index("left_knee"), 1)], index[(joint_index("right_knee"), 1)]
    fuser.theta[left], fuser.theta[right], fuser.theta_step = 3.24, 3.03, None
    blind = np.zeros(15)
    blind[joint_index("left_knee")] = 1.0
    weight, centre = fuser._angle_prior([lift], blind)
    assert weight[left] > fuser.config.w_theta
    assert centre[left] == pytest.approx(3.24, abs=0.3)
