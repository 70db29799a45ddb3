"""The coach end to end on simulator reps: recognition, mirrored sides, standard, cues."""

import numpy as np
import pytest

from pipeline.coach.coach import UNKNOWN, Coach
from pipeline.coach.features import compute_features
from pipeline.coach.reps import score_file, split_reps
from pipeline.coach.segmentation import segment
from pipeline.coach.templates import TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession

EXERCISES = ("lateral_raise", "deep_squat", "standing_shoulder_abduction", "hurdle_step")


def _reps(spec: SessionSpec) -> list[SkeletonSequence]:
    session = SimulatedSession(spec)
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    return [seq.slice(a, b + 1) for a, b in session.motion.reps]


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    lib = TemplateLibrary(tmp_path_factory.mktemp("lib"), create=True)
    for ex in EXERCISES:
        for seed in (1, 2, 3):
            for rep in _reps(SessionSpec(exercise=ex, reps=2, seed=seed)):
                lib.add(rep, ex, group=f"person-{seed}")
    return lib


@pytest.mark.parametrize("exercise", EXERCISES)
def test_a_new_persons_reps_are_recognised(library, exercise):
    coach = Coach(library)
    for rep in _reps(SessionSpec(exercise=exercise, reps=2, seed=9)):
        result = coach.score_sequence(rep)
        assert result.exercise == exercise
        assert 0 <= result.score <= 100 and result.cues


def test_a_left_limb_rep_matches_a_right_limb_template_and_names_the_left(library):
    coach = Coach(library)
    rep = _reps(SessionSpec(exercise="standing_shoulder_abduction", reps=1, seed=9, side="left"))[0]
    result = coach.score_sequence(rep)
    assert result.exercise == "standing_shoulder_abduction" and result.side == "mirrored"
    bad = _reps(
        SessionSpec(
            exercise="standing_shoulder_abduction", reps=1, seed=9, side="left",
            form_error="half_range",
        )
    )[0]  # fmt: skip
    cues = " ".join(coach.score_sequence(bad).cues)
    assert "left" in cues and "right" not in cues


def test_a_form_error_scores_lower_than_a_good_rep(library):
    coach = Coach(library)
    good = coach.score_sequence(_reps(SessionSpec(exercise="deep_squat", reps=1, seed=8))[0])
    shallow = coach.score_sequence(
        _reps(SessionSpec(exercise="deep_squat", reps=1, seed=8, form_error="shallow"))[0]
    )
    assert shallow.exercise == "deep_squat" and shallow.score < good.score
    assert not shallow.standard
    assert any("knee" in c or "hip" in c for c in shallow.cues)


def test_error_examples_name_the_mistake(library, tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for t in library.templates("deep_squat"):
        lib.add(library.sequence(t), "deep_squat", group=t.group)
    for seed in (1, 2):
        for rep in _reps(
            SessionSpec(exercise="deep_squat", reps=2, seed=seed, form_error="knees_caving")
        ):
            lib.add(rep, "deep_squat", error="knees_caving", group=f"person-{seed}")
    result = Coach(lib).score_sequence(
        _reps(SessionSpec(exercise="deep_squat", reps=1, seed=7, form_error="knees_caving"))[0]
    )
    assert not result.standard and "knees caving" in result.cues[0]


def test_bad_input_gives_unknown_not_an_exception(library, tmp_path):
    coach = Coach(library)
    still = SkeletonSequence(30.0, "kinefit15", np.full((2, 15, 3), np.nan))
    assert coach.score_sequence(still).exercise == UNKNOWN
    empty = Coach(TemplateLibrary(tmp_path / "empty", create=True))
    rep = _reps(SessionSpec(exercise="deep_squat", reps=1, seed=1))[0]
    assert empty.score_sequence(rep).cues == ["no templates enrolled"]
    one = SkeletonSequence(30.0, "kinefit15", rep.positions[:1])
    assert coach.score_sequence(one).exercise == UNKNOWN


def test_adding_a_template_needs_no_restart(library, tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for t in library.templates("deep_squat"):
        lib.add(library.sequence(t), "deep_squat", group=t.group)
    coach = Coach(lib)
    raise_rep = _reps(SessionSpec(exercise="lateral_raise", reps=1, seed=9))[0]
    assert coach.score_sequence(raise_rep).exercise != "lateral_raise"
    for t in library.templates("lateral_raise"):
        lib.add(library.sequence(t), "lateral_raise", group=t.group)
    assert coach.score_sequence(raise_rep).exercise == "lateral_raise"


def test_a_session_is_cut_into_its_reps():
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=5, seed=4))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    spans = segment(compute_features(seq.positions).values)
    assert len(spans) == 5
    for span, (start, end) in zip(spans, session.motion.reps, strict=True):
        assert span.end <= end + 15  # emitted within 0.5 s of the rep's end
        assert span.start <= (start + end) // 2 <= span.end  # around the rep's middle
        assert span.end - span.start >= 0.55 * (end - start)  # most of it (not the slow tails)
    assert split_reps(seq) == [(s.start, s.end) for s in spans]
    single = seq.slice(*session.motion.reps[0] + np.array([0, 1]))
    assert split_reps(single) == [(0, single.n_frames - 1)]


def test_score_file_whole_and_segmented(library):
    session = SimulatedSession(SessionSpec(exercise="hurdle_step", reps=3, seed=6))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    coach = Coach(library)
    assert len(score_file(coach, seq, whole=True)) == 1
    results = score_file(coach, seq)
    assert len(results) == 3 and all(r.exercise == "hurdle_step" for r in results)
