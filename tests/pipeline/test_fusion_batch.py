"""The whole-recording fusion's temporal smoothing: zero-phase, keeps motion, lowers jitter."""

import numpy as np
import pytest

import pipeline.fusion_batch as fusion_batch
from pipeline.observation import kinect_observation, lift_observation
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import bone_lengths


def test_runs_split_at_gaps():
    runs = fusion_batch._runs(np.array([3, 4, 5, 9, 10, 12]))
    assert [r.tolist() for r in runs] == [[3, 4, 5], [9, 10], [12]]
    assert fusion_batch._runs(np.array([], dtype=int)) == []


def test_smoothing_removes_noise_without_lag_or_loss_of_motion():
    """A rep-like motion (a 2 s sine, 20 cm) with 5 mm white noise: the smoothed path is
    nearer the motion than the noisy one, and the clean motion comes through without lag
    or loss of amplitude (a causal filter would lag it)."""
    t = np.arange(300) / 30
    motion = np.zeros((len(t), 15, 3))
    motion[..., 1] = 0.2 * np.sin(2 * np.pi * t / 2.0)[:, None]
    noisy = motion + np.random.default_rng(0).normal(0, 0.005, motion.shape)
    window = 13
    smoothed = fusion_batch._smooth(noisy, window)
    assert np.abs(smoothed - motion).mean() < 0.5 * np.abs(noisy - motion).mean()
    clean = fusion_batch._smooth(motion, window)
    assert np.abs(clean - motion).max() < 0.004  # < 2 % of the amplitude, anywhere
    lags = [np.abs(np.roll(clean, s, axis=0) - motion)[10:-10].mean() for s in (-1, 0, 1)]
    assert np.argmin(lags) == 1


def test_smoothing_leaves_short_runs_alone():
    points = np.random.default_rng(1).normal(size=(4, 15, 3))
    np.testing.assert_array_equal(fusion_batch._smooth(points, 13), points)
    assert fusion_batch._smooth(points[:0], 13).shape == (0, 15, 3)


@pytest.fixture(scope="module")
def squat():
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=2, seed=7, distance=3.5))
    frames = [sim.frame for sim in session.frames()]
    pairs = [
        [o for o in (kinect_observation(f), lift_observation(f)) if o is not None] for f in frames
    ]
    timestamps = np.array([f.timestamp for f in frames])
    indices = np.array([f.index for f in frames])
    return session.truth, pairs, timestamps, indices


def test_smoothing_lowers_jitter_and_error(squat, monkeypatch):
    """Against the same path without the temporal smoothing: less frame-to-frame jitter,
    no higher error to the truth, bones still exactly the session's."""
    truth, pairs, timestamps, indices = squat
    smoothed = np.stack([f.positions for f in fusion_batch.fuse_batch(pairs, timestamps, indices)])
    monkeypatch.setattr(fusion_batch, "SMOOTH_S", 0.0)
    plain = np.stack([f.positions for f in fusion_batch.fuse_batch(pairs, timestamps, indices)])

    def jitter(p):
        return np.nanmedian(np.linalg.norm(np.diff(p, 2, axis=0), axis=-1))

    def mpjpe(p):
        return np.nanmean(np.linalg.norm(p - truth, axis=-1))

    assert jitter(smoothed) < 0.7 * jitter(plain)
    assert mpjpe(smoothed) <= mpjpe(plain)
    assert np.nanmax(np.ptp(bone_lengths(smoothed), axis=0)) < 1e-6
