"""``SkeletonSequence``: the value every file format, loader and stage hands around.

A sequence is a recording of one body: ``positions`` (T, J, 3) in metres (Kinect v2 camera
space), ``confidence`` (T, J) in [0, 1], for a named joint layout at a fixed frame rate.
The invariant checked at construction: a missing joint is NaN in all three coordinates with
confidence 0, so no stage ever mistakes a silent zero for a point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.skeleton import KINEFIT15, Layout, get_layout

MAX_COORDINATE = 1e6
"""A coordinate beyond this is a glitch, read as a missing joint like an infinity: no
unit a body's position is written in gets there (millimetres put a person a few thousand
from the sensor), and squared, a value such as 1e300 overflows every distance computed
from it (a file with one scored with another joint's range of motion)."""

STATED_FPS = (0.1, 1000.0)
"""The frame rates a file may state: outside them the number is a mistake (0.001 put every
rep of a take at frame 0; 1e9 made a take of minutes too short for any rep), refused by
the readers with the file named rather than scored."""


@dataclass(eq=False)
class SkeletonSequence:
    """A skeleton recording.

    Parameters
    ----------
    fps : frames per second (> 0).
    layout : name of a layout in :data:`pipeline.skeleton.LAYOUTS`.
    positions : (T, J, 3) float, metres; NaN where a joint is missing (also where a
        coordinate is not finite or beyond :data:`MAX_COORDINATE`).
    confidence : (T, J) float in [0, 1]; defaults to 1 for present joints, 0 for missing.
    metadata : JSON-serialisable facts about the recording (source, subject, exercise...).
    """

    fps: float
    layout: str
    positions: np.ndarray
    confidence: np.ndarray | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        layout = get_layout(self.layout)
        self.fps = float(self.fps)
        if not math.isfinite(self.fps) or self.fps <= 0:
            raise ValueError(f"fps must be a positive number, got {self.fps}")
        positions = np.array(self.positions, dtype=np.float64)
        if positions.ndim != 3 or positions.shape[1:] != (layout.n_joints, 3):
            raise ValueError(
                f"positions must have shape (T, {layout.n_joints}, 3) for layout {layout.name},"
                f" got {positions.shape}"
            )
        with np.errstate(invalid="ignore"):
            missing = ~(np.abs(positions) <= MAX_COORDINATE).all(axis=2)  # NaN, inf, glitches
        positions[missing] = np.nan
        if self.confidence is None:
            confidence = np.ones(positions.shape[:2])
        else:
            confidence = np.array(self.confidence, dtype=np.float64)
            if confidence.shape != positions.shape[:2]:
                raise ValueError(
                    f"confidence must have shape {positions.shape[:2]}, got {confidence.shape}"
                )
            if (
                not np.isfinite(confidence).all()
                or (confidence < 0).any()
                or (confidence > 1).any()
            ):
                raise ValueError("confidence values must be finite and within [0, 1]")
        confidence[missing] = 0.0
        self.positions = positions
        self.confidence = confidence

    @property
    def layout_spec(self) -> Layout:
        return get_layout(self.layout)

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]

    @property
    def n_joints(self) -> int:
        return self.positions.shape[1]

    @property
    def duration(self) -> float:
        """Seconds covered by the frames (T / fps)."""
        return self.n_frames / self.fps

    def to_kinefit15(self) -> SkeletonSequence:
        """The same recording in the canonical kinefit15 layout (itself if already so)."""
        if self.layout == KINEFIT15:
            return self
        positions, confidence = self.layout_spec.to_kinefit15(self.positions, self.confidence)
        metadata = {**self.metadata, "converted_from": self.layout}
        return SkeletonSequence(self.fps, KINEFIT15, positions, confidence, metadata)

    def slice(self, start: int, stop: int) -> SkeletonSequence:
        """Frames ``start:stop`` as a new sequence (a rep cut out of a longer recording)."""
        return SkeletonSequence(
            self.fps,
            self.layout,
            self.positions[start:stop],
            self.confidence[start:stop],
            dict(self.metadata),
        )
