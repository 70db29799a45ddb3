"""NPZ skeleton sequences: compressed numpy arrays, exact and fast for long recordings.

Keys: ``positions`` (T, J, 3), ``confidence`` (T, J), ``fps`` and ``layout`` (0-d arrays),
``metadata`` (a JSON string), ``kind`` = ``"skeleton_sequence"``. Read with
``allow_pickle=False``, so a hostile file cannot run code.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import LAYOUTS

KIND = "skeleton_sequence"


def write_npz(seq: SkeletonSequence, path: Path) -> None:
    np.savez_compressed(
        path,
        kind=np.array(KIND),
        positions=seq.positions,
        confidence=seq.confidence,
        fps=np.array(seq.fps),
        layout=np.array(seq.layout),
        metadata=np.array(json.dumps(seq.metadata, allow_nan=False)),
    )


def load_npz(path: Path, data: bytes) -> dict[str, np.ndarray]:
    """All arrays of an NPZ archive; a damaged archive is a :class:`SequenceFormatError`."""
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as exc:
        raise SequenceFormatError(
            f"corrupt or truncated NPZ archive ({exc})", source=path
        ) from None


def sequence_from_arrays(path: Path, arrays: dict[str, np.ndarray]) -> SkeletonSequence:
    """Build a sequence from the arrays :func:`write_npz` stores."""
    missing = {"positions", "fps", "layout"} - set(arrays)
    if missing:
        raise SequenceFormatError(
            f"NPZ lacks {', '.join(sorted(missing))}; not a skeleton sequence", source=path
        )
    layout = str(arrays["layout"])
    if layout not in LAYOUTS:
        raise SequenceFormatError(
            f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}", source=path
        )
    try:
        metadata = json.loads(str(arrays["metadata"])) if "metadata" in arrays else {}
        return SkeletonSequence(
            float(arrays["fps"]),
            layout,
            arrays["positions"],
            arrays.get("confidence"),
            metadata,
        )
    except (ValueError, TypeError) as exc:
        raise SequenceFormatError(str(exc), source=path) from None
