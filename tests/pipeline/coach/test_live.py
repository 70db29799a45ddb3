from dataclasses import replace
from itertools import pairwise

import numpy as np
import pytest

from pipeline.coach.coach import UNKNOWN, Coach, RepResult
from pipeline.coach.features import CHANNELS
from pipeline.coach.live import LiveCoach
from pipeline.coach.reps import score_file, split_reps
from pipeline.coach.templates import TemplateLibrary
from pipeline.io import read_sequence
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import KINECT_V2_25


def _squat_library(tmp_path) -> TemplateLibrary:
    """Deep squats of two simulated people, two reps each (true skeletons)."""
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for seed in (1, 2):
        session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=2, seed=seed))
        seq = SkeletonSequence(30.0, "kinefit15", session.truth)
        for a, b in session.motion.reps:
            lib.add(seq.slice(a, b + 1), "deep_squat", group=f"p{seed}")
    return lib


def test_live_stream_counts_and_scores_reps_as_they_end(tmp_path):
    lib = _squat_library(tmp_path)
    live = LiveCoach(Coach(lib))
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=4, seed=7))
    positions, confidence = KINECT_V2_25.to_kinefit15(
        session.skeleton.astype(float), (session.skeleton_state > 0) * 1.0
    )
    events = []
    for i, (p, c) in enumerate(zip(positions, confidence, strict=True)):
        result = live.push(p, c)
        if result is not None:
            events.append((i, result))
    assert live.count == 4
    for (i, result), (_, end) in zip(events, session.motion.reps, strict=True):
        assert result.exercise == "deep_squat" and i <= end + 15  # within 0.5 s of the end
    assert live.push(np.full((15, 3), np.nan), np.zeros(15)) is None


def test_a_rep_says_when_it_ended_in_the_streams_time(tmp_path):
    """A rep held for its second half is returned after its end: the worker judges what
    was out of view, and the dashboard marks it, at the end itself."""
    live = LiveCoach(Coach(_squat_library(tmp_path)))
    positions, confidence, _ = _sdk_stream(SessionSpec(exercise="deep_squat", reps=1, seed=7))
    results = []
    for i, (p, c) in enumerate(zip(positions, confidence, strict=True)):
        results += [r for r, _ in live.push_timed(p, c, 100.0 + i / 30.0)]  # from 100 s
    (result,) = results
    assert live.ended_at(result) == pytest.approx(100.0 + result.end_frame / 30.0)
    held = replace(result, end_frame=live.frame - 15)
    assert live.ended_at(held) == pytest.approx(100.0 + live.frame / 30.0 - 0.5)


def _sdk_stream(spec: SessionSpec) -> tuple[np.ndarray, np.ndarray, SimulatedSession]:
    session = SimulatedSession(spec)
    positions, confidence = KINECT_V2_25.to_kinefit15(
        session.skeleton.astype(float), (session.skeleton_state > 0) * 1.0
    )
    return positions, confidence, session


def test_frames_pushed_with_their_times_at_the_grids_rate_give_the_same_reps(tmp_path):
    lib = _squat_library(tmp_path)
    positions, confidence, _ = _sdk_stream(SessionSpec(exercise="deep_squat", reps=3, seed=7))
    untimed, timed = LiveCoach(Coach(lib)), LiveCoach(Coach(lib))
    events = []
    for i, (p, c) in enumerate(zip(positions, confidence, strict=True)):
        result = untimed.push(p, c)
        ended = timed.push_timed(p, c, i / 30)
        assert [r for r, _ in ended] == ([] if result is None else [result])
        events += ended
    assert timed.count == 3 and all(set_up is None for _, set_up in events)


def test_a_camera_whose_frames_were_missed_is_coached_in_the_worlds_time(tmp_path):
    """A worker that kept up with about 12 of a 30 Hz camera's frames a second: each rep is
    counted, ends where it ended and takes as long as it took."""
    lib = _squat_library(tmp_path)
    positions, confidence, session = _sdk_stream(SessionSpec(exercise="deep_squat", reps=4, seed=7))
    rng = np.random.default_rng(1)
    taken = np.unique((np.cumsum(rng.uniform(0.8, 1.2, 400) / 12) * 30).astype(int))
    taken = taken[taken < len(positions)]
    live = LiveCoach(Coach(lib))
    for i in taken:
        live.push_timed(positions[i], confidence[i], i / 30)
    assert live.count == 4
    for result, (start, end) in zip(live.results, session.motion.reps, strict=True):
        assert result.exercise == "deep_squat"
        assert abs(result.end_frame - end) <= 15  # grid rows are 30 Hz frames
        assert result.tempo_s == pytest.approx((end - start + 1) / 30, rel=0.25)


def test_the_library_is_asked_twice_a_second_and_a_new_template_counts_from_then(tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=2, seed=1))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    a, b = session.motion.reps[0]
    lib.add(seq.slice(a, b + 1), "deep_squat", group="p1")
    coach = Coach(lib)
    calls = []
    ask = coach.motion_axes
    coach.motion_axes = lambda: calls.append(1) or ask()
    live = LiveCoach(coach)
    rows = np.full((90, len(CHANNELS)), np.nan)  # no one in view
    for row in rows:
        live.push_features(row)
    assert len(calls) == 6  # every 0.5 s, not every frame
    first = live._segmenter
    a, b = session.motion.reps[1]
    lib.add(seq.slice(a, b + 1), "deep_squat", group="p2")
    for row in rows[:15]:
        live.push_features(row)
    assert live._segmenter is not first  # rebuilt within 0.5 s of the library's change


def test_an_unknown_result_is_returned_but_is_not_a_rep_live_or_in_score_file(tmp_path):
    """One definition of a rep for the live counter, ``kinefit score`` and the evaluation."""
    lib = _squat_library(tmp_path)

    class SecondRepUnknown(Coach):
        calls = 0

        def score_features(self, *args, **kwargs) -> RepResult:
            result = super().score_features(*args, **kwargs)
            SecondRepUnknown.calls += 1
            return replace(result, exercise=UNKNOWN) if self.calls == 2 else result

    coach = SecondRepUnknown(lib)
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=4, seed=7))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    live = LiveCoach(coach)
    returned = [live.push(p, c) for p, c in zip(seq.positions, seq.confidence, strict=True)]
    names = [r.exercise for r in returned if r is not None]
    assert names == ["deep_squat", UNKNOWN, "deep_squat", "deep_squat"]
    assert live.count == len(live.results) == 3
    assert UNKNOWN not in {r.exercise for r in live.results}
    SecondRepUnknown.calls = 0
    assert [r.exercise for r in score_file(coach, seq)] == ["deep_squat"] * 3


@pytest.fixture(scope="module")
def kimore_sets(kimore_dir) -> dict[int, SkeletonSequence]:
    return {n: read_sequence(kimore_dir / f"JointPositionExercise{n}.csv") for n in range(1, 6)}


def test_one_persons_kimore_library_counts_an_arm_lift_set_as_arm_lifts(tmp_path, kimore_sets):
    """Several detectors propose one rep; a part of it (the arms overhead, as in the trunk
    tilt) must not decide the whole rep's recognition: with the arm lift, trunk tilt and
    pelvis turn enrolled from one person, every rep of the arm-lift set was counted as a
    half-rep of the other two."""
    library = TemplateLibrary(tmp_path / "templates", create=True)
    for number in (1, 2, 4):
        seq = kimore_sets[number]
        for start, end in split_reps(seq):
            library.add(seq.slice(start, end + 1), f"kimore_{number}", group="kimore-person")
    lifts = kimore_sets[1]
    results = score_file(Coach(library), lifts)
    assert [r.exercise for r in results] == ["kimore_1"] * len(split_reps(lifts))


@pytest.fixture(scope="module")
def kimore_library(tmp_path_factory, kimore_sets) -> TemplateLibrary:
    """All five KIMORE sets of one person enrolled as five exercises, once for the module
    (the enrolment, each set cut into its reps, was most of each test's time)."""
    library = TemplateLibrary(tmp_path_factory.mktemp("kimore") / "templates", create=True)
    for n, seq in kimore_sets.items():
        for start, end in split_reps(seq):
            library.add(seq.slice(start, end + 1), f"kimore_{n}", group="kimore-person")
    return library


@pytest.mark.parametrize("number", [1, 2, 3, 4, 5])
def test_one_persons_kimore_library_names_each_sets_reps_its_own_exercise(
    kimore_library, kimore_sets, number
):
    """Each set scored against all five KIMORE sets of one person. The trunk-rotation set's
    reps alternated with pelvis turns (4 of its 9 reps) while its references overlapped
    each other by up to half; then one, the arms going up before the set, was taken for a
    pelvis turn, until the segmenter held the trunk's axes at their rest while the trunk
    turned the other way."""
    names = [r.exercise for r in score_file(Coach(kimore_library), kimore_sets[number])]
    assert len(names) >= 4
    assert all(name == f"kimore_{number}" for name in names)


def test_templates_recorded_at_another_rate_are_compared_in_the_worlds_time(tmp_path):
    """The same people's squats enrolled from 15 Hz recordings score a 30 Hz set as the
    30 Hz recordings do: each template goes on the coach's 30 Hz grid."""
    full = _squat_library(tmp_path / "30")
    half = TemplateLibrary(tmp_path / "15", create=True)
    for template in full.templates():
        seq = full.sequence(template)
        low = SkeletonSequence(15.0, seq.layout, seq.positions[::2], seq.confidence[::2])
        half.add(low, "deep_squat", group=template.group)
    positions, confidence, _ = _sdk_stream(SessionSpec(exercise="deep_squat", reps=3, seed=7))
    results = {}
    for name, lib in (("30", full), ("15", half)):
        live = LiveCoach(Coach(lib))
        for p, c in zip(positions, confidence, strict=True):
            live.push(p, c)
        results[name] = live.results
    assert len(results["15"]) == len(results["30"]) == 3
    for a, b in zip(results["15"], results["30"], strict=True):
        assert a.exercise == b.exercise == "deep_squat"
        assert abs(a.end_frame - b.end_frame) <= 5
        assert a.distance == pytest.approx(b.distance, rel=0.3)


def test_a_kimore_set_alternating_sides_is_scored_rep_for_rep_as_it_was_enrolled(
    tmp_path, kimore_dir
):
    """KIMORE's trunk tilts go left, right, left...: enrolled, the set gave nine
    references; scored against them, five spans of a tilt and a half (each side's rep
    rose from the other side's peak), two of them "needs correction". A tilt's mirrored
    axis points against its own, and the segmenter now takes a level below its rest as
    the other side's movement."""
    seq = read_sequence(kimore_dir / "JointPositionExercise2.csv")
    library = TemplateLibrary(tmp_path / "templates", create=True)
    enrolled = split_reps(seq)
    for start, end in enrolled:
        library.add(seq.slice(start, end + 1), "trunk_tilt", group="kimore-person")
    reps = score_file(Coach(library), seq)
    assert len(reps) == len(enrolled) == 9
    for rep, (start, end) in zip(reps, enrolled, strict=True):
        assert abs(rep.start_frame - start) <= 15 and abs(rep.end_frame - end) <= 15
    assert all(b.start_frame >= a.end_frame for a, b in pairwise(reps))


@pytest.fixture(scope="module")
def default_coach(default_templates) -> Coach:
    """The library a new installation starts with (every simulator exercise, error
    examples too), read only."""
    return Coach(TemplateLibrary(default_templates))


def _joined(coach: Coach, exercise: str, share: float | None, reps: int = 5, seed: int = 0):
    """A simulated set's SDK skeleton fed live from ``share`` of its first rep on (None: from
    its start): the reps counted, and the true reps begun after the join."""
    positions, confidence, session = _sdk_stream(
        SessionSpec(exercise=exercise, reps=reps, seed=seed)
    )
    (start, end), *_ = session.motion.reps
    first = 0 if share is None else int(start + share * (end - start))
    live = LiveCoach(coach)
    for i in range(first, len(positions)):
        live.push_timed(positions[i], confidence[i], i / 30.0)
    truth = [(a - first, b - first) for a, b in session.motion.reps if a >= first]
    return live.results, truth


def _matched(results: list[RepResult], truth: list[tuple[int, int]], exercise: str) -> int:
    """True reps a counted rep of ``exercise`` covers more than half of (intersection over
    union)."""

    def iou(r: RepResult, a: int, b: int) -> float:
        shared = min(b, r.end_frame) - max(a, r.start_frame)
        return shared / (max(b, r.end_frame) - min(a, r.start_frame))

    return sum(any(r.exercise == exercise and iou(r, a, b) > 0.5 for r in results)
               for a, b in truth)  # fmt: skip


def test_a_deep_squat_set_joined_at_its_bottom_is_counted_as_squats(default_coach):
    """A worker started mid-set (or templates enrolled mid-set, as a first start does):
    the sit to stand's detector, whose rest is seated, cut the stream from bottom to
    bottom, each span nearest a sit to stand (scored 0-12), and the whole set was counted
    as sit to stands: 0 of 4 squats. Standing to standing, they are squats at 0.07 of the
    distance where the sit to stand's reading was at 1.6; the second time the squat's
    reading is so much nearer, it takes the focus, and the rep it overlaps back."""
    results, truth = _joined(default_coach, "deep_squat", share=0.5)
    assert len(truth) == 4
    assert _matched(results, truth[1:], "deep_squat") == 3
    assert [r.exercise for r in results[1:]] == ["deep_squat"] * 3


@pytest.mark.parametrize("share", [None, 0.5])
def test_an_arnold_press_set_is_not_counted_as_the_shoulder_presses_it_holds(default_coach, share):
    """Each Arnold press ends in a shoulder press, whose detector rose further along its
    axis: from the fifth rep on (from the start) or from the first (joined mid-rep), the
    set was counted as shoulder presses. Its reps are nearer the Arnold press's templates
    (0.09 of the distance at which they would be unknown, against 0.36-0.48): from the
    start, no shoulder press takes the focus; joined mid-rep, the first rep's press does,
    and the Arnold press's reading takes it back."""
    results, truth = _joined(default_coach, "arnold_press", share, reps=6)
    later = truth if share is None else truth[2:]
    assert _matched(results, later, "arnold_press") == len(later)
    assert {r.exercise for r in results[-len(later) :]} == {"arnold_press"}
