"""Write a RealSense recording with librealsense itself: a software device (no camera) whose
depth and colour streams are recorded by ``rs.recorder``, so the source under test plays a
file in librealsense's own format, through the same ``rs.pipeline`` a camera feeds."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyrealsense2 as rs


def intrinsics(width: int, height: int, f: float, ppx: float, ppy: float) -> rs.intrinsics:
    result = rs.intrinsics()
    result.width, result.height, result.fx, result.fy = width, height, f, f
    result.ppx, result.ppy = ppx, ppy
    result.model, result.coeffs = rs.distortion.none, [0.0] * 5
    return result


def extrinsics(rotation: np.ndarray, translation: np.ndarray) -> rs.extrinsics:
    """Depth → colour; librealsense stores the rotation column-major."""
    result = rs.extrinsics()
    result.rotation = [float(v) for v in np.asarray(rotation).T.ravel()]
    result.translation = [float(v) for v in translation]
    return result


def _stream(kind, uid: int, image: np.ndarray, fmt, bpp: int, intr, fps: int) -> rs.video_stream:
    stream = rs.video_stream()
    stream.type, stream.index, stream.uid = kind, 0, uid
    stream.width, stream.height, stream.fps = image.shape[1], image.shape[0], fps
    stream.bpp, stream.fmt, stream.intrinsics = bpp, fmt, intr
    return stream


def write_recording(
    path: Path,
    colors: list[np.ndarray],
    depths: list[np.ndarray],
    color_intrinsics: rs.intrinsics,
    depth_intrinsics: rs.intrinsics,
    depth_to_color: rs.extrinsics,
    depth_scale: float = 0.001,
    fps: int = 30,
    color_format=rs.format.bgr8,
) -> Path:
    """``colors`` (H, W, 3) uint8 and ``depths`` (h, w) uint16 raw units, frame by frame."""
    device = rs.software_device()
    depth_sensor, color_sensor = device.add_sensor("Depth"), device.add_sensor("Color")
    depth_sensor.add_read_only_option(rs.option.depth_units, depth_scale)
    depth_profile = depth_sensor.add_video_stream(
        _stream(rs.stream.depth, 0, depths[0], rs.format.z16, 2, depth_intrinsics, fps)
    )
    color_profile = color_sensor.add_video_stream(
        _stream(rs.stream.color, 1, colors[0], color_format, 3, color_intrinsics, fps)
    )
    depth_profile.register_extrinsics_to(color_profile, depth_to_color)
    recorder = rs.recorder(str(path), device)
    depth_sensor.open(depth_profile)
    color_sensor.open(color_profile)
    for sensor in (depth_sensor, color_sensor):
        sensor.start(lambda frame: None)
    for i, (color, depth) in enumerate(zip(colors, depths, strict=True)):
        for sensor, profile, image, bpp in (
            (depth_sensor, depth_profile, depth, 2),
            (color_sensor, color_profile, color, 3),
        ):
            frame = rs.software_video_frame()
            frame.pixels = np.ascontiguousarray(image)
            frame.stride, frame.bpp = image.shape[1] * bpp, bpp
            frame.timestamp, frame.frame_number = i * 1000.0 / fps, i
            frame.domain = rs.timestamp_domain.hardware_clock
            frame.profile = profile.as_video_stream_profile()
            sensor.on_video_frame(frame)
        # at the camera's pace: real-time playback follows the recording's own clock, and
        # librealsense plays in real time until the reader turns that off just after its
        # start, so frames written 2 ms apart were all gone after a 50 ms stall there (the
        # full suite on two cores once lost all ten); a camera's loses what the stall lasts
        time.sleep(1.0 / fps)
    for sensor in (depth_sensor, color_sensor):
        sensor.stop()
        sensor.close()
    del recorder  # closes the file
    return path
