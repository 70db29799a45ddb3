"""A simulated Kinect v2 session: motion placed in front of the sensor, seen by three
independent sensor models.

INPUT: a :class:`SessionSpec`. OUTPUT: a :class:`~pipeline.io.recording.Recording` (2D
keypoints, depth images, SDK skeleton, camera, ground truth, labels) or a live stream of
:class:`SimFrame` at the session's frame rate.

Placement: the person stands ``distance`` metres in front of the sensor (measured along
the optical axis to the pelvis), turned by ``yaw`` (0 = facing the sensor; positive turns
the person's left shoulder away from it), on a floor ``sensor_height`` below the sensor,
which is assumed level. Each sensor draws from its own random stream (``SeedSequence``
children of the seed), so their errors are independent and fusion has something to do.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from pipeline.camera import CameraRig
from pipeline.frame import Frame
from pipeline.io.recording import Recording
from pipeline.rotations import axis_rotation
from pipeline.sim.body import capsules
from pipeline.sim.depth import DepthNoise, Scene, render_depth
from pipeline.sim.detector2d import Detector2DModel, coco_points
from pipeline.sim.kinect import KinectSkeletonModel
from pipeline.sim.motion import Motion, SessionSpec, generate_motion
from pipeline.sim.occlusion import occluded
from pipeline.skeleton import COCO18, KINECT_V2_25

WALL_BEHIND_M = 1.5
GAP_SECONDS = 3.0  # a looped stream's gap between one person's set and the next's


@dataclass(frozen=True)
class SensorModels:
    """The three sensor error models and the static scene, all replaceable."""

    kinect: KinectSkeletonModel = field(default_factory=KinectSkeletonModel)
    detector: Detector2DModel = field(default_factory=Detector2DModel)
    depth: DepthNoise = field(default_factory=DepthNoise)
    sensor_height: float = 0.8


@dataclass(frozen=True)
class SimFrame:
    """One simulated frame and, apart from it, its ground truth."""

    frame: Frame
    truth: np.ndarray  # (15, 3) kinefit15, depth-camera space
    rep: int  # index of the rep this frame belongs to, −1 outside reps


class SimulatedSession:
    """Truth and sensor streams of one session; depth images are rendered on demand."""

    def __init__(
        self,
        spec: SessionSpec,
        *,
        rig: CameraRig | None = None,
        sensors: SensorModels | None = None,
    ) -> None:
        self.spec = spec
        self.rig = rig or CameraRig()
        self.sensors = sensors or SensorModels()
        self.motion: Motion = generate_motion(spec)
        seeds = np.random.SeedSequence([spec.seed, 3]).spawn(3)
        kinect_rng, detector_rng = (np.random.default_rng(s) for s in seeds[:2])
        self._depth_seed = seeds[2]
        place = axis_rotation(np.radians(180.0 - spec.yaw), 1)
        offset = np.array([0.0, -self.sensors.sensor_height, spec.distance])
        self.truth_skeleton = self.motion.points @ place.T + offset
        self.cap_a, self.cap_b, self.radii = capsules(self.truth_skeleton, self.motion.shape)
        self.scene = Scene(
            floor_y=-self.sensors.sensor_height,
            wall_z=max(Scene().wall_z, spec.distance + WALL_BEHIND_M),
        )
        ones = np.ones(self.truth_skeleton.shape[:2])
        self.truth = KINECT_V2_25.to_kinefit15(self.truth_skeleton, ones)[0]
        hidden = occluded(self.truth_skeleton, self.cap_a, self.cap_b, self.radii, np.zeros(3))
        skeleton, self.skeleton_state = self.sensors.kinect.observe(
            self.truth_skeleton, hidden, spec.yaw, self.rig.depth, spec.fps, kinect_rng
        )
        self.skeleton = skeleton.astype(np.float32)  # as a recording stores it
        coco = coco_points(self.truth_skeleton, self.motion.shape.height)
        color_eye = self.rig.color_to_depth(np.zeros(3))
        coco_hidden = occluded(coco, self.cap_a, self.cap_b, self.radii, color_eye)
        self.keypoints, self.keypoint_confidence = self.sensors.detector.observe(
            coco, coco_hidden, self.rig, spec.yaw, detector_rng
        )
        self.rep_index = np.full(self.n_frames, -1)
        for k, (start, end) in enumerate(self.motion.reps):
            self.rep_index[start : end + 1] = k

    @property
    def n_frames(self) -> int:
        return self.motion.n_frames

    @property
    def timestamps(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.spec.fps

    def depth(self, i: int) -> np.ndarray:
        """The (424, 512) uint16 depth image of frame ``i`` (deterministic per frame)."""
        seed = self._depth_seed
        rng = np.random.default_rng(
            np.random.SeedSequence(seed.entropy, spawn_key=(*seed.spawn_key, i))
        )
        return render_depth(
            self.cap_a[i],
            self.cap_b[i],
            self.radii,
            self.rig.depth,
            self.scene,
            rng,
            self.sensors.depth,
        )

    def metadata(self) -> dict:
        spec = self.spec
        return {
            "source": "simulator",
            "exercise": spec.exercise,
            "form_error": spec.form_error,
            "severity": spec.severity if spec.form_error else 0.0,
            "side": spec.side,
            "n_reps": len(self.motion.reps),
            "seed": spec.seed,
            "distance_m": spec.distance,
            "yaw_deg": spec.yaw,
            "height_m": round(self.motion.shape.height, 4),
            "build": round(self.motion.shape.build, 4),
            "spec": asdict(spec),
        }

    def recording(self, *, with_depth: bool = True) -> Recording:
        depth = np.stack([self.depth(i) for i in range(self.n_frames)]) if with_depth else None
        return Recording(
            fps=self.spec.fps,
            camera=self.rig,
            timestamps=self.timestamps,
            keypoint_layout=COCO18.name,
            keypoints=self.keypoints,
            keypoint_confidence=self.keypoint_confidence,
            skeleton=self.skeleton,
            skeleton_state=self.skeleton_state,
            depth=depth,
            truth=self.truth,
            truth_skeleton=self.truth_skeleton,
            reps=self.motion.reps,
            metadata=self.metadata(),
        )

    def frames(
        self, *, with_depth: bool = True, first_index: int = 0, t0: float = 0.0
    ) -> Iterator[SimFrame]:
        rec = self.recording(with_depth=False)
        for i in range(self.n_frames):
            frame = rec.frame(i)
            frame = replace(
                frame,
                index=first_index + i,
                timestamp=t0 + frame.timestamp,
                depth=self.depth(i) if with_depth else None,
            )
            yield SimFrame(frame, self.truth[i], int(self.rep_index[i]))


def simulate(
    spec: SessionSpec, *, with_depth: bool = True, sensors: SensorModels | None = None
) -> Recording:
    """The whole session of ``spec`` as a recording."""
    return SimulatedSession(spec, sensors=sensors).recording(with_depth=with_depth)


def stream(
    spec: SessionSpec,
    *,
    realtime: bool = False,
    loop: bool = False,
    with_depth: bool = True,
    sensors: SensorModels | None = None,
) -> Iterator[SimFrame]:
    """Frames of ``spec`` one by one, for a live source.

    ``realtime`` paces them at the session's frame rate (as a camera would deliver them);
    otherwise they come as fast as they are made. ``loop`` starts a new session (next seed,
    so another person) when one ends, after ``GAP_SECONDS`` of frames that see nobody, with
    frame indices and timestamps running on: the next person steps in once the last has
    left, as in front of a real camera, and the fuser forgets a body after two seconds
    without one. Back to back, the next person kept the last one's bones for the first
    half of their set (the fuser's length window): a shoulder press set's first reps
    scored 60-75 with "lean the trunk forward more" against 77-85 when fused afresh.
    """
    index, t0, session_spec = 0, 0.0, spec
    start = time.monotonic()
    while True:
        session = SimulatedSession(session_spec, sensors=sensors)
        nobody: Iterator[SimFrame] = iter(())
        if index:
            nobody = _nobody(session, index, t0)
            gap = _gap_frames(spec)
            index, t0 = index + gap, t0 + gap / spec.fps
        frames = session.frames(with_depth=with_depth, first_index=index, t0=t0)
        for sim_frame in itertools.chain(nobody, frames):
            if realtime:
                delay = start + sim_frame.frame.timestamp - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            yield sim_frame
        index += session.n_frames
        t0 += session.n_frames / spec.fps
        if not loop:
            return
        session_spec = replace(session_spec, seed=session_spec.seed + 1)


def _gap_frames(spec: SessionSpec) -> int:
    return round(GAP_SECONDS * spec.fps)


def _nobody(session: SimulatedSession, index: int, t0: float) -> Iterator[SimFrame]:
    """``GAP_SECONDS`` of frames from ``index`` on in which no sensor sees anyone."""
    truth = np.full((len(session.truth[0]), 3), np.nan)
    for i in range(_gap_frames(session.spec)):
        frame = Frame(index + i, t0 + i / session.spec.fps, session.rig)
        yield SimFrame(frame, truth, -1)
