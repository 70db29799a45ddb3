"""``kinefit pose``: a real photo and a short video in, a skeleton file and a drawing out."""

from __future__ import annotations

import cv2
import numpy as np

from app.cli import main
from pipeline.io import read_sequence
from pipeline.skeleton import JOINTS
from tests.pipeline.pose2d.reference import (
    astronaut_video,
    cached_models,
    case_image,
    reference_cases,
)
from tests.pipeline.pose2d.test_webcam3d import facing


def test_pose_on_a_photo_writes_the_skeleton_and_the_drawing(tmp_path, capsys):
    cached_models()
    case = reference_cases()[0]
    photo = tmp_path / "astronaut.png"
    cv2.imwrite(str(photo), case_image(case))
    out, drawn = tmp_path / "pose.json", tmp_path / "drawn.png"
    assert main(["pose", str(photo), "--out", str(out), "--draw", str(drawn)]) == 0
    seq = read_sequence(out)
    assert seq.layout == "blazepose33" and seq.n_frames == 1
    pixels = np.array(seq.metadata["pixels"][0], dtype=float)
    assert np.linalg.norm(pixels - case["pixels"], axis=1).mean() < 0.2  # PNG is lossless
    assert 0.5 < np.nanmedian(seq.positions[0, :, 2]) < 4.0
    body = seq.to_kinefit15().positions[0]  # the person, facing the camera: not mirrored
    assert facing(body)[2] < -0.8 and body[JOINTS.index("left_shoulder"), 0] < 0.0
    picture = cv2.imread(str(drawn))
    assert picture.shape == (512, 512, 3) and (picture != case_image(case)).any()


def test_pose_on_a_video_tracks_and_draws(tmp_path):
    cached_models()
    video = astronaut_video(tmp_path / "clip.mp4", 3, fps=10)
    out = tmp_path / "clip.npz"
    assert main(["pose", str(video), "--out", str(out), "--draw", str(tmp_path / "o.mp4")]) == 0
    seq = read_sequence(out)
    assert seq.n_frames == 3 and seq.fps == 10 and (seq.confidence.max(axis=1) > 0.5).all()
    assert (tmp_path / "o.mp4").stat().st_size > 0


def test_a_file_that_is_no_image_is_named(tmp_path, capsys):
    bad = tmp_path / "notes.png"
    bad.write_text("hello")
    assert main(["pose", str(bad)]) == 1
    assert f"{bad}: not an image" in capsys.readouterr().err


def test_pose_with_a_plugin_model_draws_its_keypoints(tmp_path, capsys):
    from tests.pipeline.pose2d.test_plugin import config, simcc_model

    cached_models()
    simcc_model(tmp_path / "m.onnx")
    plugin = config(tmp_path, "simcc", "m.onnx")
    photo, drawn = tmp_path / "astronaut.png", tmp_path / "drawn.png"
    cv2.imwrite(str(photo), case_image(reference_cases()[0]))
    assert main(["pose", str(photo), "--model", str(plugin), "--draw", str(drawn)]) == 0
    assert "1 frame(s), a person in 1" in capsys.readouterr().err
    assert (cv2.imread(str(drawn)) != case_image(reference_cases()[0])).any()
    out = str(tmp_path / "o.json")
    assert main(["pose", str(photo), "--model", str(plugin), "--out", out]) == 1
    assert "2D keypoints only" in capsys.readouterr().err
