"""The ``kinefit`` CLI shell: info, convert and error reporting, in process and as installed."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from pipeline.io import read_sequence, write_sequence
from pipeline.sequence import SkeletonSequence


@pytest.fixture
def squat_file(uiprmd_dir):
    return uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz"


@pytest.fixture
def kimore_file(kimore_dir):
    return kimore_dir / "JointPositionExercise1.csv"


def test_info_on_uiprmd_finds_the_angles_and_reports_bones(squat_file, capsys):
    assert main(["info", str(squat_file)]) == 0
    out = capsys.readouterr().out
    assert "layout     uiprmd22 (22 joints)" in out
    assert "frames     73 at 30 fps = 2.43 s" in out
    assert "left_hip-left_knee" in out and "exercise=deep_squat" in out


def test_info_json_on_kimore(kimore_file, capsys):
    assert main(["info", "--json", str(kimore_file)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["format"] == "kinect_export" and data["n_frames"] == 505
    assert len(data["bones"]) == 14 and all(b["mean_mm"] > 50 for b in data["bones"])
    assert 0 <= data["missing_rate"] < 0.05


@pytest.mark.parametrize("source", ["squat_file", "kimore_file"])
@pytest.mark.parametrize("ext", [".json", ".csv", ".npz"])
def test_convert_reads_back_identically(source, ext, tmp_path, request, capsys):
    src = request.getfixturevalue(source)
    out = tmp_path / f"out{ext}"
    assert main(["convert", str(src), str(out)]) == 0
    original, back = read_sequence(src), read_sequence(out)
    assert (back.layout, back.fps, back.metadata) == (
        original.layout,
        original.fps,
        original.metadata,
    )
    np.testing.assert_array_equal(back.positions, original.positions)
    np.testing.assert_array_equal(back.confidence, original.confidence)


def test_convert_to_kinefit15(squat_file, tmp_path):
    out = tmp_path / "k15.json"
    assert main(["convert", str(squat_file), str(out), "--kinefit15"]) == 0
    seq = read_sequence(out)
    assert seq.layout == "kinefit15" and seq.metadata["converted_from"] == "uiprmd22"


def test_bad_input_is_one_line_on_stderr_with_exit_1(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("1,2\n")
    assert main(["info", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("kinefit info: error: ") and str(bad) in err and err.count("\n") == 1
    assert main(["convert", str(tmp_path / "absent.json"), str(tmp_path / "x.json")]) == 1
    assert "absent.json: no such file" in capsys.readouterr().err
    good = tmp_path / "good.json"
    write_sequence(SkeletonSequence(30.0, "kinefit15", np.ones((3, 15, 3))), good)
    assert main(["convert", str(good), str(tmp_path / "nowhere" / "x.csv")]) == 1
    assert f"no such folder {str(tmp_path / 'nowhere')!r}" in capsys.readouterr().err


def test_installed_console_script(tmp_path):
    exe = Path(sys.executable).parent / "kinefit"
    assert exe.is_file(), f"console script missing at {exe}: is the package installed?"
    cmd = [str(exe)]
    help_text = subprocess.run([*cmd, "--help"], capture_output=True, text=True, check=True).stdout
    assert "info" in help_text and "convert" in help_text
    bad = tmp_path / "empty.json"
    bad.write_text("")
    proc = subprocess.run([*cmd, "info", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 1 and "empty.json: empty file" in proc.stderr


def test_serve_refuses_a_bad_pose_model_before_listening(tmp_path, capsys):
    bad = tmp_path / "mine.toml"
    bad.write_text('[model]\npath = "absent.onnx"\nlayout = "coco18"\n')
    assert main(["serve", "--pose-model", str(bad), "--data", str(tmp_path / "d")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("kinefit serve: error: ") and "mine.toml" in err and "'input'" in err
    assert not (tmp_path / "d").exists()  # nothing started, nothing written
