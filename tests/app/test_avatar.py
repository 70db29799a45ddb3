"""The avatar's viser scene (a real viser server, no browser): a source that goes quiet
leaves nobody standing there, frozen in its last pose."""

import time

import numpy as np

from app import avatar
from app.avatar import Avatar
from tests.e2e.conftest import _free_port


def _standing() -> dict:
    positions = np.zeros((15, 3))
    positions[:, 1] = np.linspace(0.1, 1.7, 15)  # a column of joints, all seen
    positions[:, 2] = 2.5
    beside = positions + np.array([0.1, 0.0, 0.0])
    return {"positions": positions, "ghost": beside, "deviation": None}


def _shown(skeleton) -> int:
    return int((np.asarray(skeleton.joints.batched_scales) > 0).sum())


def test_a_source_that_goes_quiet_leaves_no_skeleton_behind(monkeypatch):
    monkeypatch.setattr(avatar, "STALE_S", 0.5)
    view = Avatar(port=_free_port())
    try:
        view.offer(_standing())
        deadline = time.monotonic() + 10
        while _shown(view.user) < 15 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _shown(view.user) == 15 and _shown(view.ghost) == 15
        deadline = time.monotonic() + 10  # no more frames: a webcam that is not there
        while _shown(view.user) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _shown(view.user) == 0 and _shown(view.ghost) == 0
        view.offer(_standing())  # frames again: shown again
        deadline = time.monotonic() + 10
        while _shown(view.user) < 15 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _shown(view.user) == 15
    finally:
        view.close()
