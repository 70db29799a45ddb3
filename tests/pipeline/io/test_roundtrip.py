"""Every format Kinefit writes reads back bit-exactly: positions, confidence, fps, metadata."""

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pipeline.io import read_sequence, write_sequence
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import LAYOUTS


def assert_same(a: SkeletonSequence, b: SkeletonSequence) -> None:
    assert (a.fps, a.layout, a.metadata) == (b.fps, b.layout, b.metadata)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.confidence, b.confidence)


@st.composite
def sequences(draw):
    layout = LAYOUTS[draw(st.sampled_from(sorted(LAYOUTS)))]
    seed = draw(st.integers(0, 2**32 - 1))
    n_frames = draw(st.integers(1, 12))
    rng = np.random.default_rng(seed)
    scale = draw(st.sampled_from([1e-9, 1.0, 3.7, 1e6]))
    pos = rng.normal(scale=scale, size=(n_frames, layout.n_joints, 3))
    conf = rng.uniform(size=(n_frames, layout.n_joints))
    conf[rng.uniform(size=conf.shape) < 0.2] = 0.0  # confidence 0 with a position kept
    pos[rng.uniform(size=conf.shape) < 0.1] = np.nan
    fps = draw(st.sampled_from([30.0, 29.97, 15.0, 1 / 3]))
    metadata = draw(
        st.dictionaries(
            st.text(min_size=1, max_size=8),
            st.one_of(st.integers(-5, 5), st.text(max_size=12), st.booleans()),
            max_size=3,
        )
    )
    return SkeletonSequence(fps, layout.name, pos, conf, metadata)


@pytest.mark.parametrize("ext", [".json", ".csv", ".npz"])
@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(seq=sequences())
def test_round_trip_is_exact(tmp_path, ext, seq):
    path = tmp_path / f"seq{ext}"
    write_sequence(seq, path)
    assert_same(read_sequence(path), seq)


def test_csv_without_header_comments_is_recognised_by_its_columns(tmp_path):
    seq = SkeletonSequence(30.0, "kinect_v2_25", np.random.default_rng(0).normal(size=(3, 25, 3)))
    path = tmp_path / "a.csv"
    write_sequence(seq, path)
    lines = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    header = lines[0].split(",")
    shuffled = list(reversed(range(len(header))))
    rows = [",".join(line.split(",")[i] for i in shuffled) for line in lines]
    path.write_text("\n".join(rows))
    back = read_sequence(path)
    assert back.layout == "kinect_v2_25" and back.fps == 30.0
    np.testing.assert_array_equal(back.positions, seq.positions)


def test_json_accepts_null_joints_and_infers_the_layout(tmp_path):
    path = tmp_path / "a.json"
    frame = [[0.1 * j, 1.0, 2.0] for j in range(15)]
    frame[4] = None
    path.write_text(json.dumps({"fps": 30, "frames": [frame]}))
    seq = read_sequence(path)
    assert seq.layout == "kinefit15" and seq.confidence[0, 4] == 0
    assert np.isnan(seq.positions[0, 4]).all() and seq.positions[0, 3, 0] == pytest.approx(0.3)


@pytest.mark.parametrize(
    "frames",
    [
        [[[1, 2.5, 3], None], [[float("nan"), 0, 1e-300], [4, 5, 6]]],  # ints, null, NaN
        [[[1, None, 3], [1, 2, 3]]],  # a partly null point: missing
        [[[1, 2, 3]], [[1, 2, 3], [4, 5, 6]]],  # frames of different lengths
        [[[1, True, 3]]],
        [[[1, 2, "3"]]],
        [[[1, 2]]],
        [[{}]],
        [[5]],
    ],
)
def test_json_frames_read_at_once_as_point_by_point(frames):
    """The one-call path for well-formed frames gives the checked loop's array, and
    anything else still gets the loop's message."""
    from pipeline.io.json_sequence import _frames_array, _frames_array_checked

    def read(fn):
        try:
            return fn(frames, "a.json").tobytes()
        except ValueError as exc:
            return str(exc)

    assert read(_frames_array) == read(_frames_array_checked)


def test_unknown_extension_cannot_be_written(tmp_path):
    from pipeline.errors import SequenceFormatError

    seq = SkeletonSequence(30.0, "kinefit15", np.zeros((1, 15, 3)))
    with pytest.raises(SequenceFormatError, match=r"\.json, \.csv, \.npz"):
        write_sequence(seq, tmp_path / "a.bvh")
