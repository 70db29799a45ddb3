"""The Kinect v2 SDK body export as KIMORE ships it."""

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io import read_sequence
from pipeline.skeleton import KINECT_V2_25


def _row(state: int = 2, x: float = 0.1) -> str:
    return ",".join(f"{x},{0.2 * j},{2.5},{state}" for j in range(25)) + ","


def test_kimore_file_reads_with_blank_lines_and_trailing_commas(kimore_dir):
    seq = read_sequence(kimore_dir / "JointPositionExercise1.csv")
    assert seq.layout == "kinect_v2_25" and seq.n_frames == 505 and seq.fps == 30.0
    assert seq.metadata == {"dataset": "kimore", "kimore_exercise": 1}
    assert set(np.unique(seq.confidence)) <= {0.0, 0.5, 1.0}
    assert (seq.confidence == 0.5).any()  # KIMORE has inferred joints
    base = seq.positions[:, KINECT_V2_25.joints.index("spine_base")]
    assert 2.0 < np.nanmedian(base[:, 2]) < 3.5


def test_tracking_state_becomes_confidence(tmp_path):
    rows = [_row(2), _row(1), _row(0)]
    path = tmp_path / "body.csv"
    path.write_text("\n\n\n" + "\n".join(rows) + "\n")
    seq = read_sequence(path)
    np.testing.assert_array_equal(seq.confidence[:, 0], [1.0, 0.5, 0.0])
    assert np.isnan(seq.positions[2]).all() and np.isfinite(seq.positions[:2]).all()


def test_invalid_tracking_state_names_the_line(tmp_path):
    path = tmp_path / "body.csv"
    path.write_text("\n" + _row(2) + "\n" + _row(7) + "\n")
    with pytest.raises(SequenceFormatError, match=r"body\.csv:3: .*tracking state 7"):
        read_sequence(path)


def test_the_joints_without_their_tracking_states_read_as_tracked_where_given(kimore_dir, tmp_path):
    """75 columns, x, y, z of the 25 joints: how other tools save the SDK's skeleton."""
    full = read_sequence(kimore_dir / "JointPositionExercise1.csv")
    rows = full.positions.reshape(full.n_frames, -1)
    path = tmp_path / "xyz.txt"
    path.write_text(
        "\n".join(",".join("" if np.isnan(v) else repr(float(v)) for v in r) for r in rows)
    )
    seq = read_sequence(path)
    assert seq.layout == "kinect_v2_25" and seq.n_frames == full.n_frames
    np.testing.assert_array_equal(seq.positions, full.positions)
    np.testing.assert_array_equal(seq.confidence, np.where(full.confidence > 0, 1.0, 0.0))
    path.write_text(path.read_text() + "\n" + ",".join(["1"] * 74))
    with pytest.raises(SequenceFormatError, match=rf"xyz\.txt:{full.n_frames + 1}: expected 75"):
        read_sequence(path)


def test_an_orientation_file_is_told_apart_from_the_positions(kimore_dir, tmp_path):
    """KIMORE ships 25 quaternions a frame beside the positions: 100 columns as well."""
    path = tmp_path / "JointOrientationExercise1.csv"
    path.write_text((kimore_dir / "JointPositionExercise1.csv").read_text())
    with pytest.raises(SequenceFormatError, match="pass the JointPosition file"):
        read_sequence(path)
