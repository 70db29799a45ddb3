"""Rep segmentation: the hysteresis, motion axes, the template-driven segmenter on simulated
streams, with jitter, idle, walking in and the other limb (real UI-PRMD streams:
``test_segmentation_real.py``)."""

from collections.abc import Callable
from itertools import pairwise

import numpy as np
import pytest

from pipeline.coach.coach import Coach
from pipeline.coach.features import DIRECTION_COLUMNS, compute_features
from pipeline.coach.hysteresis import Hysteresis, RepSpan, SegmenterConfig
from pipeline.coach.live import LiveCoach
from pipeline.coach.phase import phase
from pipeline.coach.recognition import Recognition
from pipeline.coach.segmentation import TemplateSegmenter, motion_axes
from pipeline.coach.sides import one_side
from pipeline.coach.templates import Template, TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import JOINTS, KINECT_V2_25

FPS = 30.0


def _bumps(n: int, frames: int = 60, gap: int = 20, jitter: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(0)
    one = np.concatenate([np.sin(np.linspace(0, np.pi, frames)) ** 2, np.zeros(gap)])
    level = np.concatenate([np.zeros(45), np.tile(one, n), np.zeros(45)])
    return level + jitter * rng.standard_normal(len(level))


def _cut(level: np.ndarray, **config) -> list:
    detector = Hysteresis(FPS, SegmenterConfig(**config), 0.15, adaptive=False)
    return [s for s in (detector.push(i, v) for i, v in enumerate(level)) if s is not None]


def test_hysteresis_counts_bumps_and_ignores_jitter():
    spans = _cut(_bumps(6, jitter=0.03))
    assert len(spans) == 6
    ends = [45 + k * 80 + 59 for k in range(6)]
    for span, end in zip(spans, ends, strict=True):
        assert end - 15 <= span.end <= end + 15  # within 0.5 s of the bump's end
    assert _cut(0.02 * np.random.default_rng(1).standard_normal(600)) == []  # idle: none


def test_hysteresis_drops_reps_shorter_than_min_seconds():
    assert _cut(_bumps(4, frames=12), lead_seconds=0.0) == []
    assert len(_cut(_bumps(4, frames=12), lead_seconds=0.0, min_seconds=0.3)) == 4


def test_a_rep_starts_where_the_level_leaves_the_bottom_not_at_the_idles_start():
    spans = _cut(_bumps(2))  # the first bump begins at frame 45, after 45 idle frames
    assert 45 - 15 <= spans[0].start <= 50  # at most lead_seconds (0.5 s) before


def test_a_rep_starts_where_the_level_leaves_the_bottom_not_at_a_dip_before_an_idle():
    """A dip (the end of a walk), then 3 s idle 0.06 above it (more than the bottom band of
    a quarter of the 0.15 start threshold), then a rep: it starts at the rep."""
    level = np.concatenate([np.full(20, -0.04), np.full(90, 0.02), _bumps(1)[45:]])
    spans = _cut(level)
    assert len(spans) == 1 and 110 - 15 <= spans[0].start <= 115  # the bump starts at 110,
    # and a rep may start up to lead_seconds (0.5 s) before leaving the bottom


def _lift(frames: int = 40) -> np.ndarray:
    return np.sin(np.linspace(0, np.pi, frames)) ** 2


def _double_lift() -> np.ndarray:
    """One rep that moves twice, dipping to 20 % in between (a hurdle step lifted twice)."""
    up, down = _lift()[:20], _lift()[20:]
    return np.concatenate([up, 0.2 + 0.8 * down, 0.2 + 0.8 * up, down])


def test_phase_is_the_share_of_a_template_the_candidate_aligns_with():
    curves = [_double_lift()]
    half = curves[0][:40]  # up and down to the dip
    assert 0.3 < phase(half, curves) < 0.6
    assert phase(curves[0], curves) > 0.95
    assert phase(0.3 * curves[0], curves) > 0.95  # shallow but whole: compared by shape
    # against single-lift templates it is a whole rep, ended a little before rest
    assert phase(half, [_lift()]) > SegmenterConfig().whole_phase


def _cut_with_phase(level: np.ndarray, curves: list[np.ndarray]) -> list:
    """Hysteresis on ``level`` asking the templates' phase of each rep so far."""

    def share(start: int, end: int, start_level: float) -> float:
        return phase(level[start : end + 1] - start_level, curves)

    detector = Hysteresis(FPS, SegmenterConfig(), 0.15, adaptive=False, phase=share)
    return [s for s in (detector.push(i, v) for i, v in enumerate(level)) if s is not None]


def test_a_rep_that_moves_twice_is_one_rep_when_its_templates_move_twice():
    rest = np.zeros(30)
    level = np.concatenate([rest, *[np.concatenate([_double_lift(), rest]) for _ in range(4)]])
    level = level + 0.01 * np.random.default_rng(2).standard_normal(len(level))
    assert len(_cut(level)) == 8  # the level alone cuts each lift
    spans = _cut_with_phase(level, [_double_lift()])
    assert len(spans) == 4
    for k, span in enumerate(spans):
        end = 30 + k * (len(_double_lift()) + 30) + len(_double_lift()) - 1
        assert end - 15 <= span.end <= end + 15  # within 0.5 s of the rep's end
    assert len(_cut_with_phase(level, [_lift()])) == 8  # single-lift templates: 8 reps


def test_reps_that_do_not_come_back_to_rest_are_split_when_the_templates_say_whole():
    up, down = _lift(60)[:30], _lift(60)[30:]
    between = [0.35 + 0.65 * down, 0.35 + 0.65 * up]  # resting part-way (a lunge held down)
    level = np.concatenate([np.zeros(20), up, *between, *between, *between, down, np.zeros(30)])
    assert len(_cut(level)) == 1  # never back below 30 % of the rise: one long rep
    template = np.concatenate([np.zeros(3), _lift(60), np.zeros(3)])  # a rep cut at rest
    spans = _cut_with_phase(level, [template])
    assert len(spans) == 4
    for span, dip in zip(spans, [79, 139, 199], strict=False):
        assert dip - 5 <= span.end <= dip  # at the dip between reps, not later


def _cut_in_a_set(level: np.ndarray, typical: float | None) -> list:
    """Hysteresis whose templates call every rep whole, in a set whose reps are ``typical``
    frames long (None: not known yet)."""
    detector = Hysteresis(
        FPS, SegmenterConfig(), 0.15, adaptive=False, phase=lambda *_: 1.0, tempo=lambda: typical
    )
    return [s for s in (detector.push(i, v) for i, v in enumerate(level)) if s is not None]


def _set_of_two(*rest_of_it: np.ndarray) -> np.ndarray:
    """Two 60-frame reps (cut 69 frames long: a rep starts up to 0.5 s before it leaves the
    bottom), then what follows."""
    rest = np.zeros(20)
    return np.concatenate([rest, _lift(60), rest, _lift(60), rest, *rest_of_it, rest, rest])


def test_the_remainder_of_a_rep_ended_at_a_dip_is_not_a_rep_when_much_shorter_than_the_sets():
    up, down = _lift(60)[:30], _lift(60)[30:]
    third = np.concatenate([up, down[:22], 0.2 + 0.4 * _lift(20), np.linspace(0.2, 0.0, 5)])
    level = _set_of_two(third)  # falls to a dip, rises a little and comes down: one rep
    assert len(_cut_in_a_set(level, None)) == 4  # the level alone: the remainder is a rep
    spans = _cut_in_a_set(level, 69.0)
    assert len(spans) == 3 and spans[-1].end < 240  # ended at the dip, the remainder dropped


def test_a_short_rep_that_comes_back_to_rest_and_goes_on_at_once_is_one_rep():
    level = _set_of_two(_lift(18), np.zeros(3), _lift(18))  # a rep resting at the bottom
    assert len(_cut_in_a_set(level, None)) == 4
    spans = _cut_in_a_set(level, 69.0)
    assert len(spans) == 3 and spans[-1].start < 180 < 210 < spans[-1].end


def test_a_short_rep_on_its_own_is_still_a_rep_out_within_half_a_second():
    level = _set_of_two(_lift(20))
    detector = Hysteresis(
        FPS, SegmenterConfig(), 0.15, adaptive=False, phase=lambda *_: 1.0, tempo=lambda: 69.0
    )
    events = [(i, s) for i, s in ((i, detector.push(i, v)) for i, v in enumerate(level)) if s]
    assert len(events) == 3
    frame, span = events[-1]
    assert span.end <= 180 + 20 and frame <= span.end + 15


def test_a_quick_sets_next_rep_is_not_held_into_the_rep_before():
    """Reps that end a little above rest, each covering less than a whole template, are
    held for a second half; in a set of 42-frame reps at most a quarter of one (10 frames,
    not 0.5 s), so the next rep, rising 6 frames after, is a rep of its own."""
    one = np.concatenate([0.1 + 0.9 * _lift(30), np.full(6, 0.1)])
    level = np.concatenate([np.zeros(30), *[one] * 4, np.zeros(40)])

    def cut(typical: float | None) -> list:
        detector = Hysteresis(
            FPS, SegmenterConfig(), 0.15, adaptive=False, phase=lambda *_: 0.7,
            tempo=lambda: typical,
        )  # fmt: skip
        return [s for s in (detector.push(i, v) for i, v in enumerate(level)) if s is not None]

    assert len(cut(None)) == 3  # tempo not known yet: the first two reps held into one
    spans = cut(42.0)
    assert len(spans) == 4
    for k, span in enumerate(spans):  # each within a frame or two of its own rep
        assert 30 + 36 * k - 16 <= span.start and span.end <= 30 + 36 * (k + 1) + 2


def _truth_reps(exercise: str, seed: int, reps: int = 2, **spec) -> list[np.ndarray]:
    session = SimulatedSession(SessionSpec(exercise=exercise, reps=reps, seed=seed, **spec))
    values = compute_features(session.truth).values
    return [values[a : b + 1] for a, b in session.motion.reps]


def test_motion_axis_is_zero_at_rest_and_one_at_the_peak():
    templates = _truth_reps("lateral_raise", 1) + _truth_reps("lateral_raise", 2)
    axes = motion_axes({"lateral_raise": templates})
    assert [(a.exercise, a.mirrored) for a in axes] == [
        ("lateral_raise", False),
        ("lateral_raise", True),
    ]
    rep = templates[0][:, DIRECTION_COLUMNS]
    level = (rep - axes[0].rest) @ axes[0].gain
    assert abs(level[0]) < 0.15 and abs(level[-1]) < 0.15
    assert 0.8 < level.max() < 1.25


def test_a_one_sided_movements_mirrored_axis_differs():
    axes = motion_axes({"hurdle_step": _truth_reps("hurdle_step", 1)})
    as_recorded, mirrored = (a.gain / np.linalg.norm(a.gain) for a in axes)
    assert as_recorded @ mirrored < 0.9


def test_templates_of_either_limb_give_the_axis_of_one_side():
    """Half the references stepped with the left leg: without turning them the median peak
    lies between the sides and neither side's reps reach it."""
    right = _truth_reps("hurdle_step", 1) + _truth_reps("hurdle_step", 2)
    left = _truth_reps("hurdle_step", 3, side="left") + _truth_reps("hurdle_step", 4, side="left")
    right_only = motion_axes({"hurdle_step": right + _truth_reps("hurdle_step", 5)})[0]
    either, either_mirrored = motion_axes({"hurdle_step": right + left})
    norms = np.linalg.norm(either.gain) * np.linalg.norm(right_only.gain)
    assert either.gain @ right_only.gain / norms > 0.97
    for rep in left:  # each left rep rises to the mirrored axis's peak
        level = (rep[:, DIRECTION_COLUMNS] - either_mirrored.rest) @ either_mirrored.gain
        assert level.max() > 0.7
    assert min(curve.max() for curve in either.curves) > 0.7


def test_a_symmetric_movements_templates_are_left_as_recorded():
    squats = _truth_reps("deep_squat", 1) + _truth_reps("deep_squat", 2)
    assert all(a is b for a, b in zip(one_side(squats), squats, strict=True))


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    lib = TemplateLibrary(tmp_path_factory.mktemp("lib"), create=True)
    for exercise in ("lateral_raise", "deep_squat", "hurdle_step", "shoulder_press"):
        for seed in (1, 2, 3):
            session = SimulatedSession(SessionSpec(exercise=exercise, reps=2, seed=seed))
            seq = SkeletonSequence(FPS, "kinefit15", session.truth)
            for a, b in session.motion.reps:
                lib.add(seq.slice(a, b + 1), exercise, group=f"person-{seed}")
    return lib


def _live_sdk(coach: Coach, spec: SessionSpec) -> tuple[LiveCoach, SimulatedSession]:
    """A new person's session through the simulated Kinect SDK skeleton (jitter, glitches)."""
    session = SimulatedSession(spec)
    positions, confidence = KINECT_V2_25.to_kinefit15(
        session.skeleton.astype(float), (session.skeleton_state > 0) * 1.0
    )
    live = LiveCoach(coach)
    for p, c in zip(positions, confidence, strict=True):
        live.push(p, c)
    return live, session


@pytest.mark.parametrize("exercise", ["lateral_raise", "deep_squat", "hurdle_step"])
def test_a_sensor_stream_with_walk_in_and_rests_gives_each_rep_once(library, exercise):
    spec = SessionSpec(exercise=exercise, reps=5, seed=8, walk_in=True, rest=1.5)
    live, session = _live_sdk(Coach(library), spec)
    assert live.count == 5
    assert [r.exercise for r in live.results] == [exercise] * 5
    for result, (start, end) in zip(live.results, session.motion.reps, strict=True):
        assert result.start_frame <= (start + end) // 2 <= result.end_frame


@pytest.mark.parametrize(
    ("exercise", "seed"), [("lateral_raise", 2), ("lateral_raise", 4), ("shoulder_press", 4)]
)
def test_a_walk_in_is_no_rep_and_the_idle_after_it_is_not_the_first_reps(library, exercise, seed):
    """Walking in sideways swings the legs like a hurdle step, and a walk once counted set
    the focus on that exercise (the set's first reps then lost): a span over which the
    whole body moved across the floor is no rep (:mod:`pipeline.coach.travel`). The person
    then stands for 3 s at a level a little above the walk's last dip; that idle once opened
    the first rep (frame ~70 for a rep at ~170), which doubled the set's tempo so the second
    rep was taken for a part of one. Now a valley 2 s old gives way to the lowest level
    since, and the first rep starts within a third of a second of the truth's start."""
    spec = SessionSpec(exercise=exercise, reps=3, seed=seed, walk_in=True)
    live, session = _live_sdk(Coach(library), spec)
    assert [r.exercise for r in live.results] == [exercise] * 3
    assert abs(live.results[0].start_frame - session.motion.reps[0][0]) <= 10
    for result, (start, end) in zip(live.results, session.motion.reps, strict=True):
        assert result.start_frame <= (start + end) // 2 <= result.end_frame


@pytest.mark.parametrize("seed", [2, 3])
def test_a_rep_begun_from_a_set_up_starts_where_the_set_up_ended(library, seed):
    """A shoulder press set begins with the arms hanging; they swing up to the shoulders as
    the first press begins, a movement the press's axis hardly sees. The first rep starts
    where they arrived, not half-way through the swing (before: 15-20 frames early), and
    within a third of a second after the truth's start (where the press's rise begins,
    slowly: the skeleton is still at rest a few frames in)."""
    spec = SessionSpec(exercise="shoulder_press", reps=3, seed=seed)
    live, session = _live_sdk(Coach(library), spec)
    first_start = session.motion.reps[0][0]
    assert live.count == 3
    assert first_start - 5 <= live.results[0].start_frame <= first_start + 10


def test_a_left_limb_session_is_counted_by_the_mirrored_detector(library):
    spec = SessionSpec(exercise="hurdle_step", reps=4, seed=9, side="left")
    live, _ = _live_sdk(Coach(library), spec)
    assert live.count == 4
    assert {r.side for r in live.results} == {"mirrored"}


def test_the_focus_follows_a_change_of_exercise(library):
    coach = Coach(library)
    first = _truth_reps("deep_squat", 11, reps=4)
    second = _truth_reps("lateral_raise", 12, reps=4)
    live = LiveCoach(coach)
    for rep in [*first, *second]:
        for row in rep:
            live.push_features(row)
    names = [r.exercise for r in live.results]
    assert names[:4] == ["deep_squat"] * 4
    assert names[-3:] == ["lateral_raise"] * 3  # the first raise may go to finding the focus


def test_recognition_is_asked_only_until_a_focus_is_set(library):
    coach = Coach(library)
    values = np.concatenate(_truth_reps("deep_squat", 13, reps=5))
    calls = []

    def recognise(start: int, end: int, strict: bool) -> Recognition:
        calls.append((start, end))
        return coach.recognise(values[start : end + 1], strict=strict)

    segmenter = TemplateSegmenter(coach.motion_axes(), recognise, FPS)
    spans = [s for s in (segmenter.push(row) for row in values) if s is not None]
    assert len(spans) == 5 and {s.exercise for s in spans} == {"deep_squat"}
    assert len(calls) <= 2


def _spans_dropping_the_focus_after_the_first(
    segmenter: TemplateSegmenter, values: np.ndarray, look: Callable[[], None] = lambda: None
) -> list[RepSpan]:
    """Every span of ``values``; after the first, two reps recognised as another exercise
    drop the focus (``look`` is called just before and just after)."""
    spans = []
    for row in values:
        span = segmenter.push(row)
        if span is not None:
            spans.append(span)
            if len(spans) == 1:
                look()
                segmenter.feedback("lateral_raise")
                segmenter.feedback("lateral_raise")
                assert segmenter.focus is None
                look()
    return spans


def test_the_sets_tempo_survives_the_focus_being_dropped_and_found_again(library):
    """Two reps of an incorrect set recognised as another exercise drop the focus; the set
    is still the set, and its tempo (what tells a part of a rep from a rep) stays known.
    Before, it restarted from the next rep alone."""
    coach = Coach(library)
    values = np.concatenate(_truth_reps("deep_squat", 13, reps=5))
    segmenter = TemplateSegmenter(
        coach.motion_axes(),
        lambda a, b, strict: coach.recognise(values[a : b + 1], strict=strict),
        FPS,
    )
    spans = _spans_dropping_the_focus_after_the_first(segmenter, values)
    assert len(spans) == 5 and segmenter.focus is not None
    lengths = [s.end - s.start + 1 for s in spans]
    assert segmenter.detectors[segmenter.focus].tempo() == pytest.approx(np.median(lengths))


def test_a_focus_set_by_a_rep_only_nearest_its_exercise_is_provisional_until_dropped(library):
    """Recognition that only ever names the nearest exercise (never within its threshold,
    as for an incorrect set): the focus is provisional; dropped by feedback, it is gone,
    provisional with it, and the set is still counted."""
    coach = Coach(library)
    values = np.concatenate(_truth_reps("deep_squat", 13, reps=4))

    def recognise(start: int, end: int, strict: bool) -> Recognition:
        if strict:
            return Recognition(None)
        return coach.recognise(values[start : end + 1], strict=False)

    segmenter = TemplateSegmenter(coach.motion_axes(), recognise, FPS)
    provisional = []
    spans = _spans_dropping_the_focus_after_the_first(
        segmenter, values, lambda: provisional.append(segmenter.provisional)
    )
    assert provisional == [True, False]  # before and after the drop
    assert len(spans) == 4 and {s.exercise for s in spans} == {"deep_squat"}


@pytest.mark.parametrize("first_share", [1.0, 0.3])
def test_a_provisional_reps_far_larger_successor_takes_it_back_as_a_fidget(library, first_share):
    """The first span is named only as the nearest exercise (the focus provisional); the
    next, strictly. Done as far as the next (an incorrect set's first rep), it stays a
    rep; moved a third as far (``first_share``: a fused leg settling side on before the
    set), the next rep takes it back."""
    coach = Coach(library)
    reps = _truth_reps("deep_squat", 13, reps=4)
    first = reps[0].copy()
    start = first[0, DIRECTION_COLUMNS]
    first[:, DIRECTION_COLUMNS] = start + first_share * (first[:, DIRECTION_COLUMNS] - start)
    values = np.concatenate([first, *reps[1:]])

    def recognise(a: int, b: int, strict: bool) -> Recognition:
        if strict and b < len(first):
            return Recognition(None)
        return coach.recognise(values[a : b + 1], strict=False)

    segmenter = TemplateSegmenter(coach.motion_axes(), recognise, FPS)
    spans = []
    for row in values:
        span = segmenter.push(row)
        if span is not None:
            spans.append(span)
            segmenter.feedback("deep_squat", 0.5)
            if len(spans) == 1:
                assert segmenter.provisional
    assert len(spans) == 4 and not segmenter.provisional
    assert spans[1].replaces == (spans[0] if first_share < 1 else None)
    assert all(s.replaces is None for s in spans[2:])


def test_a_one_sided_rep_recognised_on_the_other_side_sets_the_focus_on_that_side(library):
    """Both sides' axes of a lunge or hurdle step see part of it; the templates tell the side
    the focus is found on (here recognition is told to name the recorded side of a set done
    with the left leg)."""
    coach = Coach(library)
    values = np.concatenate(_truth_reps("hurdle_step", 15, reps=3, side="left"))
    segmenter = TemplateSegmenter(
        coach.motion_axes(), lambda a, b, strict: Recognition("hurdle_step"), FPS
    )
    first = next(s for s in (segmenter.push(row) for row in values) if s is not None)
    assert first.exercise == "hurdle_step"  # before: never confirmed, no rep
    focus = segmenter.axes[segmenter.focus]
    assert (focus.exercise, focus.mirrored) == ("hurdle_step", False)


def test_missing_joints_and_nan_frames_do_not_break_it(library):
    values = np.concatenate(_truth_reps("lateral_raise", 14, reps=3))
    values[::7] = np.nan  # dropped frames
    values[:, :6] = np.nan  # a channel group never seen
    live = LiveCoach(Coach(library))
    for row in values:
        live.push_features(row)
    assert live.count == 3


def test_no_axes_is_refused():
    with pytest.raises(ValueError, match="at least one motion axis"):
        TemplateSegmenter([], lambda a, b, strict: Recognition(None))


def test_a_set_alternating_sides_counts_every_rep(library):
    """Right, left, right...: before, the other side's reps waited for the focus to move
    (three of them) and only the focus side's counted."""
    right = _truth_reps("hurdle_step", 16, reps=3)
    left = _truth_reps("hurdle_step", 17, reps=3, side="left")
    live = LiveCoach(Coach(library))
    for rep in [r for pair in zip(right, left, strict=True) for r in pair]:
        for row in rep:
            live.push_features(row)
    live.flush()
    assert [r.side for r in live.results] == ["as_template", "mirrored"] * 3


def _live(coach: Coach, values: np.ndarray) -> LiveCoach:
    """``values`` streamed frame by frame, ended as ``kinefit score`` ends a file."""
    live = LiveCoach(coach)
    for row in values:
        live.push_features(row)
    live.flush()
    return live


def _tilts(degrees: list[float], frames: int, rest: int = 30, seed: int = 0) -> np.ndarray:
    """Features of a standing person tilting the trunk sideways (about the axis from the
    camera through the spine base) by each of ``degrees`` in turn, ``frames`` per tilt and
    straight on into the next, with ``rest`` frames upright before and after."""
    standing = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=seed)).truth[0]
    legs = ("spine_base", "left_hip", "left_knee", "left_foot", "right_hip", "right_knee")
    upper = [i for i, name in enumerate(JOINTS) if name not in (*legs, "right_foot")]
    bump = np.sin(np.linspace(0, np.pi, frames)) ** 2
    tilts = [d * bump for d in degrees]
    angles = np.radians(np.concatenate([np.zeros(rest), *tilts, np.zeros(rest)]))
    poses = np.repeat(standing[None], len(angles), axis=0)
    base = standing[JOINTS.index("spine_base")]
    for t, a in enumerate(angles):
        turn = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
        poses[t, upper] = (standing[upper] - base) @ turn.T + base
    poses += np.random.default_rng(seed).normal(0, 0.005, poses.shape)  # sensor jitter, 5 mm
    return compute_features(poses).values


def test_a_tilt_done_to_each_side_in_turn_counts_every_tilt_and_no_frame_twice():
    """A trunk tilt's mirrored axis points against its own (the left tilt lowers the
    right tilt's level as far as the right tilt raises it). The other side's peak was the
    valley a rep rose from, so each rep began in the tilt before: KIMORE's nine
    alternating trunk tilts, enrolled as nine references, were scored as five spans."""
    shapes = [(25, 50), (30, 60), (35, 70)]  # three people: degrees, frames
    references = [_tilts([d], n, rest=10, seed=i) for i, (d, n) in enumerate(shapes)]
    items = [
        (Template(f"t{i}", "tilt", True, None, len(v), FPS, "", f"person-{i}"), v)
        for i, v in enumerate(references)
    ]
    coach = Coach.from_features(items)
    live = _live(coach, _tilts([-28, 28, -28, 28, -28, 28], 60, seed=5))
    truth = [(30 + 60 * i, 30 + 60 * i + 59) for i in range(6)]
    spans = [(r.start_frame, r.end_frame) for r in live.results]
    assert len(spans) == 6
    assert [r.side for r in live.results] == ["mirrored", "as_template"] * 3
    assert all(b[0] >= a[1] for a, b in pairwise(spans))  # no frame in two reps
    for (start, end), (true_start, true_end) in zip(spans, truth, strict=True):
        assert abs(start - true_start) <= 15 and abs(end - true_end) <= 15
