"""``kinefit simulate``: the issue's example, the JSON output, --list and bad arguments."""

import json

from app.cli import main
from pipeline.io import read_recording, read_sequence


def test_simulate_then_info_shows_a_ten_rep_session(tmp_path, capsys):
    out = tmp_path / "s.npz"
    args = ["simulate", "--exercise", "deep_squat", "--reps", "10", "--seed", "1"]
    assert main([*args, "--no-depth", "--out", str(out)]) == 0
    assert "10 reps" in capsys.readouterr().out
    assert main(["info", "--json", str(out)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "recording" and info["metadata"]["n_reps"] == 10
    assert len(info["metadata"]["reps"]) == 10
    assert read_recording(out).depth is None


def test_depth_and_form_error_land_in_the_recording(tmp_path, capsys):
    out = tmp_path / "s.npz"
    args = ["simulate", "--exercise", "shoulder_press", "--reps", "1", "--form-error"]
    assert main([*args, "half_range", "--severity", "0.5", "--yaw", "30", "--out", str(out)]) == 0
    rec = read_recording(out)
    assert rec.depth is not None and rec.depth.shape[1:] == (424, 512)
    assert rec.metadata["form_error"] == "half_range" and rec.metadata["severity"] == 0.5


def test_json_out_is_the_sensor_skeleton_as_a_sequence(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert (
        main(
            [
                "simulate",
                "--exercise",
                "hurdle_step",
                "--reps",
                "2",
                "--side",
                "left",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    seq = read_sequence(out)
    assert seq.layout == "kinect_v2_25" and seq.metadata["side"] == "left"
    assert len(seq.metadata["reps"]) == 2


def test_list_and_bad_arguments(tmp_path, capsys):
    assert main(["simulate", "--list"]) == 0
    listing = capsys.readouterr().out
    assert "deep_squat" in listing and "--form-error knees_caving" in listing
    out = str(tmp_path / "s.npz")
    assert main(["simulate", "--exercise", "burpee", "--out", out]) == 1
    assert "unknown exercise 'burpee'" in capsys.readouterr().err
    assert main(["simulate", "--form-error", "bent_elbows", "--out", out]) == 1
    assert "deep_squat has no form error" in capsys.readouterr().err
    assert main(["simulate", "--distance", "9", "--out", out]) == 1
    assert "--distance" in capsys.readouterr().err
    for option, value in (("--reps", "100000"), ("--height", "0"), ("--build", "0"),
                          ("--seed", "-1"), ("--reps", "0")):  # fmt: skip
        assert main(["simulate", option, value, "--out", out]) == 1  # a traceback, or OOM
        said = capsys.readouterr().err
        assert f"{option} must lie in" in said and "Traceback" not in said, said
    assert main(["simulate"]) == 1
    assert "--out" in capsys.readouterr().err
