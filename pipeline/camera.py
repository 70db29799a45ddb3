"""Camera geometry of an RGB-D sensor: intrinsics, the depth→colour extrinsic, projection.

One module serves the simulator (rendering, projecting truth) and the lift (paper Eq. 3-5):
depth pixel (u, v) with depth Z → depth-camera point, → colour camera by
``P_color = R·P_depth + t`` (``T_color_depth``), → colour pixel by ``K_color``.

Conventions. Points are metres in Kinect v2 camera space: +X to the sensor's left, +Y up,
+Z out of the sensor. Images are as the Kinect v2 delivers them, a mirror image with u to
the right and v down, so ``u = cx + fx·X/Z`` and ``v = cy − fy·Y/Z``; a subject facing the
sensor has their left side (−X) on the image's left, as in a mirror.

Default values (Kinect v2, typical; per-device values differ by a few pixels, read them
from a device or calibration file where one exists): depth 512×424, fx ≈ fy ≈ 365.5,
cx ≈ 254.9, cy ≈ 205.4; colour 1920×1080, fx ≈ fy ≈ 1081.4, cx = 959.5, cy = 539.5
(../shared/SENSORS.md). The colour camera sits beside the depth camera on the sensor's front
bar; the default baseline of 52 mm along X with no rotation is an approximate typical
value, not a measured one.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of one camera (pixels); no lens distortion."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def project(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) camera points → (..., 2) pixels (u, v); NaN where Z ≤ 0."""
        points = np.asarray(points, dtype=np.float64)
        z = points[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(z > 0, 1.0 / z, np.nan)
        return np.stack(
            [self.cx + self.fx * points[..., 0] * inv, self.cy - self.fy * points[..., 1] * inv],
            axis=-1,
        )

    def backproject(self, pixels: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """(..., 2) pixels with (...) depth Z in metres → (..., 3) camera points (Eq. 3)."""
        pixels = np.asarray(pixels, dtype=np.float64)
        depth = np.asarray(depth, dtype=np.float64)
        x = (pixels[..., 0] - self.cx) * depth / self.fx
        y = -(pixels[..., 1] - self.cy) * depth / self.fy
        return np.stack([x, y, depth], axis=-1)

    def pixel_rays(self) -> np.ndarray:
        """(height, width, 3) rays through pixel centres, scaled so that Z = 1."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return self.backproject(np.stack([u, v], axis=-1), np.ones((self.height, self.width)))

    def contains(self, pixels: np.ndarray) -> np.ndarray:
        """(...) bool: pixel inside the image."""
        u, v = pixels[..., 0], pixels[..., 1]
        return (u >= 0) & (u <= self.width - 1) & (v >= 0) & (v <= self.height - 1)


KINECT_V2_DEPTH = Intrinsics(512, 424, 365.5, 365.5, 254.9, 205.4)
KINECT_V2_COLOR = Intrinsics(1920, 1080, 1081.4, 1081.4, 959.5, 539.5)


def _default_extrinsic() -> np.ndarray:
    transform = np.eye(4)
    transform[0, 3] = -0.052
    return transform


@dataclass(frozen=True)
class CameraRig:
    """A depth camera and a colour camera fixed to each other.

    ``T_color_depth`` (4×4) maps depth-camera points into the colour camera's frame.
    """

    depth: Intrinsics = KINECT_V2_DEPTH
    color: Intrinsics = KINECT_V2_COLOR
    T_color_depth: np.ndarray = field(default_factory=_default_extrinsic)

    def depth_to_color(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) depth-camera points → colour-camera points (paper Eq. 4)."""
        r, t = self.T_color_depth[:3, :3], self.T_color_depth[:3, 3]
        return np.asarray(points) @ r.T + t

    def color_to_depth(self, points: np.ndarray) -> np.ndarray:
        """(..., 3) colour-camera points → depth-camera points."""
        r, t = self.T_color_depth[:3, :3], self.T_color_depth[:3, 3]
        return (np.asarray(points) - t) @ r

    def to_dict(self) -> dict:
        """Plain numbers, for recordings and JSON."""
        return {
            "depth": vars(self.depth).copy(),
            "color": vars(self.color).copy(),
            "T_color_depth": self.T_color_depth.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> CameraRig:
        return cls(
            Intrinsics(**data["depth"]),
            Intrinsics(**data["color"]),
            np.array(data["T_color_depth"], dtype=np.float64),
        )
