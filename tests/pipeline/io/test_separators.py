"""A table saved by another tool reads as the comma-separated original: UI-PRMD, the SDK
export and Kinefit's CSV with tabs, semicolons and decimal commas, or runs of spaces."""

import gzip
import re

import numpy as np
import pytest

from pipeline.io import read_sequence, write_sequence
from pipeline.io.csv_sequence import column_name
from pipeline.sequence import SkeletonSequence
from tests.pipeline.io.test_roundtrip import assert_same

NUMBER = re.compile(r"(-?\d+)\.(\d+)")


def _resaved(text: str, how: str) -> str:
    """``text`` (a comma-separated table) as a tool set to ``how`` would save it."""
    if how == "tabs":
        return text.replace(",", "\t")
    if how == "spaces":
        return "\n".join("  ".join(f for f in line.split(",") if f) for line in text.splitlines())
    # a spreadsheet in a European locale: decimal commas, semicolons between fields
    return "\n".join(NUMBER.sub(r"\1,\2", line.replace(",", ";")) for line in text.splitlines())


@pytest.mark.parametrize("how", ["tabs", "spaces", "semicolons"])
def test_a_uiprmd_rep_saved_otherwise_reads_the_same(uiprmd_dir, tmp_path, how):
    name = "m01_s01_e01_{}.txt"
    for kind in ("positions", "angles"):
        folder = tmp_path / kind.capitalize()
        folder.mkdir()
        original = uiprmd_dir / "correct" / kind.capitalize() / (name.format(kind) + ".gz")
        text = gzip.decompress(original.read_bytes()).decode()
        (folder / name.format(kind)).write_text(_resaved(text, how))
    original = uiprmd_dir / "correct" / "Positions" / (name.format("positions") + ".gz")
    assert_same(read_sequence(tmp_path / "Positions" / name.format("positions")),
                read_sequence(original))  # fmt: skip


@pytest.mark.parametrize("how", ["tabs", "spaces", "semicolons"])
def test_a_kinect_export_saved_otherwise_reads_the_same(kimore_dir, tmp_path, how):
    original = kimore_dir / "JointPositionExercise1.csv"
    path = tmp_path / "JointPositionExercise1.csv"
    path.write_text(_resaved(original.read_text(), how))
    assert_same(read_sequence(path), read_sequence(original))


@pytest.mark.parametrize("how", ["tabs", "semicolons"])
def test_a_kinefit_csv_saved_otherwise_reads_the_same(tmp_path, how):
    rng = np.random.default_rng(0)
    positions = rng.normal(size=(4, 15, 3)).round(6)
    positions[1, 3] = np.nan
    seq = SkeletonSequence(30.0, "kinefit15", positions, np.full((4, 15), 0.5))
    write_sequence(seq, tmp_path / "take.csv")
    resaved = tmp_path / "resaved.csv"
    lines = (tmp_path / "take.csv").read_text().splitlines()
    head = [line for line in lines if line.startswith("#")]
    resaved.write_text("\n".join(head + [_resaved(line, how) for line in lines[len(head) :]]))
    assert_same(read_sequence(resaved), read_sequence(tmp_path / "take.csv"))


def test_a_spreadsheet_of_the_sdks_joints_by_their_own_names_reads_as_the_export(
    kimore_dir, tmp_path
):
    """Columns named as the SDK names its joints ("SpineBase.X", "HandTipLeft.Y"), tabs
    between them, a frame number and a label column beside them that nothing reads."""
    original = read_sequence(kimore_dir / "JointPositionExercise1.csv")
    joints = ["SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft",
              "HandLeft", "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft",
              "KneeLeft", "AnkleLeft", "FootLeft", "HipRight", "KneeRight", "AnkleRight",
              "FootRight", "SpineShoulder", "HandTipLeft", "ThumbLeft", "HandTipRight",
              "ThumbRight"]  # fmt: skip
    header = ["Frame", *(f"{j}.{a}" for j in joints for a in "XYZ"), "Phase"]
    lines = ["\t".join(header)]
    for t, frame in enumerate(original.positions.reshape(original.n_frames, -1)):
        values = ["" if np.isnan(v) else repr(float(v)) for v in frame]
        lines.append("\t".join([str(t), *values, "up 1" if t % 2 else "down"]))
    path = tmp_path / "export.tsv"
    path.write_text("\n".join(lines))
    seq = read_sequence(path)
    assert seq.layout == original.layout and seq.n_frames == original.n_frames
    np.testing.assert_array_equal(seq.positions, original.positions)


@pytest.mark.parametrize(
    "field",
    ["spine_base_x", "SpineBase_X", "SpineBase.X", "SPINE_BASE_X", "spineBaseX", " spine base x "],
)
def test_other_tools_names_of_a_column_are_kinefits(field):
    assert column_name(field) == "spine_base_x"


BOM = b"\xef\xbb\xbf"


@pytest.mark.parametrize("name", ["take.json", "take.csv", "JointPositionExercise1.csv"])
def test_a_file_saved_with_a_byte_order_mark_reads_the_same(kimore_dir, tmp_path, name):
    """Excel's "CSV UTF-8" and Notepad start a file with one; before, it was part of the
    first number or column name ("'\\ufeff-0.18' is not a number", "no known layout")."""
    original = kimore_dir / "JointPositionExercise1.csv"
    if name.startswith("take"):
        original = tmp_path / name
        write_sequence(read_sequence(kimore_dir / "JointPositionExercise1.csv"), original)
    marked = tmp_path / ("marked-" + name)
    marked.write_bytes(BOM + original.read_bytes())
    assert_same(read_sequence(marked), read_sequence(original))
    gzipped = tmp_path / ("marked-" + name + ".gz")
    gzipped.write_bytes(gzip.compress(marked.read_bytes()))
    assert_same(read_sequence(gzipped), read_sequence(original))
