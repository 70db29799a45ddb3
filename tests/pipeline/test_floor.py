"""The floor in a depth image: the camera's pitch and height."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.camera import KINECT_V2_DEPTH
from pipeline.floor import fit_floor
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession


def _floor_image(height_m: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """Depth (mm) of a bare floor seen by a camera ``height_m`` above it, pitched down
    ``pitch_deg`` and rolled ``roll_deg``, out to 8 m."""
    p, r = np.radians(pitch_deg), np.radians(roll_deg)
    up = np.array([np.sin(r) * np.cos(p), np.cos(r) * np.cos(p), -np.sin(p)])
    rays = KINECT_V2_DEPTH.pixel_rays()
    along = rays @ up
    with np.errstate(divide="ignore"):
        depth = np.where(along < 0, -height_m / along, 0.0)
    return np.where(depth < 8.0, depth * 1000, 0).astype(np.uint16)


@pytest.mark.parametrize(("pitch", "roll"), [(0.0, 0.0), (15.0, 0.0), (-10.0, 0.0), (20.0, 5.0)])
def test_a_pitched_cameras_floor_gives_its_pitch_roll_and_height(pitch, roll):
    floor = fit_floor(_floor_image(1.1, pitch, roll), KINECT_V2_DEPTH)
    assert floor is not None
    assert floor.pitch_deg == pytest.approx(pitch, abs=0.3)
    assert floor.roll_deg == pytest.approx(roll, abs=0.3)
    assert floor.height_m == pytest.approx(1.1, abs=0.01)


def test_the_simulators_level_camera_over_a_person_on_the_floor():
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=3))
    frame = next(session.frames()).frame
    floor = fit_floor(frame.depth, frame.camera.depth)
    assert floor is not None
    assert abs(floor.pitch_deg) < 0.5 and abs(floor.roll_deg) < 0.5
    assert floor.height_m == pytest.approx(0.8, abs=0.02)  # the simulator's sensor height


def test_no_floor_in_view_is_none():
    wall = np.full((KINECT_V2_DEPTH.height, KINECT_V2_DEPTH.width), 2000, np.uint16)
    assert fit_floor(wall, KINECT_V2_DEPTH) is None
    assert fit_floor(np.zeros_like(wall), KINECT_V2_DEPTH) is None


def test_a_noisy_floor_is_still_found():
    """Depth noise growing with the square of the range (2 mm at 1 m, 32 mm at 4 m), as a
    stereo camera's does."""
    depth = _floor_image(1.1, 12.0).astype(np.float64)
    noise = np.random.default_rng(5).standard_normal(depth.shape) * 0.002 * (depth / 1000) ** 2
    noisy = np.where(depth > 0, depth + 1000 * noise, 0).astype(np.uint16)
    floor = fit_floor(noisy, KINECT_V2_DEPTH)
    assert floor is not None and floor.pitch_deg == pytest.approx(12.0, abs=0.5)
