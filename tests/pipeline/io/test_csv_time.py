"""A CSV with a time column and no ``# fps`` comment: the rate and the dropped frames come
from the times, so a rep's tempo is the world's."""

import numpy as np
import pytest

from pipeline.errors import SequenceFormatError
from pipeline.io import read_sequence, write_sequence
from pipeline.sequence import SkeletonSequence


def _timed_csv(tmp_path, times, name="time") -> tuple:
    """A kinefit15 CSV without comment lines, with a ``name`` column of ``times``."""
    rng = np.random.default_rng(1)
    seq = SkeletonSequence(30.0, "kinefit15", rng.normal(size=(len(times), 15, 3)))
    written = tmp_path / "written.csv"
    write_sequence(seq, written)
    lines = [line for line in written.read_text().splitlines() if not line.startswith("#")]
    rows = [f"{name},{lines[0]}"] + [
        f"{t!r},{row}" for t, row in zip(times, lines[1:], strict=True)
    ]
    path = tmp_path / "timed.csv"
    path.write_text("\n".join(rows))
    return path, seq


@pytest.mark.parametrize(
    ("name", "times", "fps"),
    [
        ("time", [0.0, 1 / 15, 2 / 15, 3 / 15], 15.0),  # seconds
        ("Timestamp", [1000.0, 1016.667, 1033.333, 1050.0], 60.0),  # milliseconds
        ("RelativeTime", [5e9, 5e9 + 333333, 5e9 + 666667, 5e9 + 1e6], 30.0),  # SDK ticks
    ],
)
def test_the_rate_comes_from_the_times_in_the_unit_that_makes_it_a_cameras(
    tmp_path, name, times, fps
):
    path, seq = _timed_csv(tmp_path, times, name)
    back = read_sequence(path)
    assert back.fps == pytest.approx(fps, abs=0.01) and back.n_frames == 4
    np.testing.assert_array_equal(back.positions, seq.positions)


def test_frames_the_recording_dropped_are_missing_frames(tmp_path):
    path, seq = _timed_csv(tmp_path, [0.0, 0.1, 0.2, 0.5, 0.6])  # 0.3 and 0.4 dropped
    back = read_sequence(path)
    assert back.fps == 10.0 and back.n_frames == 7
    np.testing.assert_array_equal(back.positions[[0, 1, 2, 5, 6]], seq.positions)
    assert np.isnan(back.positions[[3, 4]]).all() and (back.confidence[[3, 4]] == 0).all()


def test_an_fps_comment_is_taken_over_the_times(tmp_path):
    path, _ = _timed_csv(tmp_path, [0.0, 0.1, 0.2])
    path.write_text("# fps: 25\n" + path.read_text())
    assert read_sequence(path).fps == 25.0


@pytest.mark.parametrize(
    ("times", "error"),
    [
        ([0.0, 0.1, 0.1, 0.2], r"timed\.csv:4: the time column must hold a time in every row"),
        ([0.0, 0.1, float("nan")], r"timed\.csv:4: the time column"),
        ([0.0, 2.0, 4.0], r"timed\.csv: the time column steps by 2 a frame: .*'# fps: …'"),
    ],
)
def test_times_that_give_no_rate_are_refused_with_what_to_do(tmp_path, times, error):
    path, _ = _timed_csv(tmp_path, times)
    with pytest.raises(SequenceFormatError, match=error):
        read_sequence(path)
