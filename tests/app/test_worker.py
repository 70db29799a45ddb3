"""The worker loop in a thread with plain queues: frames, reps, bad frames, failing sources,
switching at run time. (The real server runs it in a spawned process: tests/e2e.)"""

import contextlib
import queue
import re
import time
from dataclasses import replace
from itertools import islice, pairwise

import numpy as np
import pytest
from pydantic import ValidationError

from app.sources import SourceSpec
from pipeline.coach.cues import OUT_OF_VIEW_CUE
from pipeline.errors import KinefitError
from pipeline.io import write_sequence
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from tests.app.running import Running, collected, kinds
from tests.conftest import library_of


def _replay_file(tmp_path, *, holes: bool) -> str:
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=3, seed=4))
    positions = session.truth.copy()
    if holes:
        positions[40:60] = np.nan  # nobody seen for 20 frames
        positions[100:200, 5] = np.nan  # a hand lost
        positions[250] = np.inf  # garbage
    path = tmp_path / "squats.json"
    # twice the speed: the coach takes reps up to 3x quicker than its templates as reps
    write_sequence(SkeletonSequence(60.0, "kinefit15", positions), path)
    return str(path)


def test_a_replay_with_holes_streams_frames_and_scores_reps(templates, tmp_path):
    spec = SourceSpec(kind="replay", path=_replay_file(tmp_path, holes=True))
    messages = collected(templates, spec, lambda ms: len(kinds(ms, "rep")) >= 2)
    frames = kinds(messages, "frame")
    assert frames[0]["positions"].shape == (15, 3) and frames[0]["confidence"].shape == (15,)
    assert any(f.get("ghost") is not None for f in frames)
    assert [r["count"] for r in kinds(messages, "rep")][:2] == [1, 2]
    assert all(r["exercise"] == "deep_squat" for r in kinds(messages, "rep"))
    running = [m for m in kinds(messages, "status") if m["state"] == "running"]
    assert running and all(m["source_fps"] == 60.0 and m["missed"] == 0 for m in running)
    assert all(m["camera_pitch_deg"] is None for m in running)  # a skeleton file: no depth
    assert all(m["framing"] is None for m in running)  # nor a camera's view to judge


def test_a_failing_source_is_reported_and_a_switch_recovers(templates, tmp_path):
    path = tmp_path / "vanishing.json"
    path.write_text("{}")
    spec = SourceSpec.model_construct(kind="replay", path=str(path))  # unreadable on purpose
    run = Running(templates, spec)
    try:
        errors = run.until(lambda ms: len(kinds(ms, "status")) >= 2)
        assert all(m["state"] == "error" for m in kinds(errors, "status"))
        said = kinds(errors, "status")[0]["error"]
        assert "vanishing.json" in said and "Error" not in said.split(":")[0], said  # no class
        replay = SourceSpec(kind="replay", path=_replay_file(tmp_path, holes=False))
        run.commands.put({"cmd": "source", "spec": replay.model_dump()})
        run.until(lambda ms: len(kinds(ms, "frame")) >= 30)
    finally:
        run.stop()


def test_source_specs_are_validated():
    with pytest.raises(ValidationError, match="unknown exercise"):
        SourceSpec(kind="sim", exercise="juggling")
    with pytest.raises(ValidationError, match="has no form error"):
        SourceSpec(kind="sim", exercise="deep_squat", form_error="juggling")
    with pytest.raises(ValidationError, match="needs a file"):
        SourceSpec(kind="video")
    with pytest.raises(ValidationError, match="a folder, not a file"):  # said "no such file"
        SourceSpec(kind="replay", path="/tmp")
    with pytest.raises(ValidationError, match="/dev/zero: not a file"):
        SourceSpec(kind="realsense", path="/dev/zero")
    assert SourceSpec(kind="sim", exercise="deadlift").label() == "simulator: deadlift"
    with pytest.raises(ValidationError, match="side"):
        SourceSpec(kind="sim", side="middle")


def test_a_file_the_source_cannot_play_is_refused_before_the_switch(tmp_path):
    """Where a switch is asked for (the API, ``kinefit serve``), so the running source goes
    on: a text file that is no skeleton, something that is no video."""
    from app.sources import check_playable

    text = tmp_path / "notes.txt"
    text.write_text("squats on monday\n")
    with pytest.raises(KinefitError, match=re.escape(f"{text}:1: header")):
        check_playable(SourceSpec(kind="replay", path=str(text)))
    with pytest.raises(KinefitError, match="not a video OpenCV can decode"):
        check_playable(SourceSpec(kind="video", path=str(text)))
    check_playable(SourceSpec(kind="replay", path=_replay_file(tmp_path, holes=False)))
    check_playable(SourceSpec(kind="sim"))


def test_the_simulator_source_steps_with_the_limb_asked_for():
    """A one-sided exercise done with the left limb, as the dashboard's picker offers."""
    from app.angles import ANGLES, joint_angles
    from app.sources import open_source

    spec = SourceSpec(kind="sim", exercise="hurdle_step", side="left", reps=1)
    assert spec.label() == "simulator: hurdle_step, left limb"
    angles = []
    for frame in islice(open_source(spec).frames, 150):
        sensor = SkeletonSequence(30.0, frame.skeleton.layout, frame.skeleton.positions[None])
        angles.append(joint_angles(sensor.to_kinefit15().positions[0]))
    moved = np.nanmax(angles, axis=0) - np.nanmin(angles, axis=0)
    left, right = (moved[list(ANGLES).index(f"{side} knee")] for side in ("left", "right"))
    assert left > 3 * right


def test_a_plugin_pose_model_serves_rgbd_frames_and_blazepose_the_rest(templates, tmp_path):
    """``--pose-model``: the plug-in runs on RGB-D colour images (its keypoints are lifted
    through the depth); colour-only frames keep BlazePose, whose world landmarks give 3D."""
    from dataclasses import replace

    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary
    from pipeline.pose2d import BlazePose
    from pipeline.pose2d.topdown import TopDownPose
    from tests.pipeline.pose2d.test_plugin import config, simcc_model

    simcc_model(tmp_path / "m.onnx")
    plugin = str(config(tmp_path, "simcc", "m.onnx"))
    library = TemplateLibrary(templates)
    spec = SourceSpec.model_construct(kind="video")
    pipeline = Pipeline(spec, Coach(library), library, plugin)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=2))
    frame = next(session.frames()).frame
    size = (frame.camera.color.height, frame.camera.color.width, 3)
    rgbd = replace(frame, keypoints=None, color=np.zeros(size, np.uint8))
    fused = pipeline.fuse(rgbd)  # nobody in a black image: the SDK skeleton alone carries
    assert np.isfinite(fused.positions).all()
    assert isinstance(pipeline._pose2d[True], TopDownPose) and False not in pipeline._pose2d
    pipeline.fuse(replace(rgbd, depth=None, skeleton=None))
    assert isinstance(pipeline._pose2d[False], BlazePose)


def test_the_simulators_exercise_without_templates_lets_the_ghost_follow_recognition(
    templates, tmp_path
):
    """The simulator performs an exercise the library does not hold: no ghost (and no angle
    on the plot) until a rep is recognised as one it holds, then that exercise's."""
    import shutil

    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary

    library = TemplateLibrary(shutil.copytree(templates, tmp_path / "templates"))
    for template in library.templates("standing_shoulder_abduction"):
        library.remove(template.id)  # the default library holds every simulator exercise
    spec = SourceSpec(kind="sim", exercise="standing_shoulder_abduction")
    pipeline = Pipeline(spec, Coach(library), library)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=3, seed=5))
    messages, reps = [], []
    for sim in session.frames():
        message, ended = pipeline.step(sim.frame, 0.0)
        messages.append(message)
        reps += ended
    assert reps and reps[0]["exercise"] == "deep_squat"
    first = reps[0]["end_frame"]
    assert all("ghost" not in m for m in messages[:first])
    assert messages[-1]["exercise"] == "deep_squat" and messages[-1]["angle_name"]


def test_the_worker_tells_the_app_which_rep_the_next_one_took_back(templates):
    """Sitting down before a sit-to-stand set is counted as a deadlift until the first rep
    shows it was that rep's set-up; the rep message then names the frames taken back."""

    from app.sources import open_source
    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary

    library = TemplateLibrary(templates)
    spec = SourceSpec(kind="sim", exercise="sit_to_stand")
    pipeline = Pipeline(spec, Coach(library), library)
    reps = []
    for frame in islice(open_source(spec).frames, 200):
        reps += pipeline.step(frame, 0.0)[1]
    set_up, first = reps
    assert first["exercise"] == "sit_to_stand"
    assert first["withdraws"] == {k: set_up[k] for k in ("start_frame", "end_frame")}
    assert pipeline.live.count == 1


def test_frames_the_worker_had_no_time_for_leave_the_reps_where_and_as_long_as_they_were(
    templates,
):
    """A camera's frames taken about 12 times a second out of 30, as a slow worker takes
    them: the same reps as with every frame, their frames and tempo the world's (before the
    coach's grid, tempo came out at 12/30 of the truth and the frames in frames taken)."""
    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary

    library = TemplateLibrary(templates)
    spec = SourceSpec(kind="sim", exercise="deep_squat")
    frames = [
        s.frame
        for s in SimulatedSession(SessionSpec(exercise="deep_squat", reps=3, seed=5)).frames()
    ]
    every = Pipeline(spec, Coach(library), library)
    full = [rep for f in frames for rep in every.step(f, 0.0)[1]]
    rng = np.random.default_rng(2)
    taken = np.unique((np.cumsum(rng.uniform(0.8, 1.2, len(frames)) / 12) * 30).astype(int))
    slow = Pipeline(spec, Coach(library), library)
    missed = [rep for i in taken[taken < len(frames)] for rep in slow.step(frames[i], 0.0)[1]]
    assert [r["exercise"] for r in missed] == [r["exercise"] for r in full] == ["deep_squat"] * 3
    assert [r["end_index"] for r in full] == [r["end_frame"] for r in full]  # 30 Hz
    for a, b in zip(missed, full, strict=True):
        assert abs(a["end_frame"] - b["end_frame"]) <= 10
        assert a["end_index"] in taken and abs(a["end_index"] - b["end_index"]) <= 10
        assert a["tempo_s"] == pytest.approx(b["tempo_s"], rel=0.2)


def test_a_pitched_cameras_skeleton_is_levelled_by_the_floor_in_its_depth_images(templates):
    """The simulator's level camera is left as it is. A camera pitched 15° down, known only
    by the floor in its depth image, has its skeleton turned back upright, where a level
    camera would have seen it."""
    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary
    from pipeline.floor import LOOK_EVERY_S
    from tests.pipeline.test_floor import _floor_image

    library = TemplateLibrary(templates)
    pipeline = Pipeline(SourceSpec(kind="sim"), Coach(library), library)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", seed=2))
    seconds = 2 * LOOK_EVERY_S + 0.2  # two more looks: only these frames are rendered
    frames = [s.frame for s in islice(session.frames(), int(seconds * session.spec.fps))]
    pipeline.step(frames[0], 0.0)
    assert abs(pipeline.floor.floor.pitch_deg) < 0.5
    standing = session.truth[0]  # camera space of the level camera: the world's
    assert (pipeline.floor.levelled(standing) == standing).all()

    pitch = np.radians(15.0)  # the camera's axes in the world: it looks down
    axes = np.array(
        [[1, 0, 0], [0, np.cos(pitch), np.sin(pitch)], [0, -np.sin(pitch), np.cos(pitch)]]
    )
    seen = standing @ axes.T  # what the pitched camera measures
    first_after = {k: next(f for f in frames if f.timestamp >= k * LOOK_EVERY_S) for k in (1, 2)}
    depth = _floor_image(1.1, 15.0)
    pipeline.step(replace(first_after[1], depth=depth), 0.0)
    assert pipeline.floor.floor.pitch_deg == pytest.approx(15.0, abs=0.5)
    assert np.abs(pipeline.floor.levelled(seen) - standing).max() < 0.02  # metres, at ~3 m
    pipeline.step(replace(first_after[2], depth=np.zeros_like(depth)), 0.0)
    assert pipeline.floor.floor.pitch_deg == pytest.approx(15.0, abs=0.5)  # none seen: kept


@pytest.mark.parametrize(
    ("exercise", "distance", "advice"),
    [("shoulder_press", 1.5, "Step back: "), ("deep_squat", 2.5, None)],
)
def test_the_simulated_person_too_near_the_camera_is_told_to_step_back(
    templates, exercise, distance, advice
):
    """At 1.5 m a press's raised hands (and the head, and the feet at the bottom) leave the
    simulated Kinect's images, and its reps say they were judged without them and give no
    cue about them; at 2.5 m the whole body is in view."""
    from app.sources import open_source
    from app.worker import Pipeline
    from pipeline.coach.coach import Coach
    from pipeline.coach.templates import TemplateLibrary

    library = TemplateLibrary(templates)
    spec = SourceSpec(kind="sim", exercise=exercise, distance=distance)
    assert spec.label().endswith("1.5 m") == (distance == 1.5)
    pipeline = Pipeline(spec, Coach(library), library)
    reps = [
        rep
        for frame in islice(open_source(spec).frames, 300)
        for rep in pipeline.step(frame, 0.0)[1]
    ]
    assert pipeline.framed
    framing = pipeline.framing.framing
    assert framing.distance_m == pytest.approx(distance, abs=0.15)
    assert reps  # each says what it was judged without: the press's raised hands at 1.5 m
    if advice is None:
        assert framing.advice is None
        assert all(rep["unseen"] == [] for rep in reps)
    else:
        assert framing.advice.startswith(advice)
        assert all("hands" in rep["unseen"] for rep in reps)
        # ... and no cue speaks of the arms it did not see: the fit's hands there are a guess
        said = [cue for rep in reps for cue in rep["cues"]]
        assert said and not any(word in cue for cue in said for word in ("arm", "elbow")), said
    for rep in reps:  # not judged: it failed only on what the camera did not see
        assert rep["judged"] is (rep["cues"] != [OUT_OF_VIEW_CUE]), rep


def test_the_library_is_read_and_the_coach_built_before_the_first_frame_said_every_second(
    templates,
):
    """The web side kills a worker silent for ``worker_silent_s`` and starts another, which
    does the same work again. Reading a changed library's new files (1.4 s for the 132
    defaults, several times that on a loaded machine) went unsaid before the fit's
    heartbeat began, and a clean-clone CI run killed restarted workers over and over
    (session 46). Slowed here to 2.5 s, the read and the fit after it are said every second,
    and done before the first frame that needs them."""
    import threading

    from app.worker import Worker

    out, commands = queue.Queue(maxsize=64), queue.Queue()
    worker = Worker(templates, out, commands)
    check = worker.library._check_files

    def slow_check():
        time.sleep(2.5)
        check()

    worker.library._check_files = slow_check
    thread = threading.Thread(target=worker.run, args=(SourceSpec(kind="sim"),), daemon=True)
    thread.start()
    heard: list[tuple[float, dict]] = []
    try:
        while not heard or heard[-1][1]["type"] != "frame":
            heard.append((time.monotonic(), out.get(timeout=60)))
        fitted = not worker.coach.stale
    finally:
        commands.put({"cmd": "stop"})
        while thread.is_alive():
            with contextlib.suppress(queue.Empty):
                out.get(timeout=0.1)
    assert fitted  # before the first frame
    times = [t for t, _ in heard]
    gaps = [b - a for a, b in pairwise(times)]
    assert max(gaps) < 2.5, gaps  # the read alone lasts 2.5 s
    loading = [m for _, m in heard if m.get("doing") == "loading templates"]
    assert len(loading) >= 2 and all(m["state"] == "starting" for m in loading)
    assert all(m["source"]["kind"] == "sim" for m in loading)


def test_templates_enrolled_during_a_frame_are_fitted_at_the_next_frames_start_said(
    default_templates, tmp_path, monkeypatch
):
    """A first start: the defaults' index is written while the worker streams with no
    models. Written after a frame's check and before its coach ran, the coach fitted
    inside that frame, where no heartbeat says so (the web side kills a worker silent for
    ``worker_silent_s``; a loaded clean clone's first-start test never heard "loading
    templates"). The library is read only at the frame's start: the fit is done there,
    said every second."""
    import threading

    from app import worker as worker_module
    from app.worker import Worker
    from pipeline.coach.templates import TemplateLibrary

    folder = tmp_path / "templates"
    TemplateLibrary(folder, create=True)
    out, commands = queue.Queue(maxsize=64), queue.Queue()
    worker = Worker(str(folder), out, commands)
    step = worker_module.Pipeline.step
    steps = {"n": 0, "fitted_in_the_frame": None}

    def enrolling_step(self, frame, captured):
        steps["n"] += 1
        if steps["n"] != 5:
            return step(self, frame, captured)
        library_of(default_templates, folder, {"deep_squat"})  # after the frame's check
        result = step(self, frame, captured)
        steps["fitted_in_the_frame"] = bool(worker.coach.models())
        return result

    monkeypatch.setattr(worker_module.Pipeline, "step", enrolling_step)
    refit = worker.coach._refit

    def slow_refit():  # the 132 defaults take seconds: long enough for beats
        time.sleep(2.5)
        return refit()

    worker.coach._refit = slow_refit
    thread = threading.Thread(target=worker.run, args=(SourceSpec(kind="sim"),), daemon=True)
    thread.start()
    heard: list[dict] = []
    try:
        while not worker.coach.models() or len(kinds(heard, "frame")) < 10:
            heard.append(out.get(timeout=60))
    finally:
        commands.put({"cmd": "stop"})
        while thread.is_alive():
            with contextlib.suppress(queue.Empty):
                out.get(timeout=0.1)
    assert steps["fitted_in_the_frame"] is False
    written = [i for i, m in enumerate(heard) if m["type"] == "frame"][4]  # the fifth frame
    loading = [m for m in heard[written:] if m.get("doing") == "loading templates"]
    assert len(loading) >= 2, [m.get("doing") or m["type"] for m in heard[written:]]
    assert sorted(worker.coach.models()) == ["deep_squat"]


def test_a_library_changed_while_streaming_is_refitted_while_the_frames_go_on(
    default_templates, tmp_path
):
    """Templates enrolled while the worker streams (a coach's enrolment): refitting the
    coach for the default library's 132 templates stalled the frames ~4 s. The coach
    refits on its thread (held here until released): the frames go on, the status says
    so, and the new templates count the set's reps once they are in."""
    import threading

    folder = library_of(default_templates, tmp_path / "templates", {"deep_squat"})
    run = Running(str(folder), SourceSpec(kind="sim", exercise="sit_to_stand"))
    release = threading.Event()
    try:
        run.until(lambda ms: kinds(ms, "frame"))  # the first fit (the squats) is done
        refit = run.worker.coach._refit

        def held():
            assert release.wait(90)
            return refit()

        run.worker.coach._refit = held
        library_of(default_templates, folder, {"sit_to_stand"})
        start = len(run.messages)

        def updating(ms):
            since = ms[start:]
            told = [m for m in kinds(since, "status") if m.get("templates") == "updating"]
            return told and len(kinds(ms[ms.index(told[0]) :], "frame")) >= 30

        run.until(updating)  # a second of frames since the worker said it was refitting
        assert run.worker.coach.refitting and run.worker.coach.stale
        assert not any(r["exercise"] == "sit_to_stand" for r in kinds(run.messages, "rep"))
        release.set()
        run.until(lambda ms: any(r["exercise"] == "sit_to_stand" for r in kinds(ms[start:], "rep")))
        run.until(lambda ms: kinds(ms, "status")[-1].get("templates") == "ready")
    finally:
        release.set()
        run.stop()
    assert sorted(run.worker.coach.models()) == ["deep_squat", "sit_to_stand"]


def test_of_switches_queued_faster_than_sources_open_only_the_last_is_opened(templates):
    """A user clicking through the picker: each source opened in turn took a second or more
    (the simulator's process starts, a camera opens), so the one asked for last came after
    all of them; the skipped ones are never opened."""
    run = Running(templates, SourceSpec(kind="sim", seed=0))
    try:
        run.until(lambda ms: len(kinds(ms, "frame")) >= 3)
        run.messages.clear()
        for seed in (1, 2, 3, 4):
            run.commands.put(
                {"cmd": "source", "spec": SourceSpec(kind="sim", seed=seed).model_dump()}
            )
        opened = lambda m: m["type"] == "status" and m["source"]["seed"] != 0  # noqa: E731
        messages = run.until(lambda ms: any(m["state"] == "running" for m in filter(opened, ms)))
    finally:
        run.stop()
    assert {m["source"]["seed"] for m in filter(opened, messages)} == {4}
