"""NTU RGB+D's ``.skeleton`` files (Shahroudy et al., CVPR 2016; NTU RGB+D 120): the Kinect
v2 SDK's bodies, frame by frame, as the dataset ships them.

INPUT: text, whitespace-separated. The frame count; then per frame the body count and per
body one line of ten numbers (tracking id, clipped edges, both hands' confidence and state,
restricted, lean x and y, tracking state), the joint count (25, ``JointType`` order) and
per joint one line of twelve (x, y, z in camera space metres; the joint in the depth and
in the colour image; its orientation quaternion w, x, y, z; its tracking state). 30 Hz.
OUTPUT: a ``kinect_v2_25`` :class:`SkeletonSequence` of one person.

WHY one person: the coach follows one. It is the tracking id seen in most frames (a
bystander or a second performer is seen in fewer, or in as many and moving less); in
a frame without it the person is missing, never swapped for whoever else is there.
Tracking state becomes confidence as in the SDK export (:mod:`pipeline.io.kinect_export`).
The file name's ``SsssCcccPpppRrrrAaaa`` gives setup, camera, performer (the ``subject``
the coach's calibration across persons goes by), replication and action.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from pipeline.errors import SequenceFormatError
from pipeline.io.kinect_export import STATE_CONFIDENCE
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import KINECT_V2_25

FPS = 30.0
BODY_FIELDS = 10
JOINT_FIELDS = 12
_NAME = re.compile(r"S(\d{3})C(\d{3})P(\d{3})R(\d{3})A(\d{3})", re.IGNORECASE)


def looks_like_ntu(text: str) -> bool:
    """Whether ``text`` opens as an NTU skeleton file: a frame count, a body count, then a
    body line of ten numbers or the next frame's body count."""
    rows: list[list[str]] = []
    for line in text.splitlines():
        if line.strip():
            rows.append(line.split())
            if len(rows) == 3:
                break
    if not rows or len(rows[0]) != 1 or not rows[0][0].isdigit():
        return False
    if len(rows) == 1:  # a lone count: read as this format, to say what is missing
        return True
    return len(rows[1]) == 1 and (len(rows) == 2 or len(rows[2]) in (1, BODY_FIELDS))


class _Lines:
    """The file's non-blank lines, split, each with its 1-based line number for errors."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.rows = [
            (n, line.split()) for n, line in enumerate(text.splitlines(), 1) if line.strip()
        ]
        self.at = 0

    def take(self, width: int, what: str) -> tuple[int, list[str]]:
        if self.at == len(self.rows):
            raise SequenceFormatError(f"file ends where {what} should follow", source=self.path)
        line_no, fields = self.rows[self.at]
        self.at += 1
        if len(fields) != width:
            raise SequenceFormatError(
                f"{what}: expected {width} numbers, found {len(fields)}",
                source=self.path,
                line=line_no,
            )
        return line_no, fields

    def count(self, what: str, exactly: int | None = None) -> int:
        line_no, (field,) = self.take(1, what)
        if not field.isdigit() or (exactly is not None and int(field) != exactly):
            wanted = f" {exactly}" if exactly is not None else " a count ≥ 0"
            raise SequenceFormatError(
                f"{what}: expected{wanted}, found {field[:40]!r}", source=self.path, line=line_no
            )
        return int(field)


def _numbers(fields: list[str], path: Path, line: int) -> list[float]:
    try:
        return [float(f) for f in fields]
    except ValueError:
        bad = next(f for f in fields if not _is_number(f))
        raise SequenceFormatError(f"{bad[:40]!r} is not a number", source=path, line=line) from None


def _is_number(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def read_ntu_skeleton(path: Path, text: str) -> SkeletonSequence:
    """Parse ``text`` (the content of ``path``) as an NTU RGB+D skeleton file."""
    lines = _Lines(path, text)
    n_frames = lines.count("the frame count")
    if n_frames == 0:
        raise SequenceFormatError("no frames (the frame count is 0)", source=path)
    bodies: list[dict[str, np.ndarray]] = []  # per frame: tracking id → (25, 4) x, y, z, state
    n_joints = KINECT_V2_25.n_joints
    for frame in range(n_frames):
        seen: dict[str, np.ndarray] = {}
        for _ in range(lines.count(f"frame {frame}: the body count")):
            line_no, body = lines.take(BODY_FIELDS, f"frame {frame}: a body's line")
            lines.count(f"frame {frame}: the joint count", exactly=n_joints)
            table = np.empty((n_joints, 4))
            for j, name in enumerate(KINECT_V2_25.joints):
                line_no, fields = lines.take(JOINT_FIELDS, f"frame {frame}: joint {name}")
                values = _numbers(fields, path, line_no)
                table[j] = values[0], values[1], values[2], values[11]
                if values[11] not in (0.0, 1.0, 2.0):
                    raise SequenceFormatError(
                        f"joint {name}: tracking state {values[11]:g} is not 0, 1 or 2",
                        source=path,
                        line=line_no,
                    )
            seen[body[0]] = table
        bodies.append(seen)
    if lines.at != len(lines.rows):
        line_no, _ = lines.rows[lines.at]
        raise SequenceFormatError(
            f"more lines than the {n_frames} frames the first line counts", source=path,
            line=line_no,
        )  # fmt: skip
    table = _one_person(bodies)
    confidence = STATE_CONFIDENCE[table[..., 3].astype(np.intp)]
    positions = table[..., :3].copy()
    positions[confidence == 0] = np.nan
    return SkeletonSequence(FPS, KINECT_V2_25.name, positions, confidence, _metadata(path, bodies))


def _one_person(bodies: list[dict[str, np.ndarray]]) -> np.ndarray:
    """(T, 25, 4) the body seen in most frames, ties to the one that moves most; NaN (state
    0) where it is not seen."""
    frames_of: dict[str, list[int]] = {}
    for t, seen in enumerate(bodies):
        for body in seen:
            frames_of.setdefault(body, []).append(t)
    out = np.zeros((len(bodies), KINECT_V2_25.n_joints, 4))
    out[..., :3] = np.nan
    if not frames_of:
        return out

    def motion(body: str) -> float:
        xyz = np.stack([bodies[t][body][:, :3] for t in frames_of[body]])
        return float(np.nansum(np.nanvar(xyz, axis=0))) if len(xyz) > 1 else 0.0

    person = max(frames_of, key=lambda body: (len(frames_of[body]), motion(body)))
    for t in frames_of[person]:
        out[t] = bodies[t][person]
    return out


def _metadata(path: Path, bodies: list[dict[str, np.ndarray]]) -> dict:
    metadata: dict = {"dataset": "ntu-rgbd", "bodies": len({b for seen in bodies for b in seen})}
    match = _NAME.search(Path(path).name)
    if match:
        setup, camera, performer, replication, action = (int(g) for g in match.groups())
        metadata |= {
            "setup": setup,
            "camera": camera,
            "subject": performer,
            "replication": replication,
            "action": action,
        }
    return metadata
