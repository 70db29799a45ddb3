"""The ``video`` source end to end in the worker: a small video written here with OpenCV goes
through the real BlazePose model (from the cache), the webcam-only 3D and the fusion, and
comes out as fused skeleton frames (tests/app/running.py runs the worker loop on a thread)."""

import cv2
import numpy as np

from app.sources import SourceSpec
from pipeline.camera import CameraRig
from pipeline.coach.features import heading_frames
from pipeline.pose2d.webcam3d import webcam_intrinsics
from tests.app.running import collected, kinds
from tests.pipeline.pose2d.reference import (
    assert_shoulders_on_their_own_side,
    astronaut_video,
    cached_models,
    reference_cases,
)


def seen(message: dict) -> bool:
    """A frame in which six or more joints were found."""
    if message["type"] != "frame":
        return False
    return np.isfinite(message["positions"]).all(axis=1).sum() >= 6


def test_a_video_file_streams_fused_skeletons_through_blazepose(templates, tmp_path):
    cached_models()
    path = str(astronaut_video(tmp_path / "astronaut.mp4", 24, sway=3.0))
    messages = collected(  # status comes about once a second: wait for one too
        templates,
        SourceSpec(kind="video", path=path),
        lambda ms: sum(map(seen, ms)) >= 10 and any(map(_running, ms)),
        timeout=90,
    )
    frames = [m for m in kinds(messages, "frame") if seen(m)]
    upper = frames[-1]["positions"][[1, 2, 3, 6]]  # spine shoulder, head, both shoulders
    assert np.isfinite(upper).all()
    assert 0.2 < np.linalg.norm(upper[2] - upper[3]) < 0.7  # shoulders a body's width apart
    assert 0.3 < np.median(upper[:, 2]) < 6.0  # in front of the camera
    body = np.array(frames[-1]["positions"], dtype=float)
    assert body[3, 0] < body[6, 0]  # the person's left at −X, as the Kinect puts it
    forward = heading_frames(np.nan_to_num(body)[None])[0][:, 2]
    assert forward[2] < -0.5  # facing the camera, as the astronaut does: not a mirror twin
    assert_shoulders_on_their_own_side(
        body, CameraRig(color=webcam_intrinsics(512, 512)), reference_cases()[0]
    )
    status = [s for s in messages if _running(s)]
    assert status and status[-1]["source"]["kind"] == "video"
    pictured = [m for m in kinds(messages, "frame") if "jpeg" in m]
    picture = cv2.imdecode(np.frombuffer(pictured[-1]["jpeg"], np.uint8), cv2.IMREAD_COLOR)
    assert picture.shape == (320, 320, 3)  # the 512-pixel video, 320 wide
    times = [m["timestamp"] for m in pictured]
    assert min(np.diff(times)) >= 0.1 - 1e-9  # at most ten pictures a second (15 fps video)


def _running(message: dict) -> bool:
    return message["type"] == "status" and message["state"] == "running"
