"""UI-PRMD (Vakanski et al., Data 2018), Kinect v2 part: relative positions + Euler angles
→ absolute joint positions → Kinect v2 camera space.

INPUT: ``.../Positions/mMM_sSS_eEE_positions[_inc].txt[.gz]`` and its twin in ``Angles/``
(found automatically): 22 joints × 3 columns per row, 30 Hz, centimetres and degrees.
OUTPUT: a ``uiprmd22`` :class:`SkeletonSequence` in metres, camera space.

The encoding (data README): columns 0-2 of a row are the waist's absolute position; every
other joint is an offset from its parent in the parent chain's local frame. Walking each
chain from its first joint with R = R(first), abs[j] = R·offset[j] + abs[p], R ← R·R(j)
gives absolute positions with +Y up and the subject's left at +X; Kinect camera space is
(−x, y, −z) / 100.
"""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.io.text import parse_numeric_rows, read_text
from pipeline.rotations import euler_zyx_matrix
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import UIPRMD22

FPS = 30.0
N_COLUMNS = UIPRMD22.n_joints * 3

CHAINS: tuple[tuple[str, ...], ...] = (
    ("waist", "spine", "chest", "neck", "head", "head_tip"),
    ("chest", "left_collar", "left_upper_arm", "left_forearm", "left_hand"),
    ("chest", "right_collar", "right_upper_arm", "right_forearm", "right_hand"),
    ("waist", "left_upper_leg", "left_lower_leg", "left_foot", "left_leg_toes"),
    ("waist", "right_upper_leg", "right_lower_leg", "right_foot", "right_leg_toes"),
)

MOVEMENTS: dict[int, str] = {
    1: "deep_squat",
    2: "hurdle_step",
    3: "inline_lunge",
    4: "side_lunge",
    5: "sit_to_stand",
    6: "standing_active_straight_leg_raise",
    7: "standing_shoulder_abduction",
    8: "standing_shoulder_extension",
    9: "standing_shoulder_internal_external_rotation",
    10: "standing_shoulder_scaption",
}
"""UI-PRMD movement number → Kinefit exercise name."""

_NAME = re.compile(r"m(\d+)_s(\d+)_e(\d+)_(positions|angles)(_inc)?\.txt(\.gz)?$")


def angles_path_for(positions_path: Path) -> Path:
    """The Angles file that belongs to a Positions file (same name, sibling folder)."""
    path = Path(positions_path)
    name = path.name.replace("_positions", "_angles")
    folder = path.parent
    sibling = folder.parent / "Angles" if folder.name == "Positions" else folder
    return sibling / name


def absolute_positions(offsets: np.ndarray, angles_deg: np.ndarray) -> np.ndarray:
    """(T, 22, 3) absolute positions in UI-PRMD's frame (cm) from offsets and angles."""
    index = {name: i for i, name in enumerate(UIPRMD22.joints)}
    rot = euler_zyx_matrix(np.radians(angles_deg))  # (T, 22, 3, 3)
    out = np.full(offsets.shape, np.nan)
    out[:, index["waist"]] = offsets[:, index["waist"]]
    for chain in CHAINS:
        r = rot[:, index[chain[0]]]
        for parent, joint in itertools.pairwise(chain):
            j, p = index[joint], index[parent]
            out[:, j] = np.einsum("tab,tb->ta", r, offsets[:, j]) + out[:, p]
            r = r @ rot[:, j]
    return out


def to_camera_space(positions_cm: np.ndarray) -> np.ndarray:
    """UI-PRMD (x, y, z) cm → Kinect v2 camera space (−x, y, −z) m."""
    return positions_cm * np.array([-1.0, 1.0, -1.0]) / 100.0


def _metadata(path: Path) -> dict:
    match = _NAME.search(path.name)
    if match is None:
        return {"dataset": "ui-prmd"}
    movement = int(match.group(1))
    return {
        "dataset": "ui-prmd",
        "movement": movement,
        "exercise": MOVEMENTS.get(movement, f"m{movement:02d}"),
        "subject": int(match.group(2)),
        "episode": int(match.group(3)),
        "correct": match.group(5) is None,
    }


def read_uiprmd(
    positions_path: Path, text: str | None = None, angles_path: Path | None = None
) -> SkeletonSequence:
    """Load one UI-PRMD repetition as a ``uiprmd22`` sequence in Kinect camera space.

    ``text`` is the positions file's content when the caller has read it already.
    """
    positions_path = Path(positions_path)
    if "_angles" in positions_path.name:
        raise SequenceFormatError(
            "this is a UI-PRMD Angles file; pass the Positions file (the Angles are found"
            " beside it)",
            source=positions_path,
        )
    angles_path = Path(angles_path) if angles_path else angles_path_for(positions_path)
    if angles_path == positions_path:  # read as its own angles, it would load as nonsense
        raise SequenceFormatError(
            "a table of 66 columns is read as UI-PRMD positions, whose Angles file is found"
            " by the name: call it …_positions.txt, with …_angles.txt beside it or in"
            " ../Angles",
            source=positions_path,
        )
    if not angles_path.is_file():
        raise SequenceFormatError(
            f"UI-PRMD positions need their Angles file, expected at {angles_path}",
            source=positions_path,
        )
    if text is None:
        text = read_text(positions_path)
    offsets, _ = parse_numeric_rows(text, source=positions_path, n_columns=N_COLUMNS)
    angles, _ = parse_numeric_rows(read_text(angles_path), source=angles_path, n_columns=N_COLUMNS)
    if len(offsets) != len(angles):
        raise SequenceFormatError(
            f"{len(offsets)} position rows but {len(angles)} angle rows in {angles_path}",
            source=positions_path,
        )
    n = len(offsets)
    absolute = absolute_positions(offsets.reshape(n, -1, 3), angles.reshape(n, -1, 3))
    return SkeletonSequence(
        FPS, UIPRMD22.name, to_camera_space(absolute), None, _metadata(positions_path)
    )
