"""``kinefit fuse``: recordings, skeleton files, the calibration, and bad requests."""

import json

from app.cli import main
from pipeline.io import read_sequence


def test_fuse_a_recording_reports_truth_errors(tmp_path, capsys):
    rec = tmp_path / "s.npz"
    assert (
        main(
            [
                "simulate",
                "--exercise",
                "lateral_raise",
                "--reps",
                "1",
                "--seed",
                "2",
                "--out",
                str(rec),
            ]
        )
        == 0
    )
    out = tmp_path / "fused.json"
    assert main(["fuse", str(rec), str(out)]) == 0
    printed = capsys.readouterr().out
    assert "MPJPE to truth: Kinect" in printed and "lift" in printed and "fused" in printed
    seq = read_sequence(out)
    assert seq.layout == "kinefit15" and seq.metadata["exercise"] == "lateral_raise"
    batch = tmp_path / "batch.json"
    assert main(["fuse", str(rec), str(batch), "--batch"]) == 0
    printed_batch = capsys.readouterr().out
    assert read_sequence(batch).n_frames == seq.n_frames
    assert _fused_mm(printed_batch) < _fused_mm(printed)  # the whole file helps


def _fused_mm(printed: str) -> float:
    return float(printed.rsplit("fused ", 1)[1].split(" mm")[0])


def test_filter_a_real_recording(uiprmd_dir, tmp_path, capsys):
    src = uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz"
    out = tmp_path / "filtered.csv"
    assert main(["fuse", str(src), str(out)]) == 0
    assert read_sequence(out).n_frames == 73


def test_calibrate_prints_coefficients(tmp_path, capsys):
    rec = tmp_path / "s.json"
    assert main(["simulate", "--exercise", "deep_squat", "--reps", "1", "--out", str(rec)]) == 0
    capsys.readouterr()
    assert main(["fuse", str(rec), "--calibrate"]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["w_ik"] == 1.0 and set(found) == {"w_ik", "w_s", "w_d"}


def test_bad_requests(tmp_path, capsys):
    rec = tmp_path / "s.npz"
    main(["simulate", "--reps", "1", "--no-depth", "--out", str(rec)])
    capsys.readouterr()
    assert main(["fuse", str(rec), str(tmp_path / "o.json")]) == 1
    assert "no depth images" in capsys.readouterr().err
    assert main(["fuse", str(rec), str(tmp_path / "o.json"), "--sources", "kinect"]) == 0
    assert main(["fuse", str(rec)]) == 1
    assert "OUT is required" in capsys.readouterr().err
    model = tmp_path / "model.toml"  # never read: it was ignored without a word for these
    seq = tmp_path / "s.json"
    main(["convert", str(rec), str(seq)])
    for given, kind in ((rec, "a simulator recording holds its keypoints"),
                        (seq, "a skeleton file holds no images")):  # fmt: skip
        assert main(["fuse", str(given), str(tmp_path / "o.json"), "--pose-model", str(model)]) == 1
        assert (
            f"--pose-model runs on a RealSense recording's colour images, and {kind}"
            in capsys.readouterr().err
        )


def test_fuse_a_video_as_the_live_worker_would(templates, tmp_path, capsys):
    """A video through BlazePose and the webcam-only 3D: a kinefit15 file of the person, who
    faces the camera (not their mirror twin), that ``kinefit score`` reads."""
    import numpy as np

    from tests.pipeline.pose2d.reference import astronaut_video, cached_models
    from tests.pipeline.pose2d.test_webcam3d import facing

    cached_models()
    video = astronaut_video(tmp_path / "astronaut.mp4", 8)
    out = tmp_path / "astronaut.json"
    assert main(["fuse", str(video), str(out)]) == 0
    assert "8 frames, kinefit15; a person in 8" in capsys.readouterr().out
    seq = read_sequence(out)
    assert seq.layout == "kinefit15" and seq.fps == 15.0
    assert facing(np.nan_to_num(seq.positions[-1]))[2] < -0.5
    assert seq.positions[-1, 3, 0] < seq.positions[-1, 6, 0]  # the left shoulder at −X
    # 8 frames are shorter than a rep: cut, not taken whole (which is an error then)
    assert main(["score", str(out), "--templates", templates, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"file": str(out), "reps": []}
    assert main(["fuse", str(video), str(out), "--sources", "kinect"]) == 1
    assert "no sensor skeleton" in capsys.readouterr().err
