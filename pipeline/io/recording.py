"""RGB-D session recordings: everything a capture gave, frame by frame, plus labels.

A :class:`Recording` holds what a Kinect v2 session gives the pipeline (2D keypoints of the
colour image, depth images, the SDK skeleton with tracking states, the camera geometry) and,
when the simulator made it, the ground truth and the rep/exercise/form-error labels. The
simulator writes it; the replay source, ``kinefit fuse`` and the evaluation read it back.

NPZ layout (``kind`` = ``"recording"``, compressed, no pickles): ``timestamps`` (T,),
``keypoints`` (T, K, 2) float32 colour pixels, ``keypoint_confidence`` (T, K),
``skeleton`` (T, 25, 3) float32 depth-camera metres, ``skeleton_state`` (T, 25) int8
(2 tracked, 1 inferred, 0 not tracked), optional ``depth`` (T, H, W) uint16 mm, optional
``truth`` (T, 15, 3) kinefit15 and ``truth_skeleton`` (T, 25, 3), ``reps`` (N, 2) first and
last frame of each rep, and JSON strings ``camera`` and ``metadata``.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.camera import CameraRig
from pipeline.errors import SequenceFormatError
from pipeline.frame import Frame, Keypoints2D, SensorSkeleton
from pipeline.io.kinect_export import STATE_CONFIDENCE
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import KINECT_V2_25, LAYOUTS

KIND = "recording"
SKELETON_LAYOUT = KINECT_V2_25.name


@dataclass(eq=False)
class Recording:
    """A captured (or simulated) RGB-D session; see the module docstring for shapes."""

    fps: float
    camera: CameraRig
    timestamps: np.ndarray
    keypoint_layout: str
    keypoints: np.ndarray
    keypoint_confidence: np.ndarray
    skeleton: np.ndarray
    skeleton_state: np.ndarray
    depth: np.ndarray | None = None
    truth: np.ndarray | None = None
    truth_skeleton: np.ndarray | None = None
    reps: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = len(self.timestamps)
        k = LAYOUTS[self.keypoint_layout].n_joints
        expected = {
            "keypoints": (self.keypoints, (n, k, 2)),
            "keypoint_confidence": (self.keypoint_confidence, (n, k)),
            "skeleton": (self.skeleton, (n, 25, 3)),
            "skeleton_state": (self.skeleton_state, (n, 25)),
        }
        if self.truth is not None:
            expected["truth"] = (self.truth, (n, 15, 3))
        for name, (array, shape) in expected.items():
            if np.shape(array) != shape:
                raise ValueError(f"recording {name} must have shape {shape}, got {np.shape(array)}")
        if self.depth is not None and (self.depth.ndim != 3 or len(self.depth) != n):
            raise ValueError(f"recording depth must be (T, H, W) with T = {n}")
        self.reps = np.asarray(self.reps, dtype=np.int64).reshape(-1, 2)
        # held as stored, so a recording in memory equals the one read back
        self.keypoints = np.asarray(self.keypoints, dtype=np.float32)
        self.keypoint_confidence = np.asarray(self.keypoint_confidence, dtype=np.float32)
        self.skeleton = np.asarray(self.skeleton, dtype=np.float32)
        self.skeleton_state = np.asarray(self.skeleton_state, dtype=np.int8)

    @property
    def n_frames(self) -> int:
        return len(self.timestamps)

    def skeleton_confidence(self) -> np.ndarray:
        """(T, 25) confidence from the tracking state (1 / 0.5 / 0)."""
        return STATE_CONFIDENCE[self.skeleton_state.astype(np.intp)]

    def sensor_sequence(self) -> SkeletonSequence:
        """The sensor skeleton as a sequence, labelled with the session's metadata and reps."""
        metadata = {**self.metadata, "reps": self.reps.tolist()}
        return SkeletonSequence(
            self.fps, SKELETON_LAYOUT, self.skeleton, self.skeleton_confidence(), metadata
        )

    def frame(self, i: int) -> Frame:
        """Frame ``i`` as a source would deliver it (no ground truth in it)."""
        conf = self.skeleton_confidence()[i]
        return Frame(
            index=i,
            timestamp=float(self.timestamps[i]),
            camera=self.camera,
            depth=None if self.depth is None else self.depth[i],
            keypoints=Keypoints2D(
                self.keypoint_layout, self.keypoints[i], self.keypoint_confidence[i]
            ),
            skeleton=SensorSkeleton(SKELETON_LAYOUT, self.skeleton[i], conf),
        )

    def frames(self) -> Iterator[Frame]:
        for i in range(self.n_frames):
            yield self.frame(i)


def write_recording(rec: Recording, path: Path) -> None:
    arrays: dict[str, np.ndarray] = {
        "kind": np.array(KIND),
        "fps": np.array(rec.fps),
        "timestamps": rec.timestamps,
        "keypoint_layout": np.array(rec.keypoint_layout),
        "keypoints": rec.keypoints,
        "keypoint_confidence": rec.keypoint_confidence,
        "skeleton": rec.skeleton,
        "skeleton_state": rec.skeleton_state,
        "reps": rec.reps,
        "camera": np.array(json.dumps(rec.camera.to_dict())),
        "metadata": np.array(json.dumps(rec.metadata, allow_nan=False)),
    }
    for name in ("depth", "truth", "truth_skeleton"):
        value = getattr(rec, name)
        if value is not None:
            arrays[name] = value
    np.savez_compressed(path, **arrays)


def is_recording(arrays: dict[str, np.ndarray]) -> bool:
    return "kind" in arrays and str(arrays["kind"]) == KIND


def recording_from_arrays(path: Path, arrays: dict[str, np.ndarray]) -> Recording:
    """Build a recording from the arrays :func:`write_recording` stores."""
    try:
        return Recording(
            fps=float(arrays["fps"]),
            camera=CameraRig.from_dict(json.loads(str(arrays["camera"]))),
            timestamps=arrays["timestamps"],
            keypoint_layout=str(arrays["keypoint_layout"]),
            keypoints=arrays["keypoints"],
            keypoint_confidence=arrays["keypoint_confidence"],
            skeleton=arrays["skeleton"],
            skeleton_state=arrays["skeleton_state"],
            depth=arrays.get("depth"),
            truth=arrays.get("truth"),
            truth_skeleton=arrays.get("truth_skeleton"),
            reps=arrays["reps"],
            metadata=json.loads(str(arrays["metadata"])),
        )
    except (KeyError, ValueError, TypeError) as exc:
        raise SequenceFormatError(f"not a valid recording ({exc})", source=path) from None
