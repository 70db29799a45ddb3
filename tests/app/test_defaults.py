"""The default library: what a new installation starts with."""

from app.defaults import enroll_defaults
from pipeline.coach.coach import Coach
from pipeline.coach.reps import score_file
from pipeline.coach.templates import TemplateLibrary
from pipeline.sim.exercises import EXERCISES
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import simulate


def test_every_simulator_exercise_is_enrolled_once(tmp_path):
    library = TemplateLibrary(tmp_path, create=True)
    assert enroll_defaults(library) > 0
    assert set(library.exercises()) == set(EXERCISES)
    assert enroll_defaults(library) == 0  # the marker: not twice


def test_a_new_persons_hurdle_step_is_named_a_hurdle_step(templates):
    """The simulator offers it in the dashboard; with only the paper's five enrolled it
    was called a deadlift, rep after rep."""
    coach = Coach(TemplateLibrary(templates))
    for side in ("right", "left"):
        recording = simulate(
            SessionSpec(exercise="hurdle_step", reps=2, seed=7, side=side), with_depth=False
        )
        sequence = recording.sensor_sequence()
        for start, end in recording.reps.tolist():
            assert coach.score_sequence(sequence, start, end + 1).exercise == "hurdle_step"


def test_a_press_sets_set_up_does_not_hold_the_focus_from_its_first_reps(templates):
    """Lifting the dumbbells to the shoulders (0.8 s) is nearest a one-arm abduction, whose
    reps take 3-4 s; it set the live coach's focus there and the first two presses were
    not counted."""
    coach = Coach(TemplateLibrary(templates))
    recording = simulate(SessionSpec(exercise="shoulder_press", reps=5, seed=8, walk_in=True))
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == ["shoulder_press"] * 5
    for rep, (start, end) in zip(reps, recording.reps.tolist(), strict=True):
        assert max(rep.start_frame, start) < min(rep.end_frame, end)  # the same rep


def test_sitting_down_before_a_sit_to_stand_set_is_not_a_rep(templates):
    """The set begins standing: sitting down and the first rise are nearest a deadlift
    (not within its threshold) and set the focus there; the deadlift's detector, at rest
    standing, then cut the first reps from mid-rise to mid-rise (scored about 5), and the
    set-up was counted as a deadlift. A rep that recognition names strictly now takes such
    a provisional focus over at once, and takes back the rep it began inside."""
    coach = Coach(TemplateLibrary(templates))
    recording = simulate(SessionSpec(exercise="sit_to_stand", reps=5, seed=1))
    reps = score_file(coach, recording.sensor_sequence())
    assert [r.exercise for r in reps] == ["sit_to_stand"] * 5
    for rep, (start, end) in zip(reps, recording.reps.tolist(), strict=True):
        shared = min(rep.end_frame, end) - max(rep.start_frame, start) + 1
        assert shared > 0.5 * (max(rep.end_frame, end) - min(rep.start_frame, start) + 1)
