"""Every kind of broken file gives one SequenceFormatError naming the file (and line)."""

import gzip
import re

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io import read_sequence, write_sequence
from pipeline.sequence import SkeletonSequence

UIPRMD_ROW = ",".join(["1.0"] * 66)


def _good(tmp_path, ext):
    path = tmp_path / f"good{ext}"
    write_sequence(SkeletonSequence(30.0, "kinefit15", np.ones((5, 15, 3))), path)
    return path


def _raises(path, pattern):
    with pytest.raises(SequenceFormatError) as info:
        read_sequence(path)
    message = str(info.value)
    assert str(path) in message
    assert re.search(pattern, message), message
    return info.value


def test_empty_files(tmp_path):
    for name, content in [("a.json", b""), ("a.csv", b"\n \n"), ("a.txt.gz", gzip.compress(b""))]:
        path = tmp_path / name
        path.write_bytes(content)
        _raises(path, "empty file")


def test_truncated_gzip(uiprmd_dir, tmp_path):
    raw = (uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz").read_bytes()
    path = tmp_path / "m01_s01_e01_positions.txt.gz"
    path.write_bytes(raw[: len(raw) // 2])
    _raises(path, "truncated gzip")


def test_truncated_json_names_the_line(tmp_path):
    good = _good(tmp_path, ".json").read_text()
    path = tmp_path / "cut.json"
    path.write_text(good.replace(",", ",\n")[: len(good) // 2])
    error = _raises(path, r"cut\.json:\d+: invalid JSON")
    assert error.line > 1


def test_truncated_npz(tmp_path):
    raw = _good(tmp_path, ".npz").read_bytes()
    path = tmp_path / "cut.npz"
    path.write_bytes(raw[: len(raw) // 2])
    _raises(path, "corrupt or truncated NPZ")


def test_truncated_csv_row_names_its_line(tmp_path):
    text = _good(tmp_path, ".csv").read_text()
    path = tmp_path / "cut.csv"
    path.write_text(text[: len(text) - 40])
    _raises(path, r"cut\.csv:9: expected 60 columns as in the header")


def test_wrong_column_count_in_a_dataset_table(tmp_path):
    path = tmp_path / "m01_s01_e01_positions.txt"
    (tmp_path / "m01_s01_e01_angles.txt").write_text(UIPRMD_ROW + "\n" + UIPRMD_ROW + "\n")
    path.write_text(UIPRMD_ROW + "\n" + UIPRMD_ROW + ",2.0,3.0\n")
    _raises(path, r"positions\.txt:2: expected 66 columns, found 68")


def test_unrecognised_table_width(tmp_path):
    path = tmp_path / "mystery.csv"
    path.write_text("1,2,3\n4,5,6\n")
    _raises(path, r"mystery\.csv:1: unrecognised table of 3 numeric columns")


def test_text_in_a_number_field(tmp_path):
    path = tmp_path / "m01_s01_e01_positions.txt"
    (tmp_path / "m01_s01_e01_angles.txt").write_text(UIPRMD_ROW + "\n" + UIPRMD_ROW + "\n")
    row = UIPRMD_ROW.split(",")
    row[5] = "1.0e"
    path.write_text(UIPRMD_ROW + "\n" + ",".join(row) + "\n")
    _raises(path, r"positions\.txt:2: column 6: '1\.0e' is not a number")
    csv = _good(tmp_path, ".csv")
    csv.write_text(csv.read_text().replace("1.0,", "one,", 1))
    _raises(csv, r"good\.csv:5: column 1: 'one' is not a number")
    js = tmp_path / "text.json"
    js.write_text('{"fps": 30, "frames": [[' + ",".join(['["1", 2, 3]'] * 15) + "]]}")
    _raises(js, r"frame 0, joint 0: expected \[x, y, z\] numbers")


def test_unknown_layout_in_every_format(tmp_path):
    js = _good(tmp_path, ".json")
    js.write_text(js.read_text().replace('"kinefit15"', '"body_25"'))
    _raises(js, "unknown layout 'body_25'; known: kinefit15")
    csv = _good(tmp_path, ".csv")
    csv.write_text(csv.read_text().replace("layout: kinefit15", "layout: body_25"))
    _raises(csv, "unknown layout 'body_25'")
    npz = tmp_path / "odd.npz"
    np.savez(npz, positions=np.zeros((2, 15, 3)), fps=np.array(30.0), layout=np.array("body_25"))
    _raises(npz, "unknown layout 'body_25'")


def test_structural_json_errors_name_frame_and_joint(tmp_path):
    path = tmp_path / "short.json"
    path.write_text('{"fps": 30, "layout": "kinefit15", "frames": [[[0,0,0]], [[0,0,0],[1,1,1]]]}')
    _raises(path, "frame 1: expected a list of 1 joints, got 2")
    path.write_text('{"fps": 30, "layout": "kinefit15", "frames": [[[0,0,0]]]}')
    _raises(path, "layout kinefit15 has 15 joints, frames have 1")
    for fps in ("-1", "0.001", "1e9", "NaN", '"30"'):  # 0.001 put every rep at frame 0
        path.write_text('{"fps": ' + fps + ', "frames": []}')
        _raises(path, '"fps" must be a number of frames a second, 0.1-1000')
    path.write_text("[1, 2, 3]")
    _raises(path, "expected a JSON object")
    csv = _good(tmp_path, ".csv")
    csv.write_text(csv.read_text().replace("fps: 30.0", "fps: 0.001"))
    _raises(csv, "fps must be 0.1-1000 frames a second")
    path.write_text("[" * 100000)
    _raises(path, "nested too deeply|invalid JSON")


def test_binary_junk_and_directories(tmp_path):
    path = tmp_path / "photo.json"
    path.write_bytes(bytes(range(256)) * 4)
    _raises(path, "binary content")
    with pytest.raises(SequenceFormatError, match="is a directory"):
        read_sequence(tmp_path)
    with pytest.raises(FileNotFoundError):
        read_sequence(tmp_path / "absent.json")


def test_npz_that_is_not_a_sequence(tmp_path):
    path = tmp_path / "weights.npz"
    np.savez(path, w=np.zeros(3))
    _raises(path, "lacks fps, layout, positions")


def test_check_readable_refuses_what_read_sequence_refuses(tmp_path, monkeypatch):
    """Checked before a live source switches to a file: the same error, naming the file;
    a large NPZ is judged by its list of arrays without being loaded."""
    from pipeline.io import check_readable, formats

    check_readable(_good(tmp_path, ".json"))
    check_readable(_good(tmp_path, ".npz"))
    passwd = tmp_path / "passwd"
    passwd.write_text("root:x:0:0:root:/root:/bin/bash\n")
    with pytest.raises(SequenceFormatError, match=re.escape(f"{passwd}:1: header")):
        check_readable(passwd)
    other = tmp_path / "other.npz"
    np.savez(other, images=np.zeros((4, 4)))
    monkeypatch.setattr(formats, "LARGE_ARCHIVE", 0)  # every archive counts as large
    check_readable(_good(tmp_path, ".npz"))
    with pytest.raises(SequenceFormatError, match="neither a skeleton sequence nor"):
        check_readable(other)


def test_a_bad_confidence_names_its_line_and_a_missing_joint_may_leave_it_empty(tmp_path):
    csv = _good(tmp_path, ".csv")
    lines = csv.read_text().splitlines()  # three comments, the header, five frames
    row = lines[5].split(",")
    row[45] = "nan"  # spine base's confidence, its position given
    csv.write_text("\n".join([*lines[:5], ",".join(row), *lines[6:]]))
    _raises(csv, r"good\.csv:6: confidence columns must hold numbers in \[0, 1\]")
    row[0:3] = ["", "", ""]  # no spine base in that frame: its confidence may be empty too
    row[45] = ""
    csv.write_text("\n".join([*lines[:5], ",".join(row), *lines[6:]]))
    seq = read_sequence(csv)
    assert seq.confidence[1, 0] == 0 and np.isnan(seq.positions[1, 0]).all()
