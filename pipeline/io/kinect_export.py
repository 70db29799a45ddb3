"""The Kinect v2 SDK body export, as KIMORE (Capecci et al., IEEE TNSRE 2019) ships it.

INPUT: CSV, one row per frame, 100 columns = 25 joints (``JointType`` order) × (x, y, z,
tracking state), camera space in metres, 30 Hz; blank leading lines and a trailing comma on
every row are part of the format. Other tools save the same joints without the states, 75
columns of x, y, z: read as tracked wherever a value is given. OUTPUT: a ``kinect_v2_25``
:class:`SkeletonSequence`.

Tracking state becomes confidence: 2 tracked → 1, 1 inferred → 0.5 (the SDK guessed the
joint, often wrongly under occlusion), 0 not tracked → missing (NaN, confidence 0).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.io.text import parse_numeric_rows
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import KINECT_V2_25

FPS = 30.0
N_COLUMNS = KINECT_V2_25.n_joints * 4
N_XYZ_COLUMNS = KINECT_V2_25.n_joints * 3
WIDTHS = (N_COLUMNS, N_XYZ_COLUMNS)
STATE_CONFIDENCE = np.array([0.0, 0.5, 1.0])
"""Confidence by tracking state (index 0, 1, 2)."""

_KIMORE_NAME = re.compile(r"JointPositionExercise(\d+)", re.IGNORECASE)


def read_kinect_export(path: Path, text: str) -> SkeletonSequence:
    """Parse ``text`` (the content of ``path``) as a Kinect v2 body export."""
    if "jointorientation" in Path(path).name.lower():  # 25 quaternions: 100 columns too
        raise SequenceFormatError(
            "joint orientations (KIMORE's JointOrientation files) hold no positions: pass"
            " the JointPosition file of the same take",
            source=path,
        )
    table, line_numbers = parse_numeric_rows(text, source=path, n_columns=WIDTHS)
    n = len(table)
    if (
        table.shape[1] == N_XYZ_COLUMNS
    ):  # no states: a joint given is tracked, one left empty is not
        xyz = table.reshape(n, KINECT_V2_25.n_joints, 3)
        table = np.concatenate([xyz, 2.0 * np.isfinite(xyz).all(-1, keepdims=True)], axis=-1)
    table = table.reshape(n, KINECT_V2_25.n_joints, 4)
    states = table[..., 3]
    valid = np.isin(states, np.arange(len(STATE_CONFIDENCE)))
    if not valid.all():
        row, joint = np.argwhere(~valid)[0]
        raise SequenceFormatError(
            f"joint {KINECT_V2_25.joints[joint]}: tracking state {states[row, joint]:g}"
            " is not 0, 1 or 2",
            source=path,
            line=int(line_numbers[row]),
        )
    confidence = STATE_CONFIDENCE[states.astype(np.intp)]
    positions = table[..., :3].copy()
    positions[confidence == 0] = np.nan
    metadata: dict = {"dataset": "kinect_v2_export"}
    match = _KIMORE_NAME.search(Path(path).name)
    if match:
        metadata = {"dataset": "kimore", "kimore_exercise": int(match.group(1))}
    return SkeletonSequence(FPS, KINECT_V2_25.name, positions, confidence, metadata)
