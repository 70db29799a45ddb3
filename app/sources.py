"""Capture sources: where the worker's frames come from.

Every source is an iterator of :class:`~pipeline.frame.Frame` plus its frame rate and
whether it paces itself (a camera does; a file or the simulator is paced by the worker).
What a frame carries decides the path through the pipeline (:mod:`app.worker`):

- ``sim``: the simulator's Kinect v2 — SDK skeleton + 2D keypoints + depth → lift + fusion.
- ``replay``: a session recording (the same as the simulator's) or any skeleton file
  (its skeleton as the sensor skeleton, the fuser acting as a kinematic filter); looped.
- ``video`` / ``webcam``: colour images only → BlazePose → webcam-only 3D → fusion.
- ``realsense``: a RealSense camera or recording (:mod:`app.realsense`): colour + depth →
  the 2D model → lift through depth → fusion.

Any kind may carry a ``fault`` (:mod:`app.faults`): the same source, misbehaving on purpose.
Images whose size no longer matches the camera description (a camera that renegotiated its
resolution) are met by :func:`sanitised`, which scales the intrinsics to them.

Another RGB-D camera plugs in as one more kind here, as ``realsense`` does: a generator of
frames with ``color`` and ``depth`` (and ``skeleton`` if its SDK has one) in the pipeline's
conventions; the worker runs the 2D model on the colour image and lifts the keypoints
through the depth like the simulator's.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from app.faults import FaultSpec, check_plugged, faulty
from pipeline.camera import CameraRig, Intrinsics
from pipeline.frame import Frame, Keypoints2D, SensorSkeleton

Kind = Literal["sim", "replay", "video", "webcam", "realsense"]


class SourceSpec(BaseModel):
    """What to capture from; validated where it enters (API, command line)."""

    kind: Kind = "sim"
    exercise: str = Field("deep_squat", description="simulator: the exercise performed")
    seed: int = Field(0, ge=0, description="simulator: the person and their noise")
    form_error: str | None = Field(None, description="simulator: a mistake to make")
    severity: float = Field(
        1.0, ge=0.0, le=1.0, allow_inf_nan=False, description="simulator: how bad, 0-1"
    )
    reps: int = Field(10, ge=1, le=100, description="simulator: reps per set (sets loop)")
    side: Literal["right", "left"] = Field(
        "right", description="simulator: the working limb of a one-sided exercise"
    )
    distance: float = Field(
        2.5,
        ge=1.0,
        le=5.0,
        allow_inf_nan=False,
        description="simulator: the person's distance from the camera, m",
    )
    yaw: float = Field(
        0.0,
        ge=0.0,
        le=90.0,
        allow_inf_nan=False,
        description="simulator: degrees turned from facing the camera",
    )
    path: str | None = Field(
        None, description="replay / video: the file; realsense: a recording (none: the camera)"
    )
    device: int = Field(0, ge=0, le=1023, description="webcam: OpenCV device number")
    fault: FaultSpec | None = Field(None, description="testing: make the source misbehave")

    @model_validator(mode="after")
    def _check(self) -> SourceSpec:
        if self.kind == "sim":
            from pipeline.sim.exercises import get_exercise

            try:
                exercise = get_exercise(self.exercise)
                if self.form_error:
                    exercise.form_error(self.form_error)
            except KeyError as exc:
                raise ValueError(exc.args[0]) from None
        elif self.kind in ("replay", "video"):
            if not self.path:
                raise ValueError(f"source {self.kind} needs a file path")
            _check_file(self.path)
        elif self.kind == "realsense" and self.path:
            _check_file(self.path)
        return self

    def label(self) -> str:
        fault = f" [fault: {self.fault.kind}]" if self.fault else ""
        if self.kind == "sim":
            error = f", {self.form_error}" if self.form_error else ""
            side = ", left limb" if self.side == "left" else ""
            placed = "" if self.distance == 2.5 else f", {self.distance:g} m"
            placed += "" if self.yaw == 0 else f", turned {self.yaw:g}°"
            return f"simulator: {self.exercise}{error}{side}{placed}{fault}"
        if self.kind == "webcam":
            return f"webcam {self.device}{fault}"
        if self.kind == "realsense" and not self.path:
            return f"realsense camera{fault}"
        return f"{self.kind}: {Path(self.path or '').name}{fault}"


@dataclass
class Source:
    """Frames and how fast they come; ``paced``: the source waits for its own clock."""

    frames: Iterator[Frame]
    fps: float
    paced: bool = False


def open_source(spec: SourceSpec) -> Source:
    """Open ``spec``'s source; errors (bad file, no camera) raise here or while iterating."""
    if spec.fault is not None:
        check_plugged(spec.fault)
    openers = {
        "sim": _sim, "replay": _replay, "video": _video, "webcam": _webcam,
        "realsense": _realsense,
    }  # fmt: skip
    source = openers[spec.kind](spec)
    if spec.fault is not None:
        source.frames = faulty(source.frames, spec.fault)
    return source


def _fitted(intrinsics: Intrinsics, image: np.ndarray | None) -> Intrinsics:
    if image is None or image.shape[:2] == (intrinsics.height, intrinsics.width):
        return intrinsics
    sy, sx = image.shape[0] / intrinsics.height, image.shape[1] / intrinsics.width
    return Intrinsics(
        image.shape[1], image.shape[0], intrinsics.fx * sx, intrinsics.fy * sy,
        (intrinsics.cx + 0.5) * sx - 0.5, (intrinsics.cy + 0.5) * sy - 0.5,
    )  # fmt: skip


def _seen(points: np.ndarray, confidence: np.ndarray) -> np.ndarray:
    finite = np.isfinite(points).all(axis=1)
    if finite.all() and np.isfinite(confidence).all():
        return confidence
    return np.where(finite, np.nan_to_num(np.clip(confidence, 0.0, 1.0)), 0.0)


def sanitised(frame: Frame) -> Frame:
    """``frame`` as the pipeline may take it: a joint or keypoint with a NaN/inf coordinate
    is "not seen" (confidence 0, whatever the driver said) and the camera's intrinsics are
    scaled to the images it really carries. Returns ``frame`` itself when nothing changed."""
    changes: dict = {}
    rig = frame.camera
    depth, color = _fitted(rig.depth, frame.depth), _fitted(rig.color, frame.color)
    if depth is not rig.depth or color is not rig.color:
        changes["camera"] = replace(rig, depth=depth, color=color)
    if frame.skeleton is not None:
        s = frame.skeleton
        confidence = _seen(s.positions, s.confidence)
        if confidence is not s.confidence:
            changes["skeleton"] = SensorSkeleton(s.layout, s.positions, confidence)
    if frame.keypoints is not None:
        k = frame.keypoints
        confidence = _seen(k.pixels, k.confidence)
        if confidence is not k.confidence:
            changes["keypoints"] = Keypoints2D(k.layout, k.pixels, confidence)
    return replace(frame, **changes) if changes else frame


def _check_file(path: str) -> None:
    """A file source's path names a file (a folder or /dev/zero said "no such file")."""
    if Path(path).is_dir():
        raise ValueError(f"{path}: a folder, not a file")
    if not Path(path).is_file():
        raise ValueError(f"{path}: not a file" if Path(path).exists() else f"{path}: no such file")


def check_playable(spec: SourceSpec) -> None:
    """Raise (a :class:`~pipeline.errors.KinefitError` naming the file) when a file source
    could not be played. Asked where a switch is requested, so a bad file is an HTTP 422
    and the running source goes on; the worker, asked first, stopped it to report the
    error. A RealSense recording is only checked to begin as one (its library, which the
    web process may lack, reads the rest)."""
    if spec.kind == "realsense" and spec.path:
        from app.realsense import check_recording

        check_recording(spec.path)
    elif spec.kind == "replay":
        from pipeline.io import check_readable

        check_readable(spec.path)
    elif spec.kind == "video":
        from pipeline.pose2d.media import read_video

        read_video(spec.path)[1].close()


def _sim(spec: SourceSpec) -> Source:
    from app.sim_process import simulated_frames
    from pipeline.sim.motion import SessionSpec

    session = SessionSpec(
        exercise=spec.exercise,
        reps=spec.reps,
        seed=spec.seed,
        form_error=spec.form_error,
        severity=spec.severity,
        side=spec.side,
        distance=spec.distance,
        yaw=spec.yaw,
    )
    return Source(simulated_frames(session), session.fps)  # rendered on another core


def _looped(make: Callable[[], Iterable[Frame]]) -> Iterator[Frame]:
    """Frames of ``make()`` over and over, indices and timestamps running on."""
    index, t0 = 0, 0.0
    for _ in itertools.count():
        last = None
        for frame in make():
            last = replace(frame, index=index, timestamp=t0 + frame.timestamp)
            index += 1
            yield last
        if last is None:
            return
        t0 = last.timestamp + 1 / 30


def _replay(spec: SourceSpec) -> Source:
    from pipeline.io import read_recording, read_sequence_and_format

    seq, kind = read_sequence_and_format(spec.path)
    if kind == "recording":
        recording = read_recording(spec.path)
        return Source(_looped(recording.frames), recording.fps)
    camera = CameraRig()

    def frames() -> Iterator[Frame]:
        for i in range(seq.n_frames):
            skeleton = SensorSkeleton(seq.layout, seq.positions[i], seq.confidence[i])
            yield Frame(index=i, timestamp=i / seq.fps, camera=camera, skeleton=skeleton)

    return Source(_looped(frames), seq.fps)


def color_frames(
    images: Iterator, fps: float, clock: Callable[[], float] | None = None
) -> Iterator[Frame]:
    """Ordinary images as frames: flipped into the Kinect's mirror image (the intrinsics are
    centred, so they stay as they are). Timestamps are ``i / fps`` for a file's frames; a
    camera's are read off ``clock`` as each image arrives, since the frames a slow worker
    had no time for are missing from the count."""
    from pipeline.pose2d.webcam3d import webcam_intrinsics

    rig, start = None, None
    for i, bgr in enumerate(images):
        if clock is None:
            timestamp = i / fps
        else:
            now = clock()
            start = now if start is None else start
            timestamp = now - start
        if rig is None:
            rig = CameraRig(color=webcam_intrinsics(bgr.shape[1], bgr.shape[0]))
        yield Frame(
            index=i,
            timestamp=timestamp,
            camera=rig,
            color=np.ascontiguousarray(bgr[:, ::-1]),
        )


def _video(spec: SourceSpec) -> Source:
    from pipeline.pose2d.media import read_video

    fps, _ = read_video(spec.path)  # fails here, with the file named, if unreadable

    def frames() -> Iterator[Frame]:
        return color_frames(read_video(spec.path)[1], fps)

    return Source(_looped(frames), fps)


def _webcam(spec: SourceSpec) -> Source:
    import cv2

    from pipeline.errors import KinefitError

    capture = cv2.VideoCapture(spec.device)
    if not capture.isOpened():
        raise KinefitError(f"webcam {spec.device}: cannot be opened")
    fps = capture.get(cv2.CAP_PROP_FPS) or 30.0

    def images() -> Iterator:
        try:
            while True:
                ok, bgr = capture.read()
                if not ok:
                    raise KinefitError(f"webcam {spec.device}: stopped delivering frames")
                yield bgr
        finally:
            capture.release()

    return Source(color_frames(images(), fps, clock=time.monotonic), fps, paced=True)


def _realsense(spec: SourceSpec) -> Source:
    """A RealSense camera (paced by itself) or a recording of one (looped)."""
    from app.realsense import RealSenseStream

    first = RealSenseStream(spec.path)  # fails here, naming the file or the camera
    if spec.path is None:
        return Source(first.frames(), first.fps, paced=True)
    opened = iter([first])

    def frames() -> Iterator[Frame]:
        return (next(opened, None) or RealSenseStream(spec.path)).frames()

    return Source(_looped(frames), first.fps)
