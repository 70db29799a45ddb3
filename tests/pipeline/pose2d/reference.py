"""The recorded MediaPipe reference (tests/data/pose2d) and the models the tests need.

The tests use the real converted models from the cache; ``make test`` builds them first
(``kinefit models build``), so a missing cache is a failure with the command to run, not a
skip.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from skimage import color, data

from pipeline.pose2d.cache import CachedModel, verify
from pipeline.pose2d.errors import ModelCacheError

REFERENCE = Path(__file__).resolve().parents[2] / "data" / "pose2d" / "reference.json"


def cached_models() -> dict[str, CachedModel]:
    try:
        return verify()
    except ModelCacheError as exc:
        pytest.fail(f"the pose models are needed: {exc} (make test does this)", pytrace=False)


def reference_cases() -> list[dict]:
    return json.loads(REFERENCE.read_text())["cases"]


def case_image(case: dict) -> np.ndarray:
    """The BGR image of a reference case, made as make_reference.py made it."""
    picture = getattr(data, case["image"])()
    if picture.ndim == 2:
        picture = color.gray2rgb(picture).astype(np.uint8)
    if case["crop"] is not None:
        top, bottom, left, right = case["crop"]
        picture = picture[top:bottom, left:right]
    return np.ascontiguousarray(picture[:, :, ::-1])


def mirrored_pixel(case: dict, index: int) -> np.ndarray:
    """Where MediaPipe found BlazePose keypoint ``index`` in the case's image, in that image
    flipped left to right (the pipeline's mirror image)."""
    u, v = case["pixels"][index]
    return np.array([case["width"] - 1 - u, v])


def assert_shoulders_on_their_own_side(body: np.ndarray, rig, case: dict) -> None:
    """A fused kinefit15 ``body`` (in ``rig``'s depth frame) of the person in ``case``'s
    photo keeps their left and right: each shoulder projects nearer the photo's shoulder of
    its name than half its distance to the other (a swapped skeleton is 90-115 px off)."""
    for joint, own, other in ((3, 11, 12), (6, 12, 11)):  # left, right shoulder
        pixel = rig.color.project(rig.depth_to_color(body[joint]))
        near = np.linalg.norm(pixel - mirrored_pixel(case, own))
        assert near < 0.5 * np.linalg.norm(pixel - mirrored_pixel(case, other)), (joint, near)


def astronaut_video(path: Path, frames: int, fps: float = 15.0, sway: float = 0.0) -> Path:
    """The first reference case's photo (an astronaut facing the camera) as an mp4 of
    ``frames`` frames, moved up to ``sway`` pixels side to side (a person standing still)."""
    import cv2

    image = case_image(reference_cases()[0])
    height, width = image.shape[:2]
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, (width, height))
    assert writer.isOpened()
    for i in range(frames):
        if sway:
            shift = np.float32([[1, 0, sway * np.sin(i / 3)], [0, 1, 0]])
            frame = cv2.warpAffine(image, shift, (width, height), borderMode=cv2.BORDER_REPLICATE)
        else:
            frame = image
        writer.write(frame)
    writer.release()
    return path
