"""One entry point for every skeleton file Kinefit reads or writes, chosen by content.

Formats are told apart by what the bytes say first and the name second: a zip archive is
NPZ, text starting with ``{`` is JSON, a text table is our CSV when its first row is a
header, UI-PRMD when it has 66 numeric columns, the Kinect v2 SDK export when it has 100
(or 75: its 25 joints' x, y, z without the tracking states), whether commas, tabs,
semicolons or spaces separate them; NTU RGB+D's ``.skeleton`` when it opens with a frame
count and a body count. So ``kinefit info FILE`` works on any of them, whatever the file is
called.
"""

from __future__ import annotations

import zipfile
from collections.abc import Callable
from pathlib import Path

from pipeline.errors import SequenceFormatError
from pipeline.io import (
    csv_sequence,
    json_sequence,
    kinect_export,
    npz_sequence,
    ntu_skeleton,
    recording,
    uiprmd,
)
from pipeline.io.text import ENCODING, read_bytes, separator_of, split_fields
from pipeline.sequence import SkeletonSequence

ZIP_MAGIC = b"PK\x03\x04"
LARGE_ARCHIVE = 64 << 20  # bytes: an NPZ this big is a recording with images; see check_readable

WRITERS: dict[str, Callable[[SkeletonSequence, Path], None]] = {
    ".json": json_sequence.write_json,
    ".csv": csv_sequence.write_csv,
    ".npz": npz_sequence.write_npz,
}
"""Output format by file extension."""


def _first_row(text: str) -> tuple[int, str]:
    for line_no, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            return line_no, line
    return 0, ""


def _table_kind(path: Path, text: str) -> str:
    line_no, row = _first_row(text)
    if not row:
        raise SequenceFormatError("empty file: no frames", source=path)
    fields = split_fields(row, separator_of(row))
    if any(f and f[0].isalpha() and f.lower() != "nan" for f in fields) or text.lstrip().startswith(
        "#"
    ):
        return "csv"
    if len(fields) == 1 and ntu_skeleton.looks_like_ntu(text):
        return "ntu"
    if len(fields) == uiprmd.N_COLUMNS:
        return "uiprmd"
    if len(fields) in kinect_export.WIDTHS:
        return "kinect_export"
    raise SequenceFormatError(
        f"unrecognised table of {len(fields)} numeric columns (UI-PRMD has"
        f" {uiprmd.N_COLUMNS}, the Kinect v2 export {kinect_export.N_COLUMNS}, or"
        f" {kinect_export.N_XYZ_COLUMNS} without its tracking states; a Kinefit CSV starts"
        " with a header row)",
        source=path,
        line=line_no,
    )


def detect_format(path: Path, data: bytes) -> str:
    """``"npz"``, ``"json"``, ``"csv"``, ``"uiprmd"``, ``"kinect_export"`` or ``"ntu"`` for
    ``data`` (an NPZ may hold a skeleton sequence or a whole session recording)."""
    if data[:4] == ZIP_MAGIC:
        return "npz"
    if not data.strip():
        raise SequenceFormatError("empty file: no frames", source=path)
    try:
        text = data.decode(ENCODING)
    except UnicodeDecodeError:
        raise SequenceFormatError(
            "not a skeleton file: binary content that is neither NPZ nor gzip", source=path
        ) from None
    if text.lstrip().startswith(("{", "[")):
        return "json"
    return _table_kind(path, text)


def read_sequence(path: str | Path) -> SkeletonSequence:
    """Read any supported skeleton file into a :class:`SkeletonSequence` (its own layout).

    Raises :class:`SequenceFormatError` naming the file (and line where it applies) for
    anything it cannot read, and ``FileNotFoundError`` for a missing file.
    """
    return read_sequence_and_format(path)[0]


def read_sequence_and_format(path: str | Path) -> tuple[SkeletonSequence, str]:
    """:func:`read_sequence`, also returning the detected format's name."""
    path = Path(path)
    if path.is_dir():
        raise SequenceFormatError("is a directory, not a skeleton file", source=path)
    data = read_bytes(path)
    kind = detect_format(path, data)
    if kind == "npz":
        arrays = npz_sequence.load_npz(path, data)
        if recording.is_recording(arrays):
            return recording.recording_from_arrays(path, arrays).sensor_sequence(), "recording"
        return npz_sequence.sequence_from_arrays(path, arrays), kind
    text = data.decode(ENCODING)
    readers = {
        "uiprmd": uiprmd.read_uiprmd,
        "json": json_sequence.read_json,
        "csv": csv_sequence.read_csv,
        "kinect_export": kinect_export.read_kinect_export,
        "ntu": ntu_skeleton.read_ntu_skeleton,
    }
    return readers[kind](path, text), kind


def check_readable(path: str | Path) -> None:
    """Raise what :func:`read_sequence` would for a file that is no skeleton file or
    recording, without holding it in memory: checked before a live source is switched to
    it, so the running source goes on. A large NPZ (a recording with depth and colour
    images, hundreds of megabytes) has only its list of arrays checked; anything else is
    read whole (skeleton text files of an hour are a few tens of megabytes)."""
    path = Path(path)
    if path.is_file() and path.stat().st_size > LARGE_ARCHIVE and zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            names = {name.removesuffix(".npy") for name in archive.namelist()}
        if "kind" not in names and not {"positions", "fps", "layout"} <= names:
            raise SequenceFormatError(
                "NPZ holds neither a skeleton sequence nor a session recording", source=path
            )
        return
    read_sequence_and_format(path)


def read_recording(path: str | Path) -> recording.Recording:
    """Read an RGB-D session recording (NPZ with ``kind`` = ``"recording"``)."""
    path = Path(path)
    arrays = npz_sequence.load_npz(path, read_bytes(path))
    if not recording.is_recording(arrays):
        raise SequenceFormatError("not a session recording (no 2D/depth/sensor data)", source=path)
    return recording.recording_from_arrays(path, arrays)


def write_sequence(seq: SkeletonSequence, path: str | Path) -> None:
    """Write ``seq`` in the format named by ``path``'s extension (.json, .csv, .npz)."""
    path = Path(path)
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise SequenceFormatError(
            f"cannot write {path.suffix or 'files without extension'}; use one of"
            f" {', '.join(WRITERS)}",
            source=path,
        )
    writer(seq, path)
