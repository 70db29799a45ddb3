"""A recorded file taken whole: one rep compared as one, a set judged by its reps."""

import numpy as np
import pytest

from pipeline.coach.coach import Coach, RepResult
from pipeline.coach.reps import SET_REPS, judge_set, score_file, split_reps
from pipeline.coach.templates import TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import KINECT_V2_25

FPS = 30.0


def _session(exercise: str, reps: int, seed: int) -> tuple[SkeletonSequence, list]:
    session = SimulatedSession(SessionSpec(exercise=exercise, reps=reps, seed=seed))
    return SkeletonSequence(FPS, "kinefit15", session.truth), list(session.motion.reps)


@pytest.fixture(scope="module")
def coach(tmp_path_factory) -> Coach:
    lib = TemplateLibrary(tmp_path_factory.mktemp("lib"), create=True)
    for exercise in ("lateral_raise", "deep_squat", "shoulder_press"):
        for seed in (1, 2, 3):
            seq, reps = _session(exercise, 2, seed)
            for a, b in reps:
                lib.add(seq.slice(a, b + 1), exercise, group=f"person-{seed}")
    return Coach(lib)


def test_a_set_taken_whole_is_judged_by_its_reps(coach):
    seq, _ = _session("deep_squat", 5, seed=8)
    reps = score_file(coach, seq)
    assert len(reps) == 5
    (whole,) = score_file(coach, seq, whole=True)
    assert (whole.start_frame, whole.end_frame) == (0, seq.n_frames - 1)
    assert whole.exercise == "deep_squat"
    assert whole.distance == pytest.approx(np.median([r.distance for r in reps]))
    assert whole.score == pytest.approx(np.mean([r.score for r in reps]))
    assert all(cue.endswith("of 5 reps)") for cue in whole.cues)
    # the same file compared as one movement with one-rep templates is far from all of them
    assert coach.score_sequence(seq).distance > 2 * whole.distance


def test_one_rep_taken_whole_is_compared_as_one(coach):
    seq, reps = _session("lateral_raise", 2, seed=9)
    one = seq.slice(reps[0][0], reps[0][1] + 1)
    assert score_file(coach, one, whole=True) == [coach.score_sequence(one)]
    assert len(score_file(coach, seq)) < SET_REPS
    assert score_file(coach, seq, whole=True) == [coach.score_sequence(seq)]


def _rep(exercise: str, distance: float, score: float, standard: bool, cues: list[str]):
    return RepResult(0, 10, exercise, f"{exercise}-t", distance, score, standard, cues, 2.0)


def test_the_sets_exercise_is_its_most_frequent_and_cues_say_how_often():
    reps = [
        _rep("deep_squat", 1.0, 80.0, True, ["knee: deeper"]),
        _rep("deep_squat", 3.0, 40.0, False, ["knee: deeper", "trunk: upright"]),
        _rep("sit_to_stand", 0.5, 90.0, True, []),
        _rep("deep_squat", 2.0, 45.0, False, ["knee: deeper"]),
    ]
    result = judge_set(reps, 400)
    assert (result.exercise, result.template) == ("deep_squat", "deep_squat-t")
    assert (result.start_frame, result.end_frame) == (0, 399)
    assert result.distance == 2.0 and result.score == pytest.approx(55.0)
    assert not result.standard  # one of three squats was standard
    # what the faulty reps were told, counted out of the set's squats
    assert result.cues == ["knee: deeper (2 of 3 reps)", "trunk: upright (1 of 3 reps)"]
    tie = judge_set([reps[0], reps[2]], 100)  # one rep each: the nearer exercise
    assert tie.exercise == "sit_to_stand"


@pytest.mark.parametrize(
    ("exercise", "seed", "walk_in"),
    [
        ("shoulder_press", 2, False),
        ("shoulder_press", 6, False),
        ("shoulder_press", 2, True),
        ("shoulder_press", 6, True),
        ("arnold_press", 4, False),
        ("arnold_press", 2, True),
    ],
)
def test_a_press_set_begun_with_the_arms_hanging_is_enrolled_rep_by_rep(exercise, seed, walk_in):
    """A simulated press set (the SDK skeleton) begins and ends with the arms hanging and
    rests at the shoulders between reps: the template-free first cut saw one 10-12 s span,
    which is no rep, and the file was enrolled as one template; with a walk in first, the
    walk's spans were reps too; and the Arnold press's lowering of the arms at the end was
    cut as a fourth rep. Now the set's rest is searched for, walks are left out, and a cut
    rep ten of the set's spreads from its reps is none of them: each of the three reps is
    cut, and nothing else."""
    spec = SessionSpec(exercise=exercise, reps=3, seed=seed, walk_in=walk_in)
    session = SimulatedSession(spec)
    positions, confidence = KINECT_V2_25.to_kinefit15(
        session.skeleton.astype(float), (session.skeleton_state > 0) * 1.0
    )
    cut = split_reps(SkeletonSequence(FPS, "kinefit15", positions, confidence))
    assert len(cut) == 3
    for (start, end), (first, last) in zip(session.motion.reps, cut, strict=True):
        assert first <= (start + end) // 2 <= last
        assert last - first + 1 >= 0.6 * (end - start + 1)


def test_a_real_set_recorded_at_10_hz_is_cut_into_its_reps_in_its_own_frames(uiprmd_dir):
    """Enrolling a file at a third of the templates' rate: it is cut on the coach's 30 Hz
    grid (at 10 Hz as it is, this set of ten internal-external rotations was cut in 3)."""
    from pipeline.io import read_sequence

    paths = sorted(uiprmd_dir.glob("correct/Positions/m09_s02_e*_positions.txt*"))
    seqs = [read_sequence(str(p)).to_kinefit15() for p in paths]
    positions = np.concatenate([s.positions for s in seqs])[::3]
    confidence = np.concatenate([s.confidence for s in seqs])[::3]
    cut = split_reps(SkeletonSequence(10.0, "kinefit15", positions, confidence))
    assert len(seqs) == len(cut) == 10
    ends = np.cumsum([len(s.positions) for s in seqs]) / 3  # where each true rep ends, 10 Hz
    assert all(abs(b - end) <= 10 for (_, b), end in zip(cut, ends, strict=True))
    assert all(0 <= a < b < len(positions) for a, b in cut)
