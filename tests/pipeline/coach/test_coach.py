"""The coach end to end on simulator reps: recognition, mirrored sides, standard, cues."""

from dataclasses import replace

import numpy as np
import pytest

from pipeline.coach.coach import UNKNOWN, Coach
from pipeline.coach.cues import GOOD_REP, NOT_QUITE, OUT_OF_VIEW_CUE
from pipeline.coach.features import CHANNELS, compute_features
from pipeline.coach.reps import judge_set, score_file, split_reps
from pipeline.coach.segmentation import segment
from pipeline.coach.templates import Template, TemplateLibrary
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


def test_a_live_rep_says_nothing_about_joints_the_camera_did_not_see(library):
    coach = Coach(library)
    bad = _reps(
        SessionSpec(
            exercise="standing_shoulder_abduction", reps=1, seed=9, side="left",
            form_error="half_range",
        )
    )[0]  # fmt: skip
    result = coach.score_sequence(bad)
    assert not result.standard and len(result.cue_joints) == len(result.cues)
    left_arm = frozenset({"left_shoulder", "left_elbow", "left_hand"})
    assert any(joints & left_arm for joints in result.cue_joints), result.cues
    assert result.judged_without(frozenset({"right_hand", "right_foot"})) is result
    unseen = result.judged_without(left_arm)
    assert (unseen.score, unseen.standard) == (result.score, result.standard)
    assert unseen.cues == [OUT_OF_VIEW_CUE] and not unseen.judged  # only the arm was off
    feet = frozenset({"left_foot", "right_foot"})
    also_feet = replace(
        result,
        cues=[*result.cues, "feet: wider"],
        cue_joints=(*result.cue_joints, feet),
        cue_sides=(*result.cue_sides, ()),
    )
    seen_fault = also_feet.judged_without(left_arm)
    assert seen_fault.cues == ["feet: wider"] and seen_fault.judged  # the verdict stands
    assert seen_fault.cue_joints == (feet,)
    everything = frozenset().union(*result.cue_joints)
    blind = result.judged_without(everything)  # every fault where nothing was seen
    assert blind.cues == [OUT_OF_VIEW_CUE] and not blind.judged
    assert "judged" not in blind.to_json()  # a live field: not `kinefit score --json`'s
    good = replace(result, standard=True).judged_without(everything)
    assert good.cues == [GOOD_REP] and good.judged
    vague = replace(result, cues=[NOT_QUITE], cue_joints=(), cue_sides=())  # "not quite"
    not_judged = vague.judged_without(frozenset({"left_hand"}))
    assert not_judged.cues == [OUT_OF_VIEW_CUE] and not not_judged.judged
    assert vague.judged_without(frozenset({"head"})) is vague  # no feature reads the head


def test_recognition_given_the_frame_rate_names_no_exercise_for_a_span_of_implausible_tempo(
    library,
):
    """The segmenter's spans set its focus only through recognition: a span far quicker
    than any rep of the exercise it is nearest is none of its reps."""
    coach = Coach(library)
    rep = _reps(SessionSpec(exercise="standing_shoulder_abduction", reps=1, seed=9))[0]
    values = compute_features(rep.positions, rep.confidence).values
    quickest = min(t.n_frames for t in library.templates("standing_shoulder_abduction"))
    rushed = values[:: int(np.ceil(3.5 * len(values) / quickest))]  # under a third as long
    assert coach.recognise(values, strict=False, fps=30.0)[0] == "standing_shoulder_abduction"
    assert coach.recognise(rushed, strict=False)[0] == "standing_shoulder_abduction"
    assert coach.recognise(rushed, strict=False, fps=30.0).name is None


def test_a_symmetric_exercises_side_is_both_whichever_way_it_matched(library):
    """A squat's mirror image is a squat: recognition may match either, and "mirrored"
    (done with the other limb) would mean nothing; a one-sided move's side still counts."""
    coach = Coach(library)
    squats = _reps(SessionSpec(exercise="deep_squat", reps=2, seed=9, form_error="asymmetric"))
    assert {coach.score_sequence(rep).side for rep in squats} == {"both"}
    for side, expected in (("right", "as_template"), ("left", "mirrored")):
        step = _reps(SessionSpec(exercise="hurdle_step", reps=1, seed=9, side=side))[0]
        assert coach.score_sequence(step).side == expected


def test_references_done_with_either_leg_judge_reps_as_one_sided_references_do(tmp_path):
    """A one-sided move enrolled by people who used different legs: the form model's
    references are turned to one side, so they judge like references all done with the
    right leg (mixed, their spread was the two sides', and a low step scored 47 of 100,
    against 0.4); a rep and its mirror image are judged the same."""
    scores = {}
    for sides in (("right", "left", "right", "left"), ("right",) * 4):
        lib = TemplateLibrary(tmp_path / "-".join(sides), create=True)
        for seed, side in enumerate(sides, start=1):
            for rep in _reps(SessionSpec(exercise="hurdle_step", reps=2, seed=seed, side=side)):
                lib.add(rep, "hurdle_step", group=f"person-{seed}")
        coach = Coach(lib)
        for side in ("right", "left"):
            for error in (None, "low_step"):
                spec = SessionSpec(
                    exercise="hurdle_step", reps=1, seed=9, side=side, form_error=error
                )
                result = coach.score_sequence(_reps(spec)[0])
                assert result.exercise == "hurdle_step"
                assert result.standard == (error is None)
                scores[sides, side, error] = result.score
    for key, score in scores.items():
        assert score == pytest.approx(scores[("right",) * 4, *key[1:]], abs=1.0)
    assert max(s for (_, _, error), s in scores.items() if error) < 10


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


def test_a_span_far_longer_than_any_rep_of_the_exercise_is_not_one(library):
    """One person's reps take up to 3× the templates' time (issue #5); a movement held
    four times as long as the slowest template (a KIMORE trunk rotation with the arms out,
    33 s, came out as one "arm lift") is no rep of it; 2.5× slower still is. A span the
    caller says is one rep (``--whole``) is judged whatever it lasts."""
    coach = Coach(library)
    rep = _reps(SessionSpec(exercise="deep_squat", reps=1, seed=9))[0]
    slowest = max(t.n_frames / t.fps for t in library.templates("deep_squat"))
    for stretch, recognised in ((2.5, True), (4.0 * slowest / (rep.n_frames / 30.0), False)):
        frames = np.linspace(0, rep.n_frames - 1, int(rep.n_frames * stretch))
        slow = np.stack(
            [
                np.interp(frames, np.arange(rep.n_frames), rep.positions[:, j, k])
                for j in range(15)
                for k in range(3)
            ],
            axis=-1,
        ).reshape(len(frames), 15, 3)
        span = compute_features(slow, np.ones((len(slow), 15)))
        result = coach.score_features(span, 0, len(slow) - 1, 30.0)  # as the segmenter cut it
        assert (result.exercise == "deep_squat") == recognised, (stretch, result)
        if not recognised:
            assert result.exercise == UNKNOWN and "long" in result.cues[0]
            whole = coach.score_sequence(SkeletonSequence(30.0, "kinefit15", slow))
            assert whole.exercise == "deep_squat"  # `--whole`: the caller says it is one rep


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
    enrolled = split_reps(seq)  # cut again with its own reps as templates: the same reps
    assert len(enrolled) == 5
    for (first, last), (start, end) in zip(enrolled, session.motion.reps, strict=True):
        assert first <= (start + end) // 2 <= last
    single = seq.slice(*session.motion.reps[0] + np.array([0, 1]))
    assert split_reps(single) == [(0, single.n_frames - 1)]


def test_score_file_whole_and_segmented(library):
    session = SimulatedSession(SessionSpec(exercise="hurdle_step", reps=3, seed=6))
    seq = SkeletonSequence(30.0, "kinefit15", session.truth)
    coach = Coach(library)
    (whole,) = score_file(coach, seq, whole=True)
    results = score_file(coach, seq)
    assert len(results) == 3 and all(r.exercise == "hurdle_step" for r in results)
    for result in (whole, *results, judge_set(results, seq.n_frames)):  # each cue's joints
        assert len(result.cue_joints) == len(result.cues)


def test_a_library_change_refits_only_the_exercises_it_touched(library, tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for ex in ("deep_squat", "hurdle_step"):
        for t in library.templates(ex)[:4]:
            lib.add(library.sequence(t), ex, group=t.group)
    coach = Coach(lib)
    before = coach.models()
    extra = library.templates("hurdle_step")[4]
    added = lib.add(library.sequence(extra), "hurdle_step", group=extra.group)
    after = coach.models()
    assert after["deep_squat"] is before["deep_squat"]  # untouched: not refitted
    assert after["hurdle_step"] is not before["hurdle_step"]
    assert len(after["hurdle_step"].templates) == 5
    for t in lib.templates("hurdle_step"):
        lib.remove(t.id)
    assert list(coach.models()) == ["deep_squat"]
    assert coach.models()["deep_squat"].separation == float("inf")  # no other exercise left
    assert added.id not in coach._features


def test_a_background_coach_serves_the_old_models_while_it_refits(library, tmp_path, monkeypatch):
    """The live worker's coach (``background=True``): a refit for 132 templates stalled the
    frames ~4 s. With no models yet it fits at once (there is nothing to judge reps by
    meanwhile); after a change, the models are those from before it while the refit runs,
    the new ones come in whole at the first call after, and a refit's error is raised on
    the caller's thread, where it would have been raised without the thread."""
    import threading

    lib = TemplateLibrary(tmp_path / "lib", create=True)
    coach = Coach(lib, background=True)
    assert coach.fits_now and coach.models() == {} and not coach.fits_now
    for t in library.templates("deep_squat")[:4]:
        lib.add(library.sequence(t), "deep_squat", group=t.group)
    assert coach.fits_now  # none to serve: the first templates are fitted at once
    assert list(coach.models()) == ["deep_squat"] and not coach.refitting
    release, refit = threading.Event(), coach._refit

    def held():
        assert release.wait(30)
        return refit()

    monkeypatch.setattr(coach, "_refit", held)
    squats, axes = coach.models(), coach.motion_axes()
    extra = library.templates("hurdle_step")[:4]
    for t in extra:
        lib.add(library.sequence(t), "hurdle_step", group=t.group)
    assert not coach.fits_now
    assert coach.models() is squats and coach.refitting  # the change refits on the thread
    assert coach.motion_axes() is axes
    release.set()
    _until(lambda: coach.models() is not squats)
    assert sorted(coach.models()) == ["deep_squat", "hurdle_step"] and not coach.stale
    assert coach.models()["deep_squat"] is squats["deep_squat"]  # still only what changed
    assert coach.motion_axes() is not axes and len(coach.motion_axes()) > len(axes)

    def broken():
        raise OSError("template file unreadable")

    monkeypatch.setattr(coach, "_refit", broken)
    lib.remove(lib.templates("hurdle_step")[0].id)
    with pytest.raises(OSError, match="unreadable"):
        _until(lambda: not coach.models())
    assert "hurdle_step" in coach.models() and coach.refitting  # kept, and tried again


def _until(condition, seconds: float = 60.0) -> None:
    """Wait for a thread's work, failing after ``seconds`` instead of hanging the suite."""
    import time

    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "the refit never came in"
        time.sleep(0.01)


def _wave(channel: int, amplitude: float, rng, frames: int = 40) -> np.ndarray:
    values = np.full((frames, len(CHANNELS)), 0.5) + rng.normal(0, 0.003, (frames, len(CHANNELS)))
    values[:, channel] += amplitude * np.sin(np.linspace(0, np.pi, frames))
    return values


def _synthetic(exercises: dict[str, int], rng) -> Coach:
    items = []
    for name, channel in exercises.items():
        for person in range(3):
            for rep in range(3):
                values = _wave(channel, 0.8 + 0.02 * person, rng)
                items.append(
                    (
                        Template(
                            f"{name}-{person}-{rep}", name, True, None, 40, 30.0, "", f"p{person}"
                        ),
                        values,
                    )
                )
    return Coach.from_features(items)


def test_a_rep_beyond_the_spread_but_clearly_one_exercise_is_that_exercise():
    rng = np.random.default_rng(3)
    coach = _synthetic(
        {
            "knee_bend": CHANNELS.index("left_knee_angle"),
            "raise": CHANNELS.index("left_shoulder_angle"),
        },
        rng,
    )
    overdone = _wave(CHANNELS.index("left_knee_angle"), 2.0, rng)  # far beyond the references
    assert coach.recognise(overdone)[0] == "knee_bend"
    assert coach.score_features_array(overdone).exercise == "knee_bend"
    elsewhere = _wave(CHANNELS.index("right_hip_angle"), 0.8, rng)  # as far from both
    assert coach.recognise(elsewhere)[0] is None
