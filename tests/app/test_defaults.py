"""The default library: what a new installation starts with."""

import numpy as np
import pytest

from app.defaults import MARKER, PEOPLE, enroll_defaults
from pipeline.coach.coach import Coach
from pipeline.coach.live import LiveCoach
from pipeline.coach.reps import score_file
from pipeline.coach.templates import TemplateLibrary
from pipeline.fusion import Fuser
from pipeline.sim.exercises import EXERCISES, get_exercise
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession, simulate


@pytest.fixture(scope="module")
def coach(templates) -> Coach:
    """One coach of the default library for the module (its build is most of a test)."""
    return Coach(TemplateLibrary(templates))


def test_every_simulator_exercise_is_enrolled_once(templates):
    """On the run's one enrolment into an empty folder (``default_templates``), copied."""
    library = TemplateLibrary(templates)
    assert (library.root / MARKER).read_text() == f"{len(library.templates())} templates\n"
    assert set(library.exercises()) == set(EXERCISES)
    for exercise in EXERCISES:  # every form error has an example from each person
        examples = [t for t in library.templates(exercise) if not t.correct]
        assert sorted(t.error for t in examples) == sorted(
            e.name for e in get_exercise(exercise).form_errors for _ in PEOPLE
        )
    assert enroll_defaults(library) == 0  # the marker: not twice


@pytest.mark.parametrize(
    ("exercise", "error"),
    [("lateral_raise", "half_range"), ("deep_squat", "shallow"), ("hurdle_step", "low_step"),
     ("arnold_press", "no_rotation")],
)  # fmt: skip
def test_a_new_persons_form_error_is_flagged_and_named(coach, exercise, error):
    """The dashboard offers each form error of the simulator; with only good reps enrolled
    these reps of a new person were often called standard, and no cue could name the
    mistake (on six people, every error: 210 of 336 flagged, none named; with the error
    examples 277 and 259)."""
    spec = SessionSpec(exercise=exercise, reps=3, seed=9, form_error=error)
    recording = simulate(spec, with_depth=False)
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == [exercise] * 3
    for rep in reps:
        assert not rep.standard
        assert rep.cues[0] == f"looks like the mistake '{error.replace('_', ' ')}'"


def test_a_new_persons_hurdle_step_is_named_a_hurdle_step(coach):
    """The simulator offers it in the dashboard; with only the paper's five enrolled it
    was called a deadlift, rep after rep."""
    for side in ("right", "left"):
        recording = simulate(
            SessionSpec(exercise="hurdle_step", reps=2, seed=7, side=side), with_depth=False
        )
        sequence = recording.sensor_sequence()
        for start, end in recording.reps.tolist():
            assert coach.score_sequence(sequence, start, end + 1).exercise == "hurdle_step"


def test_a_press_sets_set_up_does_not_hold_the_focus_from_its_first_reps(coach):
    """Lifting the dumbbells to the shoulders (0.8 s) is nearest a one-arm abduction, whose
    reps take 3-4 s; it set the live coach's focus there and the first two presses were
    not counted."""
    spec = SessionSpec(exercise="shoulder_press", reps=5, seed=8, walk_in=True)
    recording = simulate(spec, with_depth=False)
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == ["shoulder_press"] * 5
    for rep, (start, end) in zip(reps, recording.reps.tolist(), strict=True):
        assert max(rep.start_frame, start) < min(rep.end_frame, end)  # the same rep


def test_sitting_down_before_a_sit_to_stand_set_is_not_a_rep(coach):
    """The set begins standing: sitting down and the first rise are nearest a deadlift
    (not within its threshold) and set the focus there; the deadlift's detector, at rest
    standing, then cut the first reps from mid-rise to mid-rise (scored about 5), and the
    set-up was counted as a deadlift. A rep that recognition names strictly now takes such
    a provisional focus over at once, and takes back the rep it began inside."""
    recording = simulate(SessionSpec(exercise="sit_to_stand", reps=5, seed=1), with_depth=False)
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == ["sit_to_stand"] * 5
    for rep, (start, end) in zip(reps, recording.reps.tolist(), strict=True):
        shared = min(rep.end_frame, end) - max(rep.start_frame, start) + 1
        assert shared > 0.5 * (max(rep.end_frame, end) - min(rep.start_frame, start) + 1)


@pytest.mark.parametrize("seed", [2, 3])
def test_a_sit_to_stand_set_with_incomplete_rises_is_counted_rep_by_rep(coach, seed):
    """The same set-up, but each rise stops short: its first rep rose less along the sit
    to stand's axis than the set-up along the deadlift's, so it could not take the focus
    over, though it was a sit to stand at 0.04 of its distance and the set-up a deadlift at
    2.0; the deadlift's detector cut the set mid-rise to mid-rise (a deadlift and three
    sit to stands for three reps, each of those scored 0-1)."""
    spec = SessionSpec(exercise="sit_to_stand", reps=3, seed=seed, form_error="incomplete_stand")
    recording = simulate(spec, with_depth=False)
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == ["sit_to_stand"] * 3
    for rep, (start, end) in zip(reps, recording.reps.tolist(), strict=True):
        shared = min(rep.end_frame, end) - max(rep.start_frame, start) + 1
        assert shared > 0.5 * (max(rep.end_frame, end) - min(rep.start_frame, start) + 1)


@pytest.mark.parametrize(
    ("exercise", "seed"), [("lateral_raise", 8), ("hurdle_step", 8), ("shoulder_press", 7)]
)
def test_side_on_every_rep_of_a_set_is_counted_and_nothing_else(coach, exercise, seed):
    """The live path, fuser and coach, as the worker runs them, turned 90°. The fused far
    leg swings while its bone lengths settle, in the first 2-3 s: a rise of a fifth to a
    third of a hurdle step's, nearest a hurdle step. It set the focus and was counted
    (scored 0); the lateral raises after it went unknown as spans of the hurdle step's
    detector. And a press's first span, cut with its set-up, was like nothing (7.4 times
    its distance); the twin axis's tighter cut of the same rep took that verdict over
    without being recognised, and the rep was lost."""
    spec = SessionSpec(exercise=exercise, reps=3, seed=seed, yaw=90.0, distance=3.0)
    session = SimulatedSession(spec)
    fuser, live = Fuser(), LiveCoach(coach)
    for sim in session.frames():
        fused = fuser.step(sim.frame)
        live.push(np.asarray(fused.positions, float), np.asarray(fused.confidence, float))
    live.flush()
    assert [r.exercise for r in live.results] == [exercise] * 3
    for rep, (start, end) in zip(live.results, session.motion.reps.tolist(), strict=True):
        shared = min(rep.end_frame, end) - max(rep.start_frame, start) + 1
        assert shared > 0.5 * (max(rep.end_frame, end) - min(rep.start_frame, start) + 1)
