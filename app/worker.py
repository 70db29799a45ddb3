"""The capture worker: a separate process running source → pose2d → lift → fusion → coach.

It runs in its own process (``spawn``) so the 2D model and the Levenberg–Marquardt fit never
stall the web server's event loop or viser's thread. Per frame, in DESIGN.md's order::

    source (app.sources) ─Frame─▶ [pose2d: BlazePose, only for colour-only or RGB-D frames]
      ─▶ Fuser.step (SDK skeleton + lift through depth) / step_observations (webcam-only 3D)
      ─▶ LiveCoach.push_timed (reps, scores, cues) ─▶ Ghost (template at the user's phase)
      ─▶ out queue: {"type": "frame" | "rep" | "status", ...}

The out queue is bounded: a frame that does not fit is dropped (the web side is behind and
only the newest frames matter); rep and status events are never dropped (an outbox keeps
them, in order, until there is room). Frames are read on a thread of their own
(:mod:`app.reader`), so a source that stalls is reported as such and can be switched away
from; a worker whose web process died exits. Commands come in on their own queue
(``{"cmd": "source", "spec": {...}}``, ``{"cmd": "stop"}``) and take effect between frames,
so the source and exercise change without a restart. When the library changes, a coach
with models refits on a thread while the frames go on (``Coach(background=True)``), and
the status says ``templates: "updating"`` meanwhile; with none yet it fits before the next
frame. A source that raises, ends, stalls for 15 s or gives no first frame in 45 s is
reopened with exponential backoff, reported in a status event every second meanwhile.
Every frame is sanitised first (:func:`app.sources.sanitised`: NaN joints are "not seen",
intrinsics follow the images' size); a frame the pipeline still cannot handle is skipped
and counted, never fatal. onnxruntime is imported only when a source sends colour images.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import queue
import time
from collections import deque
from multiprocessing.queues import Queue
from typing import Any

import numpy as np

from app import faults, sim_process
from app.ghost import Ghost
from app.heartbeat import Heartbeat
from app.library import GuardedLibrary
from app.reader import Reader
from app.sources import Source, SourceSpec, open_source, sanitised
from pipeline import Coach, Fuser, LiveCoach
from pipeline.coach.templates import TemplateLibrary
from pipeline.errors import KinefitError
from pipeline.floor import FloorTracker
from pipeline.frame import Frame
from pipeline.framing import FramingTracker, joints_of

STATUS_EVERY_S = 1.0
NO_FLOOR = {"camera_pitch_deg": None, "camera_roll_deg": None}  # no depth, or none seen
PICTURE_EVERY_S = 0.1  # the camera's picture goes to the pages at most this often
PICTURE_WIDTH = 320  # pixels: a corner of the dashboard, ~10 kB as JPEG
BACKOFF_S = (0.5, 10.0)  # first and longest wait before reopening a failed source
MAX_LAG_S = 0.1  # further behind than this, the clock is re-based instead of catching up
MAX_FAILURES = 30  # frames failing in a row before the source counts as broken
STALL_S = 1.0  # no frame for this long: report "stalled"
STALL_GIVE_UP_S = 15.0  # ... and for this long: reopen the source
# a source that has not given its first frame yet is waited for longer: the simulator's
# process took 2.3-2.7 s to start here and over 15 s in a loaded CI run, where it was
# killed and started again from nothing (a second wait as long, session 46)
OPEN_GIVE_UP_S = 45.0
OPENING = "waiting for the source's first frame"  # what a source slow to start is doing
SEEN_FRAMES = 512  # frames whose time is kept, to find where a rep ended (it is cut < 1 s later)


class Restart(Exception):
    """A command asked for a different source: leave the frame loop."""


class SourceStalled(KinefitError):
    """No frame for :data:`STALL_GIVE_UP_S` (:data:`OPEN_GIVE_UP_S` before the first):
    reopen the source."""


class Pipeline:
    """One source's per-frame state: fuser, live coach, ghost, 2D model if needed.

    The live coach runs on its own 30 Hz grid, the templates' rate, whatever the source's
    rate: frames are placed on it by their timestamps (:mod:`pipeline.coach.regrid`), so a
    camera whose frames the worker could not all take, or a 60 Hz one, is coached in the
    world's time."""

    def __init__(
        self,
        spec: SourceSpec,
        coach: Coach,
        library: TemplateLibrary,
        pose_model: str | None = None,
    ):
        self.spec = spec
        self.pose_model = pose_model
        self.fuser = Fuser()
        self.live = LiveCoach(coach)
        self.ghost = Ghost(library)
        self.exercise: str | None = spec.exercise if spec.kind == "sim" else None
        self._pose2d: dict[bool, Any] = {}  # by "has depth": the plug-in serves RGB-D only
        self._pictured = -math.inf  # source time of the last picture sent
        self.floor = FloorTracker()  # the floor the depth images show: the camera's tilt
        self.framing = FramingTracker()  # where the person stands in the camera's view
        self.framed = False  # a frame with a camera's view (an image, keypoints) was seen
        self._seen: deque[tuple[float, int]] = deque(maxlen=SEEN_FRAMES)  # (time, index)

    def _model(self, frame: Frame):
        """The 2D model for the frame's colour image: the plug-in (``--pose-model``) when the
        frame has depth to lift its keypoints, else BlazePose, whose world landmarks give
        webcam-only 3D."""
        plugin = self.pose_model is not None and frame.depth is not None
        if plugin not in self._pose2d:
            if plugin:
                from pipeline.pose2d.topdown import load_topdown

                self._pose2d[plugin] = load_topdown(self.pose_model)
            else:
                from pipeline.pose2d import BlazePose

                self._pose2d[plugin] = BlazePose()
        return self._pose2d[plugin]

    def fuse(self, frame: Frame):
        if frame.color is None or frame.keypoints is not None:
            return self.fuser.step(frame)
        from pipeline.pose2d.frames import observations_of

        observations = observations_of(frame, self._model(frame).estimate)
        return self.fuser.step_observations(observations, frame.timestamp, frame.index)

    def levelled(self, frame: Frame, positions: np.ndarray) -> np.ndarray:
        """Fused positions as a level camera would see them, turned about the camera by the
        tilt of the floor the depth images show (:class:`~pipeline.floor.FloorTracker`): a
        pitched camera's skeleton stands upright for the avatar, and the coach measures a
        lean against the floor's up, as its references were (UI-PRMD, references from a
        level camera: form judged right 0.775 level, 0.753 at 10° of pitch, 0.698 at 20°)."""
        self.floor.look(frame.depth, frame.camera.depth, frame.timestamp)
        return self.floor.levelled(positions)

    def step(self, frame: Frame, captured: float) -> tuple[dict, list[dict]]:
        """The frame's message for the app, and the reps (or ``unknown`` results) it ends."""
        fused = self.fuse(frame)
        camera_space = np.asarray(fused.positions, dtype=np.float64)
        confidence = np.nan_to_num(np.asarray(fused.confidence, dtype=np.float64))
        if frame.color is not None or frame.keypoints is not None:  # a camera's view
            self.framed = True
            has_depth = frame.depth is not None
            self.framing.push(camera_space, confidence, frame.camera, has_depth, frame.timestamp)
        positions = self.levelled(frame, camera_space)
        reps = []
        self._seen.append((frame.timestamp, frame.index))
        for result, set_up in self.live.push_timed(positions, confidence, frame.timestamp):
            ended = self.live.ended_at(result)
            unseen = []  # what the rep was judged without: no cue about it
            if self.framed:
                unseen = self.framing.unseen_between(ended - result.tempo_s, ended)
                result = result.judged_without(joints_of(unseen))
            rep = result.to_json()
            rep["end_index"] = self._index_at(ended)  # for the plot's mark: not stored
            if set_up is not None:  # the rep counted last was this one's set-up
                rep["withdraws"] = dict(start_frame=set_up.start_frame, end_frame=set_up.end_frame)
            if self.framed:
                rep["unseen"], rep["judged"] = unseen, result.judged
            if rep["exercise"] != "unknown" and self._follows_recognition():
                self.exercise = rep["exercise"]  # the ghost follows what the user does
            reps.append(rep)
        ghost = self.ghost.step(self.exercise or self._any_exercise(), positions)
        message = {
            "type": "frame",
            "index": frame.index,
            "timestamp": frame.timestamp,
            "captured": captured,
            "positions": positions.astype(np.float32),
            "confidence": confidence.astype(np.float32),
            "count": self.live.count,
            "exercise": self.exercise,
        }
        if frame.color is not None and frame.timestamp - self._pictured >= PICTURE_EVERY_S:
            self._pictured = frame.timestamp
            message["jpeg"] = picture(frame.color)
        if ghost is not None:
            message.update(
                ghost=ghost.positions.astype(np.float32),
                deviation=ghost.deviation.astype(np.float32),
                angle=ghost.angle,
                ghost_angle=ghost.ghost_angle,
                angle_name=ghost.angle_name,
                phase=ghost.phase,
                template=ghost.template,
            )
        return message, reps

    def _index_at(self, timestamp: float) -> int:
        """The index of the last frame taken at or before ``timestamp`` (the oldest kept,
        if none)."""
        earlier = [index for t, index in self._seen if t <= timestamp]
        return earlier[-1] if earlier else self._seen[0][1]

    def _follows_recognition(self) -> bool:
        """The ghost shows the exercise recognition last named, except on the simulator
        while the library holds the exercise it performs (that one, from the first frame):
        an exercise without templates has no ghost, and its plot no angle to draw."""
        return self.spec.kind != "sim" or not self.ghost.library.templates(self.spec.exercise)

    def _any_exercise(self) -> str | None:
        exercises = self.ghost.library.exercises()
        return exercises[0] if exercises else None


def picture(color: np.ndarray) -> bytes:
    """The colour image, :data:`PICTURE_WIDTH` wide, as JPEG: the person sees themselves
    as in a mirror (the frame's image already is one, as the Kinect's)."""
    import cv2

    height, width = color.shape[:2]
    small = cv2.resize(
        color, (PICTURE_WIDTH, max(1, round(height * PICTURE_WIDTH / width))),
        interpolation=cv2.INTER_AREA,
    )  # fmt: skip
    ok, data = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, 70])
    return data.tobytes() if ok else b""


def said(exc: Exception) -> str:
    """An error as the pages show it: ours are written for people ("webcam 9: cannot
    be opened"), the rest keep their type, which a bug report needs."""
    return str(exc) if isinstance(exc, KinefitError) else f"{type(exc).__name__}: {exc}"


def status_message(spec: SourceSpec, state: str, **extra: Any) -> dict[str, Any]:
    return {"type": "status", "state": state, "source": spec.model_dump(), **extra}


class Worker:
    """The process body; :func:`run` is its entry point."""

    def __init__(
        self, templates_dir: str, out: Queue, commands: Queue, pose_model: str | None = None
    ) -> None:
        self.pose_model = pose_model
        # read only in fresh_models, under its heartbeat: one frame sees one library
        self.library = GuardedLibrary(templates_dir, create=True, auto_refresh=False)
        self.coach = Coach(self.library, background=True)  # the frames go on as it refits
        self.out = out
        self.commands = commands
        self.running = True
        self.pending: SourceSpec | None = None
        self.outbox: deque[dict[str, Any]] = deque()  # events waiting for room in ``out``
        self._parent = mp.parent_process()  # None when run on a thread (tests)
        self.heartbeat = Heartbeat(self._beat, STATUS_EVERY_S)

    # ---- messages ------------------------------------------------------------------
    def send(self, message: dict[str, Any], *, droppable: bool = False) -> bool:
        """Frames (``droppable``) go only if there is room now and no event is waiting; rep
        and status events are never dropped: they wait in the outbox, in order, and only
        the newest of several waiting status events is kept."""
        self.flush()
        if droppable:
            if self.outbox:
                return False
            try:
                self.out.put_nowait(message)
                return True
            except queue.Full:
                return False
        if message["type"] == "status" and self.outbox and self.outbox[-1]["type"] == "status":
            self.outbox[-1] = message
        else:
            self.outbox.append(message)
        self.flush()
        return True

    def flush(self) -> None:
        while self.outbox:
            try:
                self.out.put_nowait(self.outbox[0])
            except queue.Full:
                return
            self.outbox.popleft()

    def status(self, spec: SourceSpec, state: str, **extra: Any) -> None:
        self.send(status_message(spec, state, **extra))

    def _beat(self, message: dict[str, Any]) -> None:
        with contextlib.suppress(queue.Full):  # the next beat will do
            self.out.put_nowait(message)

    def busy(self, spec: SourceSpec, doing: str) -> contextlib.AbstractContextManager[None]:
        """Work the frame loop cannot report from while it runs, said every second by the
        heartbeat (:mod:`app.heartbeat`) if it lasts that long: reading a changed library's
        files and building the coach's models (a library of 500 reps takes 20 s or more)."""
        return self.heartbeat.during(lambda: status_message(spec, "starting", doing=doing))

    def fresh_models(self, spec: SourceSpec) -> None:
        """Read a changed library and fit the coach now when it has no models to judge reps
        by meanwhile (the first fit, before the first frame: a replay's first reps would be
        lost), under :meth:`busy`. Changes of a library it has models of are refitted on the
        coach's thread while the frames go on (refitting the default library stalled them
        ~2-6 s); a finished refit comes in here."""
        # the library is read here and nowhere else in the frame (``auto_refresh=False``):
        # its new files are read and checked (1.4 s for the 132 defaults), and a library
        # changing later in the frame must not make the frame's coach refit there, unsaid
        # (a first start's enrolment did so, and the heartbeat never said it)
        with self.busy(spec, "loading templates"):
            self.library.refresh()
            if self.coach.fits_now:
                self.coach.motion_axes()
            self.coach.models()

    def _templates_state(self) -> str:
        """``ready``, or ``updating`` while the coach refits for a changed library (reps
        are judged against the templates as they were until it is done)."""
        return "updating" if self.coach.refitting else "ready"

    def poll(self, wait: float = 0.0) -> None:
        """Handle queued commands; raise :class:`Restart` when the source must change or the
        web process is gone (an orphaned worker must not go on using the CPU). Of several
        switches queued (a user clicking through sources) only the last is opened: opening
        each in turn took a second or more apiece (the simulator's process starts, a camera
        opens) before the one asked for came."""
        if self._parent is not None and not self._parent.is_alive():
            self.running = False
            raise Restart
        deadline = time.monotonic() + wait
        while True:
            try:
                timeout = 0.0 if self.pending else max(0.0, deadline - time.monotonic())
                command = (
                    self.commands.get(timeout=timeout) if timeout else self.commands.get_nowait()
                )
            except queue.Empty:
                if self.pending:
                    raise Restart from None
                return
            if command["cmd"] == "stop":
                self.running = False
                raise Restart
            if command["cmd"] == "source":  # the newest of queued switches: the rest are
                self.pending = SourceSpec.model_validate(command["spec"])  # never opened

    # ---- the loop ------------------------------------------------------------------
    def run(self, spec: SourceSpec) -> None:
        with self.heartbeat.beating():
            self._run(spec)
        self.flush()
        sim_process.close_spare()

    def _run(self, spec: SourceSpec) -> None:
        backoff = BACKOFF_S[0]
        while self.running:
            try:
                self.stream(spec)
            except Restart:
                spec, backoff = self.switched(spec), BACKOFF_S[0]
            except Exception as exc:  # a failing source is reported and reopened, never fatal
                try:
                    self.wait(spec, said(exc), backoff)
                except Restart:
                    spec, backoff = self.switched(spec), BACKOFF_S[0]
                    continue
                backoff = min(2 * backoff, BACKOFF_S[1])

    def switched(self, spec: SourceSpec) -> SourceSpec:
        """The source a command chose (``spec`` itself if none): a fresh device."""
        chosen, self.pending = self.pending or spec, None
        faults.forget()
        return chosen

    def wait(self, spec: SourceSpec, error: str, seconds: float) -> None:
        """Wait ``seconds`` before reopening, saying so every second (the web side takes
        silence for a hung worker); commands still work."""
        until = time.monotonic() + seconds
        while (left := until - time.monotonic()) > 0:
            self.status(spec, "error", error=error, retry_s=round(left, 1))
            self.poll(wait=min(STATUS_EVERY_S, left))

    def stream(self, spec: SourceSpec) -> None:
        source = open_source(spec)
        reader = Reader(source.frames, keep_latest=source.paced)
        try:
            self._stream(spec, source, reader)
        finally:
            reader.close()

    def _stream(self, spec: SourceSpec, source: Source, reader: Reader) -> None:
        pipeline = Pipeline(spec, self.coach, self.library, self.pose_model)
        self.status(spec, "starting", fps=0.0)
        costs: deque[float] = deque(maxlen=90)
        delivered: deque[float] = deque(maxlen=90)
        seen: deque[bool] = deque(maxlen=30)
        skipped = dropped = failures = resized = 0
        clock: tuple[float, float] | None = None  # (wall, source time) of the pacing origin
        last_status = last_frame = time.monotonic()
        while True:
            self.poll()
            frame = reader.get(timeout=STATUS_EVERY_S / 4)
            now = time.monotonic()
            if frame is None:  # nothing came: a stall, reported; too long and it is reopened
                if now - last_frame > STALL_S and now - last_status >= STATUS_EVERY_S:
                    last_status = now
                    if now - last_frame > (STALL_GIVE_UP_S if delivered else OPEN_GIVE_UP_S):
                        raise SourceStalled(f"no frame for {now - last_frame:.0f} s")
                    waited = round(now - last_frame, 1)
                    if delivered:
                        self.status(spec, "stalled", stalled_s=waited, fps=0.0)
                    else:  # a source opening (a camera, the simulator's process) is no stall
                        self.status(spec, "starting", doing=OPENING, waited_s=waited, fps=0.0)
                continue
            last_frame = now
            if not source.paced:
                if clock is None or now - (clock[0] + frame.timestamp - clock[1]) > MAX_LAG_S:
                    clock = (now, frame.timestamp)
                delay = clock[0] + frame.timestamp - clock[1] - now
                if delay > 0:
                    time.sleep(delay)
            self.fresh_models(spec)
            captured = time.time()
            start = time.perf_counter()
            checked = sanitised(frame)
            resized += checked.camera is not frame.camera
            try:
                message, reps = pipeline.step(checked, captured)
                failures = 0
            except Exception:
                skipped, failures = skipped + 1, failures + 1
                if failures > MAX_FAILURES:
                    raise  # not one bad frame but a broken source: reopen it
                continue
            costs.append(time.perf_counter() - start)
            delivered.append(time.monotonic())
            seen.append(bool(np.isfinite(message["positions"]).all(axis=1).mean() > 0.5))
            if not self.send(message, droppable=True):
                dropped += 1
            for rep in reps:
                whose = spec.model_dump()  # the source's: the app may have switched meanwhile
                self.send({"type": "rep", "count": pipeline.live.count, "source": whose, **rep})
            if time.monotonic() - last_status >= STATUS_EVERY_S:
                last_status = time.monotonic()
                floor = pipeline.floor.floor
                span = delivered[-1] - delivered[0] if len(delivered) > 1 else math.inf
                self.status(
                    spec,
                    "running",
                    fps=round((len(delivered) - 1) / span, 1) if span > 0 else 0.0,
                    cost_ms=round(1000 * float(np.median(costs)), 2),
                    skipped=skipped,
                    dropped=dropped,
                    missed=reader.missed,
                    source_fps=round(source.fps, 1),
                    **(floor.angles() if floor else NO_FLOOR),
                    framing=pipeline.framing.framing.to_json() if pipeline.framed else None,
                    resized=resized,
                    person=sum(seen) > len(seen) / 2,
                    count=pipeline.live.count,
                    templates=self._templates_state(),
                )


def run(
    templates_dir: str, spec: dict, out: Queue, commands: Queue, pose_model: str | None = None
) -> None:
    """Process entry point (picklable for ``spawn``)."""
    worker = Worker(templates_dir, out, commands, pose_model)
    with contextlib.suppress(KeyboardInterrupt):  # Ctrl-C reaches the whole group
        worker.run(SourceSpec.model_validate(spec))
