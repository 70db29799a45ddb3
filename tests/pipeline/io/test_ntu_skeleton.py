"""NTU RGB+D's ``.skeleton`` files: one person's Kinect v2 joints, whatever else was seen."""

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io import detect_format, read_sequence
from pipeline.skeleton import KINECT_V2_25

NAME = "S001C002P003R001A008.skeleton"  # setup 1, camera 2, performer 3, action 8 (sit down)


def _body(body_id: str, xyz: np.ndarray, states: np.ndarray) -> list[str]:
    lines = [f"{body_id} 0 1 1 1 1 0 0.02 -0.1 2", "25"]
    for (x, y, z), state in zip(xyz, states, strict=True):
        point = " ".join(repr(float(v)) for v in (x, y, z))
        lines.append(f"{point} 250.1 200.2 960.3 540.4 0.5 0.1 0.2 0.3 {state}")
    return lines


def _file(frames: list[list[tuple[str, np.ndarray, np.ndarray]]]) -> str:
    lines = [str(len(frames))]
    for bodies in frames:
        lines.append(str(len(bodies)))
        for body in bodies:
            lines += _body(*body)
    return "\n".join(lines) + "\n"


@pytest.fixture
def person(kimore_dir):
    """Ten frames of a real KIMORE person (positions and tracking states)."""
    seq = read_sequence(kimore_dir / "JointPositionExercise1.csv")
    xyz = np.nan_to_num(seq.positions[100:110])
    states = np.select([seq.confidence[100:110] == 1, seq.confidence[100:110] == 0.5], [2, 1], 0)
    return xyz, states


def test_the_person_seen_most_is_read_and_frames_without_them_are_missing(person, tmp_path):
    xyz, states = person
    bystander = (xyz + np.array([1.0, 0.0, 0.5]), np.full((10, 25), 2))
    frames = [[("72057594037931101", xyz[t], states[t])] for t in range(10)]
    for t in (2, 3, 4):  # someone else walks through, listed first
        frames[t].insert(0, ("72057594037931299", bystander[0][t], bystander[1][t]))
    frames[6] = []  # nobody tracked
    frames[7] = [("72057594037931299", bystander[0][7], bystander[1][7])]  # only the other one
    path = tmp_path / NAME
    path.write_text(_file(frames))
    assert detect_format(path, path.read_bytes()) == "ntu"
    seq = read_sequence(path)
    assert seq.layout == KINECT_V2_25.name and seq.fps == 30.0 and seq.n_frames == 10
    assert seq.metadata == {"dataset": "ntu-rgbd", "bodies": 2, "setup": 1, "camera": 2,
                            "subject": 3, "replication": 1, "action": 8}  # fmt: skip
    kept = [0, 1, 2, 3, 4, 5, 8, 9]
    expected = np.where(states[kept, :, None] > 0, xyz[kept], np.nan)
    np.testing.assert_array_equal(seq.positions[kept], expected)
    np.testing.assert_array_equal(seq.confidence[kept], np.array([0.0, 0.5, 1.0])[states[kept]])
    assert np.isnan(seq.positions[[6, 7]]).all() and (seq.confidence[[6, 7]] == 0).all()


def test_of_two_people_seen_as_long_the_one_who_moves_is_read(person, tmp_path):
    xyz, states = person
    still = np.repeat(xyz[:1] + np.array([1.0, 0.0, 0.0]), 10, axis=0)
    frames = [[("1", still[t], states[t]), ("2", xyz[t], states[t])] for t in range(10)]
    path = tmp_path / "two.skeleton"
    path.write_text(_file(frames))
    seq = read_sequence(path)
    np.testing.assert_array_equal(
        np.nan_to_num(seq.positions), np.where(states[..., None] > 0, xyz, 0)
    )
    assert seq.metadata == {"dataset": "ntu-rgbd", "bodies": 2}


def _replaced(lines: list[str], at: int, line: str) -> list[str]:
    return [*lines[:at], line, *lines[at + 1 :]]


BROKEN = {  # what is done to a two-frame file (line 5: frame 0's first joint) → the error
    "truncated": (lambda f: f[:30], r"f\.skeleton: file ends where frame 1: a body's line"),
    "a short joint line": (
        lambda f: _replaced(f, 4, f[4].rsplit(" ", 1)[0]),
        r"f\.skeleton:5: frame 0: joint spine_base: expected 12 numbers, found 11",
    ),
    "20 joints": (
        lambda f: _replaced(f, 3, "20"),
        r"f\.skeleton:4: frame 0: the joint count: expected 25, found '20'",
    ),
    "more frames than counted": (
        lambda f: _replaced(f, 0, "1"),
        r"f\.skeleton:30: more lines than the 1 frames the first line counts",
    ),
    "a word": (
        lambda f: _replaced(f, 5, f[5].replace(" 960.3 ", " x ")),
        r"f\.skeleton:6: 'x' is not a number",
    ),
    "state 7": (
        lambda f: _replaced(f, 5, f[5][:-1] + "7"),
        r"f\.skeleton:6: joint spine_mid: tracking state 7",
    ),
    "no frames": (lambda f: ["0"], r"f\.skeleton: no frames"),
}


@pytest.mark.parametrize("broken", BROKEN)
def test_a_broken_file_is_named_with_its_line(person, tmp_path, broken):
    edit, error = BROKEN[broken]
    xyz, states = person
    lines = _file([[("1", xyz[t], states[t])] for t in range(2)]).splitlines()
    path = tmp_path / "f.skeleton"
    path.write_text("\n".join(edit(lines)) + "\n")
    with pytest.raises(SequenceFormatError, match=error):
        read_sequence(path)
