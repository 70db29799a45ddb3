"""The ``realsense`` source: librealsense's camera conventions turned into the pipeline's
(checked against librealsense's own projection and transform), recordings written by
librealsense played back, and one played through the worker: BlazePose on a real photo,
its keypoints lifted through the recording's depth. No camera is attached here."""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pyrealsense2 as rs
import pytest
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from app.cli import main
from app.realsense import TURN, RealSenseStream, rig_from
from app.sources import SourceSpec, check_playable, open_source
from pipeline.errors import KinefitError
from pipeline.io import read_sequence
from tests.app.realsense_recording import extrinsics, intrinsics, write_recording
from tests.app.running import collected, kinds
from tests.pipeline.pose2d.reference import (
    assert_shoulders_on_their_own_side,
    cached_models,
    case_image,
    reference_cases,
)
from tests.pipeline.pose2d.test_webcam3d import facing

COLOR = intrinsics(640, 480, 615.3, 318.2, 241.7)
DEPTH = intrinsics(640, 480, 385.1, 321.4, 238.9)
TILTED = extrinsics(
    Rotation.from_euler("xyz", [1.5, -2.0, 0.7], degrees=True).as_matrix(),
    [0.0148, 0.0003, -0.0002],
)


def test_the_rig_projects_and_transforms_as_librealsense_does_in_the_mirror_image():
    rig = rig_from(DEPTH, COLOR, TILTED)
    points = np.random.default_rng(0).uniform([-0.8, -0.9, 1.0], [0.8, 0.9, 4.0], (20, 3))
    for point in points:  # librealsense's axes: x right, y down, z forward
        in_color = np.array(rs.rs2_transform_point_to_point(TILTED, point.tolist()))
        np.testing.assert_allclose(rig.depth_to_color(TURN @ point), TURN @ in_color, atol=1e-5)
        u, v = rs.rs2_project_point_to_pixel(COLOR, in_color.tolist())
        np.testing.assert_allclose(rig.color.project(TURN @ in_color), [639 - u, v], atol=1e-3)
        u, v = rs.rs2_project_point_to_pixel(DEPTH, point.tolist())
        np.testing.assert_allclose(rig.depth.project(TURN @ point), [639 - u, v], atol=1e-3)
        back = rig.depth.backproject(np.array([639 - u, v]), np.array(point[2]))
        np.testing.assert_allclose(back, TURN @ point, atol=1e-5)


@pytest.mark.parametrize("color_format", [rs.format.bgr8, rs.format.rgb8])
def test_a_recording_plays_as_mirror_images_with_depth_in_millimetres(tmp_path, color_format):
    rng = np.random.default_rng(1)
    colors = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(10)]
    ramp = np.arange(64, dtype=np.uint16) * 100  # left to right, so a flip shows
    depths = [np.broadcast_to(20000 + ramp + 10 * i, (48, 64)).copy() for i in range(10)]
    small = intrinsics(64, 48, 60.0, 31.2, 23.9)
    path = write_recording(
        tmp_path / "take.db3", colors, depths, small, small, TILTED,
        depth_scale=0.0001, color_format=color_format,
    )  # fmt: skip
    check_playable(SourceSpec(kind="realsense", path=str(path)))  # it begins as one
    stream = RealSenseStream(str(path))
    frames = list(stream.frames())
    # librealsense's pipeline may drop a first frameset or two while its syncer pairs the
    # streams (3-5 of 5 kept, measured); after that, with playback not in real time, every
    # frame comes however slow the reader
    assert stream.fps == 30.0 and len(frames) >= 7
    recorded = [int(frame.depth[0, -1]) - 2000 for frame in frames]  # which frame it is
    assert recorded == list(range(recorded[0], 10))
    for i, frame in zip(recorded, frames, strict=True):
        bgr = colors[i] if color_format == rs.format.bgr8 else colors[i][:, :, ::-1]
        np.testing.assert_array_equal(frame.color, bgr[:, ::-1])  # the same instant's colour
        np.testing.assert_array_equal(frame.depth, np.rint(depths[i][:, ::-1] / 10))
        assert frame.depth.dtype == np.uint16
        assert frame.timestamp == pytest.approx((i - recorded[0]) / 30)
    assert frames[0].camera.color.cx == pytest.approx(64 - 1 - 31.2)


def test_a_file_that_is_no_recording_is_named(tmp_path):
    bad = tmp_path / "notes.db3"
    bad.write_text("hello")
    with pytest.raises(KinefitError, match=r"notes\.db3"):
        open_source(SourceSpec(kind="realsense", path=str(bad)))
    # before the switch, so the running source goes on (it was taken, then retried for ever)
    with pytest.raises(KinefitError, match=r"notes\.db3: not a RealSense recording"):
        check_playable(SourceSpec(kind="realsense", path=str(bad)))
    with pytest.raises(ValidationError, match="no such file"):
        SourceSpec(kind="realsense", path=str(tmp_path / "missing.db3"))


CAMERA = intrinsics(512, 512, 1150.0, 255.5, 255.5)  # the photo life-sized at 2 m
ALIGNED = extrinsics(np.eye(3), [0.015, 0.0, 0.0])


def wall_recording(path, frames: int, floor_pitch: float | None = None):
    """The astronaut photo, swaying a few pixels, as the colour stream; a wall 2 m away as
    the depth, and with ``floor_pitch`` the image's lower right corner (:data:`FLOOR`) a
    floor 1.1 m below a camera pitched so far down."""
    photo = case_image(reference_cases()[0])  # 512 × 512, BGR
    colors = [
        cv2.warpAffine(photo, np.float32([[1, 0, 2 * np.sin(i / 3)], [0, 1, 0]]), (512, 512))
        for i in range(frames)
    ]
    depth = np.full((512, 512), 2000, np.uint16)
    if floor_pitch is not None:
        depth[FLOOR] = _rs_floor(CAMERA, floor_pitch, 0.0)[FLOOR]
    return write_recording(path, colors, [depth] * frames, CAMERA, CAMERA, ALIGNED)


FLOOR = np.s_[300:, 360:]  # of the wall recording's 512 × 512: a quarter of the lower half's
# pixels (a floor needs a fifth), where none of the photo's keypoints are (they all lie
# left of column 332). The image's bottom rows held the wrists and a hip, whose lift then
# differed between the recordings, and with it the fused shoulders by up to 1.9° beyond
# the pitch, more as the body was re-estimated


def _rs_floor(intr, pitch: float, roll: float) -> np.ndarray:
    """Depth (mm) of a bare floor 1.1 m below a camera pitched down ``pitch``° and rolled
    ``roll``°, in librealsense's axes (x right, y down, z forward)."""
    p, r = np.radians(pitch), np.radians(roll)
    up = TURN @ [np.sin(r) * np.cos(p), np.cos(r) * np.cos(p), -np.sin(p)]
    u, v = np.meshgrid(np.arange(intr.width), np.arange(intr.height))
    rays = np.stack([(u - intr.ppx) / intr.fx, (v - intr.ppy) / intr.fy, np.ones(u.shape)], -1)
    along = rays @ up
    with np.errstate(divide="ignore"):
        z = np.where(along < 0, -1.1 / along, 0.0)
    return np.where(z < 8.0, z * 1000, 0).astype(np.uint16)


def test_a_recording_streams_skeletons_lifted_through_its_depth(templates, tmp_path):
    """Through the worker: the person is placed at the depth's 2 m (the webcam-only guess
    from the photo says 0.7 m), and is the person, facing the camera, not their mirror
    twin."""
    cached_models()
    path = wall_recording(tmp_path / "wall.db3", 20)
    messages = collected(
        templates,
        SourceSpec(kind="realsense", path=str(path)),
        lambda ms: sum(map(_seen, ms)) >= 10 and any(map(_running, ms)),
        timeout=90,
    )
    body = np.array([m["positions"] for m in kinds(messages, "frame") if _seen(m)][-1])
    upper = body[[1, 2, 3, 6]]  # spine shoulder, head, both shoulders
    assert np.isfinite(upper).all()
    assert 1.85 < np.median(upper[:, 2]) < 2.3  # on the wall's depth, not the photo's guess
    assert body[3, 0] < body[6, 0] and facing(np.nan_to_num(body))[2] < -0.5
    assert_shoulders_on_their_own_side(
        body, rig_from(CAMERA, CAMERA, ALIGNED), reference_cases()[0]
    )
    status = [s for s in messages if _running(s)]
    assert status[-1]["source"]["kind"] == "realsense"


def _seen(message: dict) -> bool:
    if message["type"] != "frame":
        return False
    return np.isfinite(np.array(message["positions"], dtype=float)).all(axis=1).sum() >= 6


def _running(message: dict) -> bool:
    return message["type"] == "status" and message["state"] == "running"


def test_no_camera_is_said_at_once():
    """The live path, as far as it runs without a camera (none is attached here)."""
    if len(rs.context().query_devices()):
        pytest.skip("a RealSense camera is attached: this checks the message without one")
    with pytest.raises(KinefitError, match="realsense camera: none connected"):
        open_source(SourceSpec(kind="realsense"))


def test_kinefit_info_and_fuse_read_a_recording_and_score_reads_the_skeleton(
    templates, tmp_path, capsys
):
    cached_models()
    path = wall_recording(tmp_path / "wall.db3", 12)
    assert main(["info", str(path), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["format"] == "realsense" and 10 <= facts["frames"] <= 12
    assert facts["color"] == facts["depth"] == [512, 512] and facts["depth_unit_mm"] == 1.0
    out = tmp_path / "wall.json"
    assert main(["fuse", str(path), str(out)]) == 0
    assert "a person in" in capsys.readouterr().out
    seq = read_sequence(out)
    assert seq.layout == "kinefit15" and 10 <= seq.n_frames <= 12 and seq.fps == 30.0
    shoulders = seq.positions[:, [3, 6]]
    assert 1.85 < np.nanmedian(shoulders[..., 2]) < 2.3
    width = np.linalg.norm(shoulders[:, 0] - shoulders[:, 1], axis=-1)
    assert 0.25 < np.median(width) < 0.5  # life-sized: a body's width apart
    # 12 frames are shorter than a rep: cut, not taken whole (which is an error then)
    assert main(["score", str(out), "--templates", templates, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"file": str(out), "reps": []}
    assert main(["fuse", str(path), str(out), "--sources", "kinect"]) == 1
    assert "no sensor skeleton" in capsys.readouterr().err


def test_without_librealsense_the_error_says_what_to_install(monkeypatch):
    """``make run`` installs the app without the realsense extra."""
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # as if not installed
    with pytest.raises(KinefitError, match=r"pip install -e '\.\[realsense\]'"):
        open_source(SourceSpec(kind="realsense"))


@pytest.mark.parametrize(("pitch", "roll"), [(15.0, 0.0), (-10.0, 6.0)])
def test_a_pitched_cameras_floor_is_found_through_librealsenses_conventions(templates, pitch, roll):
    """The depth of a bare floor 1.1 m below a camera pitched down (positive) and rolled,
    rendered in librealsense's axes (x right, y down, z forward), written by its recorder
    and played back: the floor the worker finds says the same pitch and roll, signs and
    all, once the source has turned the images into the pipeline's conventions."""
    from pipeline.floor import FloorTracker

    depth = _rs_floor(DEPTH, pitch, roll)
    color = np.full((480, 640, 3), 128, np.uint8)
    with tempfile.TemporaryDirectory() as folder:
        path = write_recording(
            Path(folder) / "floor.db3", [color] * 5, [depth] * 5, COLOR, DEPTH, TILTED
        )
        frame = next(RealSenseStream(str(path)).frames())
    tracker = FloorTracker()  # what the worker holds
    tracker.look(frame.depth, frame.camera.depth, frame.timestamp)
    assert tracker.floor.pitch_deg == pytest.approx(pitch, abs=0.5)
    assert tracker.floor.roll_deg == pytest.approx(roll, abs=0.5)


def test_kinefit_fuse_levels_a_pitched_cameras_skeleton_by_its_floor(tmp_path, capsys):
    """The same recording with and without a floor pitched 15° down in its lower right
    corner, where none of the photo's keypoints are: fused, the pitched one's skeleton is
    turned back by the floor's pitch, and its metadata says how far."""
    cached_models()
    fused = {}
    for name, pitch in (("level", None), ("pitched", 15.0)):
        path = wall_recording(tmp_path / f"{name}.db3", 8, floor_pitch=pitch)
        assert main(["fuse", str(path), str(tmp_path / f"{name}.json")]) == 0
        fused[name] = read_sequence(tmp_path / f"{name}.json")
    capsys.readouterr()
    assert "camera_pitch_deg" not in fused["level"].metadata  # a wall: no floor to go by
    pitch = fused["pitched"].metadata["camera_pitch_deg"]
    assert pitch == pytest.approx(15.0, abs=0.5)
    n = min(fused["level"].n_frames, fused["pitched"].n_frames)

    def elevation(seq) -> np.ndarray:  # of the shoulders' midpoint seen from the camera, °
        middle = seq.positions[-n:, [3, 6]].mean(axis=1)
        return np.degrees(np.arctan2(middle[:, 1], middle[:, 2]))

    turned = elevation(fused["pitched"]) - elevation(fused["level"])
    assert np.isfinite(turned).all()
    # levelled, a point the camera saw ahead lies the camera's pitch lower: exactly when
    # both recordings kept the same frames; librealsense may drop a first frameset of
    # either, and then the two fits began a frame apart (measured: within 1°)
    same_frames = fused["level"].n_frames == fused["pitched"].n_frames
    np.testing.assert_allclose(turned, -pitch, atol=0.05 if same_frames else 1.5)
