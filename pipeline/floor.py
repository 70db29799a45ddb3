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

Method: the lower half of the image, every 4th pixel, back-projected; RANSAC over planes
through three of those points whose normal lies within :data:`MAX_TILT_DEG` of +Y (a floor,
not a wall or the body standing on it), inliers within :data:`INLIER_M`; the plane with the
most inliers refitted by least squares to them, accepted when they are at least
:data:`MIN_SHARE` of the points with a reading. Seeded, so one image gives one answer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.camera import Intrinsics

MAX_TILT_DEG = 40.0  # a floor's normal is at most this far from the camera's +Y
INLIER_M = 0.03  # a point this near the plane is on it
MIN_SHARE = 0.2  # of the lower half's points with a reading, the floor holds this many
STRIDE = 4  # every STRIDE-th pixel, in both directions
TRIALS = 200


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
    counts = (np.abs(points @ normals.T + offsets) < INLIER_M).sum(axis=0)
    best = int(np.argmax(counts))
    inliers = points[np.abs(points @ normals[best] + offsets[best]) < INLIER_M]
    if len(inliers) < MIN_SHARE * len(points):
        return None
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][-1]
    normal *= np.sign(normal[1])
    return Floor(normal, float(abs(normal @ centre)))
