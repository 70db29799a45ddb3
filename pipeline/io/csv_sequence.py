"""CSV skeleton sequences: one row per frame, columns ``<joint>_x, <joint>_y, <joint>_z``.

Confidence columns ``<joint>_conf`` follow the coordinates; the frame rate, layout and
metadata travel in ``# key: value`` comment lines above the header, which spreadsheet tools
and ``pandas.read_csv(comment="#")`` skip. A file without them still reads: the layout is
recognised from the column names (in any order) and the frame rate defaults to the Kinect
v2's 30 Hz. Missing coordinates are empty fields. Read, the columns may be separated by
tabs or semicolons as well (the header row decides: a spreadsheet's export), written
always by commas; column names are taken as other tools write the same joints
("SpineBase_X", "SpineBase.X", "SPINE_BASE_X" are ``spine_base_x``), and columns no
layout names (a frame number, a label) are left unread. Without a ``# fps`` comment a time
column gives the rate and the frames a recording dropped (:data:`TIME_COLUMNS`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.io.text import parse_number, separator_of, split_fields
from pipeline.sequence import STATED_FPS, SkeletonSequence
from pipeline.skeleton import LAYOUTS, Layout

DEFAULT_FPS = 30.0
AXES = ("x", "y", "z")
TIME_COLUMNS = ("time", "time_s", "timestamp", "relative_time", "seconds", "t")
"""A column of each frame's time, by any of these names, gives the frame rate when no
``# fps`` comment does."""
TIME_UNITS = (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6), ("100 ns", 1e-7))
"""The units a time column is tried in, first to last (the SDK's RelativeTime counts 100 ns
ticks); the first that makes the frame rate a camera's (:data:`FPS_RANGE`) is taken."""
FPS_RANGE = (5.0, 240.0)


def coordinate_columns(layout: Layout) -> list[str]:
    return [f"{joint}_{axis}" for joint in layout.joints for axis in AXES]


def confidence_columns(layout: Layout) -> list[str]:
    return [f"{joint}_conf" for joint in layout.joints]


def _format(value: float) -> str:
    return "" if np.isnan(value) else repr(float(value))


def write_csv(seq: SkeletonSequence, path: Path) -> None:
    layout = seq.layout_spec
    lines = ["# kinefit skeleton sequence", f"# fps: {seq.fps!r}", f"# layout: {seq.layout}"]
    if seq.metadata:
        lines.append(f"# metadata: {json.dumps(seq.metadata, allow_nan=False)}")
    lines.append(",".join(coordinate_columns(layout) + confidence_columns(layout)))
    flat = seq.positions.reshape(seq.n_frames, -1)
    for coords, conf in zip(flat.tolist(), seq.confidence.tolist(), strict=True):
        lines.append(",".join(_format(v) for v in coords + conf))
    Path(path).write_text("\n".join(lines) + "\n")


def column_name(field: str) -> str:
    """A header field as Kinefit names its columns: camelCase split, lower case, any run of
    other characters one underscore ("HandTipLeft.Y" → ``hand_tip_left_y``)."""
    snake = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", field.strip())
    return re.sub(r"[^a-z0-9]+", "_", snake.lower()).strip("_")


def _header_layout(columns: list[str], declared: str | None, path: Path, line: int) -> Layout:
    if declared is not None:
        if declared not in LAYOUTS:
            raise SequenceFormatError(
                f"unknown layout {declared!r}; known: {', '.join(LAYOUTS)}", source=path
            )
        candidates = [LAYOUTS[declared]]
    else:
        candidates = list(LAYOUTS.values())
    names = set(columns)
    for layout in candidates:
        if set(coordinate_columns(layout)) <= names:
            return layout
    wanted = candidates[0] if declared else None
    hint = (
        f"layout {declared} needs columns like {coordinate_columns(wanted)[0]}"
        if wanted
        else "no known layout matches the column names (expected e.g. spine_base_x, ...)"
    )
    raise SequenceFormatError(f"header: {hint}", source=path, line=line)


def read_csv(path: Path, text: str) -> SkeletonSequence:
    """Parse ``text`` (the content of ``path``) as a CSV skeleton sequence."""
    meta: dict[str, str] = {}
    header: list[str] | None = None
    header_line = 0
    rows: list[list[float]] = []
    layout: Layout | None = None
    read_idx: list[int] = []  # the columns read: coordinates, confidence and time if given
    has_confidence = timed = False
    line_numbers: list[int] = []
    separator = ","
    for line_no, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped.lstrip("#").partition(":")
            if sep and header is None:
                meta[key.strip()] = value.strip()
            continue
        if header is None:
            separator = separator_of(stripped)
            header = [column_name(f) for f in split_fields(stripped, separator)]
            header_line = line_no
            layout = _header_layout(header, meta.get("layout"), path, line_no)
            position = {name: i for i, name in enumerate(header)}
            read_idx = [position[c] for c in coordinate_columns(layout)]
            has_confidence = set(confidence_columns(layout)) <= set(header)
            if has_confidence:
                read_idx += [position[c] for c in confidence_columns(layout)]
            time = next((c for c in TIME_COLUMNS if c in position), None)
            timed = time is not None and "fps" not in meta
            if timed:
                read_idx.append(position[time])
            continue
        fields = split_fields(stripped, separator)
        if len(fields) != len(header):
            raise SequenceFormatError(
                f"expected {len(header)} columns as in the header (line {header_line}),"
                f" found {len(fields)}",
                source=path,
                line=line_no,
            )
        rows.append(
            [parse_number(fields[i], source=path, line=line_no, column=i + 1) for i in read_idx]
        )
        line_numbers.append(line_no)
    if header is None or layout is None:
        raise SequenceFormatError("no header row (empty file)", source=path)
    if not rows:
        raise SequenceFormatError("header but no data rows", source=path)
    table = np.array(rows)
    n_coords = 3 * layout.n_joints
    positions = table[:, :n_coords].reshape(len(rows), layout.n_joints, 3)
    confidence = table[:, n_coords : n_coords + layout.n_joints] if has_confidence else None
    if confidence is not None:
        missing = ~np.isfinite(positions).all(axis=2)  # its confidence may be left empty too
        confidence = np.where(missing & np.isnan(confidence), 0.0, confidence)
        with np.errstate(invalid="ignore"):
            bad = np.flatnonzero(~((confidence >= 0) & (confidence <= 1)).all(axis=1))
        if bad.size:
            raise SequenceFormatError(
                "confidence columns must hold numbers in [0, 1]",
                source=path,
                line=line_numbers[bad[0]],
            )
    rate = DEFAULT_FPS
    if timed:
        rate, frames = _timing(table[:, -1], np.array(line_numbers), path)
        positions = _on_frames(positions, frames, np.nan)
        confidence = None if confidence is None else _on_frames(confidence, frames, 0.0)
    try:
        fps = float(meta.get("fps", rate))
        metadata = json.loads(meta["metadata"]) if "metadata" in meta else {}
    except (ValueError, json.JSONDecodeError) as exc:
        raise SequenceFormatError(f"bad header comment ({exc})", source=path) from None
    if not STATED_FPS[0] <= fps <= STATED_FPS[1] or not isinstance(metadata, dict):
        raise SequenceFormatError(
            f"header comment: fps must be {STATED_FPS[0]:g}-{STATED_FPS[1]:g} frames a second,"
            " metadata an object",
            source=path,
        )
    return SkeletonSequence(fps, layout.name, positions, confidence, metadata)


def _timing(times: np.ndarray, lines: np.ndarray, path: Path) -> tuple[float, np.ndarray]:
    """The frame rate a time column gives (its median step, in the first of
    :data:`TIME_UNITS` that makes it a camera's) and each row's frame, its time in steps
    rounded: a step of 1.5 medians or more is frames the recording dropped, left missing,
    so that a rep's tempo stays the world's."""
    steps = np.diff(times)
    bad = np.flatnonzero(~np.isfinite(times[1:]) | ~(steps > 0))
    if not np.isfinite(times[0]) or bad.size:
        line = int(lines[0] if not np.isfinite(times[0]) else lines[bad[0] + 1])
        raise SequenceFormatError(
            "the time column must hold a time in every row, increasing", source=path, line=line
        )
    if not steps.size:
        return DEFAULT_FPS, np.zeros(1, np.intp)
    step = float(np.median(steps))
    for _, scale in TIME_UNITS:
        fps = 1.0 / (step * scale)
        if FPS_RANGE[0] <= fps <= FPS_RANGE[1]:
            frames = np.rint((times - times[0]) / step).astype(np.intp)
            if np.unique(frames).size < frames.size:  # too irregular to place: rows as frames
                frames = np.arange(frames.size)
            return round(fps, 3), frames
    units = ", ".join(unit for unit, _ in TIME_UNITS)
    raise SequenceFormatError(
        f"the time column steps by {step:g} a frame: in none of {units} is that"
        f" {FPS_RANGE[0]:g}-{FPS_RANGE[1]:g} frames a second; give the rate in a"
        " '# fps: …' comment line above the header",
        source=path,
    )


def _on_frames(values: np.ndarray, frames: np.ndarray, missing: float) -> np.ndarray:
    """``values`` (rows first) placed at ``frames``, ``missing`` in the frames between."""
    out = np.full((int(frames[-1]) + 1, *values.shape[1:]), missing)
    out[frames] = values
    return out
