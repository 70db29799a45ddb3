"""``Pose2D``: what a 2D pose model hands on for one image."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pipeline.frame import Keypoints2D
from pipeline.skeleton import get_layout


@dataclass(frozen=True)
class Pose2D:
    """One person's keypoints in image pixels, in a layout of :mod:`pipeline.skeleton`.

    ``pixels`` (J, 2) (u right, v down), NaN + ``confidence`` 0 where not found;
    ``world`` (J, 3) metres, origin between the hips, image axes (x right, y down, z away
    from the camera), when the model gives it (BlazePose does); ``score`` the model's
    confidence that a person is there; ``tracked`` whether the ROI came from the previous
    frame rather than a detection.
    """

    layout: str
    pixels: np.ndarray
    confidence: np.ndarray
    score: float
    world: np.ndarray | None = None
    tracked: bool = False

    def __post_init__(self) -> None:
        n = get_layout(self.layout).n_joints
        if self.pixels.shape != (n, 2) or self.confidence.shape != (n,):
            raise ValueError(f"Pose2D {self.layout}: pixels {self.pixels.shape}, need ({n}, 2)")
        if self.world is not None and self.world.shape != (n, 3):
            raise ValueError(f"Pose2D {self.layout}: world {self.world.shape}, need ({n}, 3)")

    def mirrored(self, width: int) -> Pose2D:
        """The same pose in the image flipped left to right (``width`` pixels wide): pixels
        u → width − 1 − u and world x → −x, the names kept.

        Why: a 2D model names the person's left and right as they are only in an ordinary
        image, and the pipeline's images are mirror images, as the Kinect v2 delivers them
        (:mod:`pipeline.camera`). So the model is run on the ordinary image and its answer
        mirrored; its world landmarks then have the mirror image's axes, and the body they
        give in camera space is the person's, not their mirror twin (whose forward would
        point backwards in every body-frame feature)."""
        pixels = self.pixels.copy()
        pixels[:, 0] = (width - 1) - pixels[:, 0]
        world = None if self.world is None else self.world * np.array([-1.0, 1.0, 1.0])
        return replace(self, pixels=pixels, world=world)

    def keypoints(self) -> Keypoints2D:
        """As a :class:`~pipeline.frame.Keypoints2D`, for a :class:`~pipeline.frame.Frame`."""
        return Keypoints2D(self.layout, self.pixels.copy(), self.confidence.copy())

    def kinefit15_pixels(self) -> tuple[np.ndarray, np.ndarray]:
        """(15, 2) pixels and (15,) confidence by the layout's joint map."""
        pixels, confidence = get_layout(self.layout).to_kinefit15(
            self.pixels[None], self.confidence[None]
        )
        return pixels[0], confidence[0]
