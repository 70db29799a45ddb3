"""Where the floor is in a depth image: how far the camera is pitched.

INPUT: a depth image (H, W) uint16 mm (0 = no reading) and the depth camera's intrinsics.
OUTPUT: the floor plane in camera space — its unit normal, pointing up, and the camera's
height above it — or None when the image shows no floor.

Why: the coach measures segment directions against the camera's +Y, which is up only for a
level camera. Pitched, every direction tilts by as much (UI-PRMD, references from a level
camera: standard-or-not judged right 0.775 level, 0.753 at 10°, 0.698 at 20°; see the
README's camera guide). The Kinect SDK reports its floor plane (FloorClipPlane) for this
reason; a RealSense camera reports none, but its depth image shows the floor. The worker
turns the fused skeleton by the floor's tilt (:meth:`Floor.levelling`), as a level camera
would have seen it. Levelling by the body itself was tried and not kept: the body's
standing axis moves with the exercise's stance (docs/coach-notes.md); the floor does not.

Method: the lower half of the image, every 4th pixel, back-projected. RANSAC over planes
through three of those points whose normal lies within :data:`MAX_TILT_DEG` of +Y (a floor,
not a wall or the body standing on it) and with almost nothing beneath it (nothing is seen
through a floor: a plane tilted across the corner where a wall meets the floor is not one),
inliers within :data:`INLIER_M`. The plane with the most inliers is refitted by least
squares to them, and accepted when they are at least :data:`MIN_SHARE` of the points with a
reading. Seeded, so one image gives one answer. With depth noise growing as the square of
the range, a floor pitched 12° comes out 11.99° at 2 mm × (z / 1 m)², 11.86° at 5 mm and
11.01° at 10 mm (σ at 4 m: 3, 8 and 16 cm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.camera import Intrinsics

MAX_TILT_DEG = 40.0  # a floor's normal is at most this far from the camera's +Y
INLIER_M = 0.03  # a point this near the plane is on it
MIN_SHARE = 0.2  # of the lower half's points with a reading, the floor holds this many
MAX_BENEATH = 0.02  # the share of points a floor may have beneath it (noise, not things)
STRIDE = 4  # every STRIDE-th pixel, in both directions
TRIALS = 200
LOOK_EVERY_S = 2.0  # a stream's floor is looked for this often (13 ms a look)
MOVED_DEG = 1.0  # a floor further than this from the one held: the camera was moved


@dataclass(frozen=True)
class Floor:
    normal: np.ndarray  # (3,) unit, pointing from the floor up, camera space
    height_m: float  # the camera's distance above the floor

    @property
    def pitch_deg(self) -> float:
        """How far the camera looks down (positive) or up (negative), degrees."""
        return float(np.degrees(np.arctan2(-self.normal[2], self.normal[1])))

    @property
    def roll_deg(self) -> float:
        """How far the camera is turned about its optical axis, degrees."""
        return float(np.degrees(np.arctan2(self.normal[0], self.normal[1])))

    def angles(self) -> dict[str, float]:
        """Pitch and roll to a tenth of a degree, as the status and ``kinefit fuse`` give them."""
        return {
            "camera_pitch_deg": round(self.pitch_deg, 1) + 0.0,  # + 0.0: no "-0.0"
            "camera_roll_deg": round(self.roll_deg, 1) + 0.0,
        }

    @property
    def tilt_deg(self) -> float:
        """How far the floor's normal is from the camera's +Y, degrees."""
        return float(np.degrees(np.arccos(np.clip(self.normal[1], -1.0, 1.0))))

    def levelling(self) -> np.ndarray:
        """The rotation (3, 3) of camera space, about the camera, by the shortest way that
        turns the floor's normal onto +Y: camera space as a level camera would see it."""
        up = np.array([0.0, 1.0, 0.0])
        axis = np.cross(self.normal, up)
        s, c = float(np.linalg.norm(axis)), float(self.normal @ up)
        if s < 1e-12:
            return np.eye(3)
        k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
        return np.eye(3) + k + k @ k * ((1.0 - c) / s**2)


def fit_floor(depth_mm: np.ndarray, intrinsics: Intrinsics) -> Floor | None:
    """The floor seen in ``depth_mm``, None where the lower half shows no plane like one."""
    height, width = depth_mm.shape
    v, u = np.mgrid[height // 2 : height : STRIDE, 0:width:STRIDE]
    z = depth_mm[v, u].astype(np.float64) / 1000.0
    seen = z > 0
    if seen.sum() < 50:
        return None
    points = intrinsics.backproject(np.stack([u[seen], v[seen]], axis=-1), z[seen])
    rng = np.random.default_rng(0)
    a, b, c = (points[rng.integers(0, len(points), TRIALS)] for _ in range(3))
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    usable = lengths > 1e-9
    normals = normals[usable] / lengths[usable, None]
    normals *= np.sign(normals[:, 1:2] + 1e-12)  # pointing up
    offsets = -np.einsum("ij,ij->i", normals, a[usable])
    floorlike = normals[:, 1] >= np.cos(np.radians(MAX_TILT_DEG))
    if not floorlike.any():
        return None
    normals, offsets = normals[floorlike], offsets[floorlike]
    heights = points @ normals.T + offsets  # (N, planes): above each plane, metres
    counts = (np.abs(heights) < INLIER_M).sum(axis=0)
    beneath = (heights < -INLIER_M).sum(axis=0)  # nothing is seen through a floor
    counts[beneath > MAX_BENEATH * len(points)] = 0
    best = int(np.argmax(counts))
    inliers = points[np.abs(points @ normals[best] + offsets[best]) < INLIER_M]
    if len(inliers) < MIN_SHARE * len(points):
        return None
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]
    normal *= np.sign(normal[1])
    return Floor(normal, float(abs(normal @ centre)))


class FloorTracker:
    """The floor of a stream of depth images, and its skeletons levelled by it.

    The floor is looked for every :data:`LOOK_EVERY_S` and held until one further than
    :data:`MOVED_DEG` from it is seen (the camera was moved), so the fit's noise does not
    shake the skeleton; a look that finds none (the person in front of it) keeps it too. A
    tilt under :data:`MOVED_DEG`, or no floor seen, leaves positions as they are."""

    def __init__(self) -> None:
        self.floor: Floor | None = None
        self._looked = -math.inf  # stream time of the last look
        self._rotation: np.ndarray | None = None  # the floor's levelling, when not level

    def look(self, depth_mm: np.ndarray | None, intrinsics: Intrinsics, timestamp: float) -> None:
        if depth_mm is None or timestamp - self._looked < LOOK_EVERY_S:
            return
        self._looked = timestamp
        seen = fit_floor(depth_mm, intrinsics)
        if seen is None:
            return
        held = self.floor
        if held is None or np.degrees(np.arccos(min(1.0, seen.normal @ held.normal))) > MOVED_DEG:
            self.floor = seen
            self._rotation = seen.levelling() if seen.tilt_deg > MOVED_DEG else None

    @property
    def rotation(self) -> np.ndarray:
        """The rotation (3, 3) that :meth:`levelled` applies now."""
        return np.eye(3) if self._rotation is None else self._rotation

    def levelled(self, positions: np.ndarray) -> np.ndarray:
        """Positions (..., 3) as a level camera would see them, turned about the camera."""
        return positions if self._rotation is None else positions @ self._rotation.T
