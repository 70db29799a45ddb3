"""The JSON interchange format of DESIGN.md: ``{"fps", "layout", "frames", "confidence"}``.

Strict JSON on the way out (a missing joint is ``null``, never ``NaN``), lenient on the way
in (``NaN``/``null`` coordinates mean missing, ``layout`` may be left out when the joint
count names it). Every structural problem is reported with its frame and joint, so the REST
API and the CLI can say exactly what to fix. Floats are written with ``repr``, so a
round trip is bit-exact.
"""

from __future__ import annotations

import json
import math
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.sequence import STATED_FPS, SkeletonSequence
from pipeline.skeleton import LAYOUTS

_LAYOUT_BY_JOINT_COUNT = {layout.n_joints: name for name, layout in LAYOUTS.items()}
_MISSING = [math.nan] * 3  # a null joint


def sequence_to_dict(seq: SkeletonSequence) -> dict[str, Any]:
    """A JSON-ready dict; missing joints become ``null``."""
    present = np.isfinite(seq.positions).all(axis=2)
    frames = [
        [point if ok else None for point, ok in zip(frame, mask, strict=True)]
        for frame, mask in zip(seq.positions.tolist(), present.tolist(), strict=True)
    ]
    out: dict[str, Any] = {
        "fps": seq.fps,
        "layout": seq.layout,
        "frames": frames,
        "confidence": seq.confidence.tolist(),
    }
    if seq.metadata:
        out["metadata"] = seq.metadata
    return out


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _only_numbers(rows: Any) -> bool:
    """True when ``rows`` is a list of lists of JSON numbers (no bool, null or string):
    the common case, checked at C speed before the loop that names what is wrong."""
    try:
        return set(map(type, chain.from_iterable(rows))) <= {int, float}
    except TypeError:  # a row that is not a list
        return False


def _frames_array(frames: Any, source: str | Path | None) -> np.ndarray:
    """(T, J, 3): every frame a list of J points, each [x, y, z] of JSON numbers or null
    (as ``sequence_to_dict`` writes them), in one NumPy call; anything else point by point,
    to name the first problem."""
    if isinstance(frames, list) and frames and all(type(f) is list for f in frames):
        n_joints = len(frames[0])
        if n_joints and all(len(f) == n_joints for f in frames):
            points = [_MISSING if p is None else p for p in chain.from_iterable(frames)]
            if all(type(p) is list and len(p) == 3 for p in points) and _only_numbers(points):
                return np.array(points, dtype=np.float64).reshape(len(frames), n_joints, 3)
    return _frames_array_checked(frames, source)


def _frames_array_checked(frames: Any, source: str | Path | None) -> np.ndarray:
    """The frames point by point: nulls, and the frame and joint of the first problem."""

    def fail(message: str) -> SequenceFormatError:
        return SequenceFormatError(message, source=source)

    if not isinstance(frames, list) or not frames:
        raise fail('"frames" must be a non-empty list of frames')
    if not isinstance(frames[0], list) or not frames[0]:
        raise fail("frame 0 must be a non-empty list of joints")
    n_joints = len(frames[0])
    out = np.full((len(frames), n_joints, 3), np.nan)
    for t, frame in enumerate(frames):
        if not isinstance(frame, list) or len(frame) != n_joints:
            size = len(frame) if isinstance(frame, list) else type(frame).__name__
            raise fail(f"frame {t}: expected a list of {n_joints} joints, got {size}")
        for j, point in enumerate(frame):
            if point is None:
                continue
            if (
                not isinstance(point, list)
                or len(point) != 3
                or not all(v is None or _is_number(v) for v in point)
            ):
                raise fail(f"frame {t}, joint {j}: expected [x, y, z] numbers or null")
            if None not in point:
                out[t, j] = point
    return out


def _confidence_array(conf: Any, shape: tuple[int, int], source: str | Path | None) -> np.ndarray:
    try:
        arr = np.array(conf, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != shape or not _only_numbers(conf):
        raise SequenceFormatError(
            f'"confidence" must be {shape[0]} lists of {shape[1]} numbers', source=source
        )
    if not np.isfinite(arr).all() or (arr < 0).any() or (arr > 1).any():
        raise SequenceFormatError('"confidence" values must lie within [0, 1]', source=source)
    return arr


def sequence_from_dict(obj: Any, *, source: str | Path | None = None) -> SkeletonSequence:
    """Validate a decoded JSON document and build the sequence it describes."""
    if not isinstance(obj, dict):
        raise SequenceFormatError("expected a JSON object with fps, layout, frames", source=source)
    fps = obj.get("fps")
    if not _is_number(fps) or not STATED_FPS[0] <= fps <= STATED_FPS[1]:
        raise SequenceFormatError(
            f'"fps" must be a number of frames a second, {STATED_FPS[0]:g}-{STATED_FPS[1]:g}',
            source=source,
        )
    positions = _frames_array(obj.get("frames"), source)
    layout = obj.get("layout", _LAYOUT_BY_JOINT_COUNT.get(positions.shape[1]))
    if layout not in LAYOUTS:
        raise SequenceFormatError(
            f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}", source=source
        )
    if positions.shape[1] != LAYOUTS[layout].n_joints:
        raise SequenceFormatError(
            f"layout {layout} has {LAYOUTS[layout].n_joints} joints, frames have"
            f" {positions.shape[1]}",
            source=source,
        )
    confidence = None
    if obj.get("confidence") is not None:
        confidence = _confidence_array(obj["confidence"], positions.shape[:2], source)
    metadata = obj.get("metadata") or {}
    if not isinstance(metadata, dict):
        raise SequenceFormatError('"metadata" must be an object', source=source)
    return SkeletonSequence(fps, layout, positions, confidence, metadata)


def write_json(seq: SkeletonSequence, path: Path) -> None:
    Path(path).write_text(json.dumps(sequence_to_dict(seq), separators=(",", ":"), allow_nan=False))


def read_json(path: Path, text: str) -> SkeletonSequence:
    """Parse ``text`` (the content of ``path``) as a skeleton-sequence document."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SequenceFormatError(
            f"invalid JSON: {exc.msg} (column {exc.colno})", source=path, line=exc.lineno
        ) from None
    except RecursionError:
        raise SequenceFormatError("JSON nested too deeply", source=path) from None
    return sequence_from_dict(obj, source=path)
