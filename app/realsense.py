"""The ``realsense`` source: an Intel RealSense depth camera, or a recording of one, through
librealsense (``pyrealsense2``, the ``realsense`` extra: ``pip install -e '.[realsense]'``).

librealsense's conventions are not the pipeline's (:mod:`pipeline.camera`), so each frame is
converted as it arrives:

- **images**: flipped left to right into the Kinect v2's mirror image; a principal point
  ``ppx`` becomes ``width − 1 − ppx`` (the 2D model is handed the ordinary image again by
  the worker, so it names left and right as they are);
- **camera space**: librealsense's (x right, y down, z forward) turned half a turn about z,
  ``(x, y, z) → (−x, −y, z)``, which is the Kinect's (+X the sensor's left, +Y up): a proper
  rotation, so the person keeps their handedness; the depth→colour extrinsic turns with it,
  ``R → M·R·M``, ``t → M·t``;
- **depth** in millimetres (the device's depth unit, 1 mm on the D400s, × its raw values),
  left in the depth camera's own image: the lift registers it into the colour image
  through the extrinsic, as for the Kinect (paper Eq. 3-5);
- **colour** as BGR (``bgr8`` as is, ``rgb8`` reordered; other formats are refused).

Lens distortion is ignored: the D400 depth stream has none and its colour camera's is
small. A live camera is opened at 640×480, 30 Hz for both streams and paces itself; a
recording (librealsense's ``.bag``, or ``.db3`` from version 2.56 on) is played as fast as
the worker takes it, looped like a replay.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from pipeline.camera import CameraRig, Intrinsics
from pipeline.errors import KinefitError
from pipeline.frame import Frame

TURN = np.diag([-1.0, -1.0, 1.0])  # librealsense camera axes → the Kinect's
RECORDING_SUFFIXES = (".bag", ".db3")  # librealsense's recordings: ROS 1 bag, ROS 2 (2.56+)
RECORDING_HEADERS = (b"#ROSBAG V2.0", b"SQLite format 3\x00")  # how those files begin
LIVE_SIZE, LIVE_FPS = (640, 480), 30
WAIT_MS = 5000  # a live camera that sends nothing this long has stopped
POLL_MS = 100  # how often a recording is asked whether it has ended


def check_recording(path: str) -> None:
    """Raise, naming the file, unless it begins as a librealsense recording does: without
    this, any file was taken and librealsense then failed to open it every few seconds, for
    ever ("Failed to create ros reader: Error reading version line"). Needs no librealsense,
    which the web process may lack."""
    try:
        with open(path, "rb") as file:
            head = file.read(max(map(len, RECORDING_HEADERS)))
    except OSError as exc:
        raise KinefitError(f"{path}: {exc.strerror or exc}") from None
    if not head.startswith(RECORDING_HEADERS):
        raise KinefitError(
            f"{path}: not a RealSense recording (a ROS bag, .bag, or ROS 2 .db3 as"
            " librealsense writes them)"
        )


def _rs() -> Any:
    try:
        import pyrealsense2
    except ImportError:
        raise KinefitError(
            "the realsense source needs librealsense's Python package:"
            " pip install -e '.[realsense]'"
        ) from None
    return pyrealsense2


def mirrored_intrinsics(intrinsics: Any) -> Intrinsics:
    """A librealsense ``rs2_intrinsics`` as the pipeline's, for the image flipped left to
    right."""
    width, height = intrinsics.width, intrinsics.height
    return Intrinsics(
        width, height, intrinsics.fx, intrinsics.fy, width - 1 - intrinsics.ppx, intrinsics.ppy
    )


def rig_from(depth: Any, color: Any, extrinsics: Any) -> CameraRig:
    """The pipeline's camera rig from librealsense's depth and colour intrinsics and the
    depth→colour extrinsics (its rotation is stored column-major)."""
    rotation = np.array(extrinsics.rotation, dtype=np.float64).reshape(3, 3).T
    transform = np.eye(4)
    transform[:3, :3] = TURN @ rotation @ TURN
    transform[:3, 3] = TURN @ np.array(extrinsics.translation, dtype=np.float64)
    return CameraRig(mirrored_intrinsics(depth), mirrored_intrinsics(color), transform)


def _bgr(rs: Any, frame: Any) -> np.ndarray:
    image = np.asanyarray(frame.get_data())
    kind = frame.get_profile().format()
    if kind == rs.format.bgr8:
        return image
    if kind == rs.format.rgb8:
        return image[:, :, ::-1]
    raise KinefitError(f"realsense: colour format {kind} is not supported (bgr8 or rgb8)")


def _millimetres(raw: np.ndarray, depth_scale: float) -> np.ndarray:
    if abs(depth_scale - 0.001) < 1e-9:
        return raw
    return np.clip(np.rint(raw * (depth_scale * 1000.0)), 0, 65535).astype(np.uint16)


def _mirrored(image: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(image[:, ::-1])


class RealSenseStream:
    """An open librealsense pipeline: :meth:`frames` yields the pipeline's frames until the
    recording ends (or, live, the camera stops: an error)."""

    def __init__(self, path: str | None):
        rs = self.rs = _rs()
        config = rs.config()
        if path is not None:
            config.enable_device_from_file(str(path), repeat_playback=False)
        else:
            if len(rs.context().query_devices()) == 0:  # pipeline.start would wait seconds
                raise KinefitError("realsense camera: none connected")
            config.enable_stream(rs.stream.depth, *LIVE_SIZE, rs.format.z16, LIVE_FPS)
            config.enable_stream(rs.stream.color, *LIVE_SIZE, rs.format.bgr8, LIVE_FPS)
        self.path = path
        self.pipeline = rs.pipeline()
        try:
            profile = self.pipeline.start(config)
        except RuntimeError as exc:
            where = f"{path}" if path else "realsense camera"
            raise KinefitError(f"{where}: {exc}") from None
        device = profile.get_device()
        self.playback = device.as_playback() if path is not None else None
        if self.playback is not None:
            # every frame, at the worker's pace; librealsense has played in real time since
            # start(), so a stall right here loses its length of the recording's start
            self.playback.set_real_time(False)
        streams = {s.stream_type(): s.as_video_stream_profile() for s in profile.get_streams()}
        if rs.stream.color not in streams:
            self.pipeline.stop()
            raise KinefitError(f"{path or 'realsense camera'}: no colour stream")
        color = streams[rs.stream.color]
        self.fps = float(color.fps())
        depth = streams.get(rs.stream.depth)
        self.has_depth = depth is not None
        self.depth_scale = device.first_depth_sensor().get_depth_scale() if depth else 0.0
        if depth is not None:
            extrinsics = depth.get_extrinsics_to(color)
            self.rig = rig_from(depth.get_intrinsics(), color.get_intrinsics(), extrinsics)
        else:  # colour only: the worker takes the webcam-only 3D path
            self.rig = CameraRig(color=mirrored_intrinsics(color.get_intrinsics()))

    def describe(self) -> dict:
        """What the recording holds (it is played through to count its frames)."""
        frames = list(self.frames())
        color = frames[0].camera.color if frames else None
        return {
            "format": "realsense",
            "frames": len(frames),
            "fps": self.fps,
            "duration_s": round(frames[-1].timestamp + 1 / self.fps, 3) if frames else 0.0,
            "color": [color.width, color.height] if color else None,
            "depth": [self.rig.depth.width, self.rig.depth.height] if self.has_depth else None,
            "depth_unit_mm": round(self.depth_scale * 1000, 6) if self.has_depth else None,
        }

    def frames(self) -> Iterator[Frame]:
        rs, start, index = self.rs, None, 0
        try:
            waited = 0
            while True:
                ok, frames = self.pipeline.try_wait_for_frames(POLL_MS)
                if not ok:
                    if self._ended():
                        return
                    waited += POLL_MS
                    if waited >= WAIT_MS:
                        where = self.path or "realsense camera"
                        raise KinefitError(f"{where}: no frame for {WAIT_MS / 1000:.0f} s")
                    continue
                waited = 0
                start = frames.get_timestamp() if start is None else start
                color, depth = frames.get_color_frame(), frames.get_depth_frame()
                raw = np.asanyarray(depth.get_data()) if depth else None
                yield Frame(
                    index=index,
                    timestamp=(frames.get_timestamp() - start) / 1000.0,
                    camera=self.rig,
                    color=_mirrored(_bgr(rs, color)) if color else None,
                    depth=None if raw is None else _mirrored(_millimetres(raw, self.depth_scale)),
                )
                index += 1
        finally:
            self.pipeline.stop()

    def _ended(self) -> bool:
        """A recording played to its end (a live camera never ends)."""
        stopped = self.rs.playback_status.stopped
        return self.playback is not None and self.playback.current_status() == stopped
