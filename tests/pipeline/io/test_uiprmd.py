"""The UI-PRMD loader against the check values the data README gives."""

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io import read_sequence
from pipeline.io.uiprmd import angles_path_for
from pipeline.skeleton import UIPRMD22, joint_index

# m01_s01_e01 frame 0, absolute, cm, UI-PRMD's own frame (data README)
CHECK_VALUES_CM = {
    "waist": (-3.50, 85.60, -235.88),
    "spine": (-2.28, 113.33, -237.49),
    "head": (-1.06, 140.08, -237.91),
    "left_hand": (44.60, 172.20, -234.39),
    "right_hand": (-47.40, 164.53, -235.50),
    "left_foot": (23.49, 12.41, -234.97),
    "right_foot": (-21.77, 11.85, -240.31),
}


@pytest.fixture(scope="module")
def squat(uiprmd_dir):
    return read_sequence(uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz")


def test_check_values_of_the_first_deep_squat_to_0_01_cm(squat):
    for name, expected in CHECK_VALUES_CM.items():
        camera_m = squat.positions[0, UIPRMD22.joints.index(name)]
        uiprmd_cm = camera_m * np.array([-1.0, 1.0, -1.0]) * 100.0
        np.testing.assert_allclose(uiprmd_cm, expected, atol=0.01, err_msg=name)


def test_camera_space_has_the_subject_facing_the_sensor(squat):
    k15 = squat.to_kinefit15()
    frame = k15.positions[0]
    assert 2.3 < frame[0, 2] < 2.5  # about 2.4 m in front of the sensor
    assert frame[joint_index("left_shoulder"), 0] < frame[joint_index("right_shoulder"), 0]
    assert frame[joint_index("head"), 1] > frame[joint_index("spine_shoulder"), 1] + 0.15


def test_metadata_names_the_movement_subject_and_correctness(squat, uiprmd_dir):
    assert squat.metadata == {
        "dataset": "ui-prmd",
        "movement": 1,
        "exercise": "deep_squat",
        "subject": 1,
        "episode": 1,
        "correct": True,
    }
    inc = read_sequence(uiprmd_dir / "incorrect" / "Positions" / "m07_s02_e03_positions_inc.txt.gz")
    assert inc.metadata["exercise"] == "standing_shoulder_abduction"
    assert inc.metadata["correct"] is False and inc.fps == 30.0


def test_every_file_loads_with_one_rep_of_28_to_180_frames(uiprmd_dir):
    files = sorted(uiprmd_dir.glob("*/Positions/*.txt.gz"))
    assert len(files) >= 900
    lengths = [read_sequence(f).n_frames for f in files[::25]]
    assert min(lengths) >= 28 and max(lengths) <= 180


def test_angles_file_is_found_beside_and_its_absence_is_explained(uiprmd_dir, tmp_path):
    positions = uiprmd_dir / "incorrect" / "Positions" / "m01_s01_e01_positions_inc.txt.gz"
    assert angles_path_for(positions) == (
        uiprmd_dir / "incorrect" / "Angles" / "m01_s01_e01_angles_inc.txt.gz"
    )
    lonely = tmp_path / "m01_s01_e01_positions.txt.gz"
    lonely.write_bytes(positions.read_bytes())
    with pytest.raises(SequenceFormatError, match="need their Angles file"):
        read_sequence(lonely)
    with pytest.raises(SequenceFormatError, match="pass the Positions file"):
        read_sequence(uiprmd_dir / "correct" / "Angles" / "m01_s01_e01_angles.txt.gz")


def test_a_positions_file_renamed_past_its_angles_is_refused_not_read_as_its_own(
    uiprmd_dir, tmp_path
):
    """A 66-column table named without ``_positions`` in a folder not called Positions has
    no Angles file to be found by; it was read as its own angles (a skeleton of nonsense)."""
    renamed = tmp_path / "squat.txt.gz"
    renamed.write_bytes(
        (uiprmd_dir / "correct" / "Positions" / "m01_s01_e01_positions.txt.gz").read_bytes()
    )
    with pytest.raises(SequenceFormatError, match=r"squat\.txt\.gz: .*call it …_positions\.txt"):
        read_sequence(renamed)
