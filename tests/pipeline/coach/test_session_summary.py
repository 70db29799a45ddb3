"""A session's summary: reps, good form and mean score per exercise, and the advice said to
enough of its faulty reps to be a habit, with the amounts left out."""

from pipeline.coach.cues import (
    GOOD_REP,
    LEAN_FORWARD_LESS,
    LEAN_SIDEWAYS_LESS,
    NOT_QUITE,
    OUT_OF_VIEW_CUE,
    UPRIGHT,
)
from pipeline.coach.session_summary import advice_of, summarise_session


def rep(exercise: str, score: float, standard: bool, *cues: str) -> dict:
    return {"exercise": exercise, "score": score, "standard": standard, "cues": list(cues)}


def test_advice_keeps_the_words_and_drops_the_amounts():
    assert advice_of("left knee: bend about 15° more") == "left knee: bend more"
    assert advice_of("right forearm: about 15° further back and 10° lower") == (
        "right forearm: further back and lower"
    )
    assert advice_of("left arm: raise it about 10° higher") == "left arm: raise it higher"
    assert advice_of("keep the trunk upright") == "keep the trunk upright"


def test_the_fix_a_person_keeps_needing_is_counted_once_per_rep_whatever_its_amount():
    reps = [
        rep("deep_squat", 40, False, "left knee: bend about 15° more", "keep the trunk upright"),
        rep("deep_squat", 45, False, "left knee: bend about 10° more"),
        rep("deep_squat", 80, True, "left knee: bend about 5° more"),  # standard: no habit
        rep("deep_squat", 30, False, "left knee: bend about 20° more", NOT_QUITE),
        *[rep("deep_squat", 85, True, GOOD_REP) for _ in range(6)],
        rep("lateral_raise", 70, True, GOOD_REP),
        rep("unknown", 0, False, "not like any enrolled exercise"),
    ]
    exercises, unknown = summarise_session(reps)
    assert unknown == 1
    assert [e.exercise for e in exercises] == ["deep_squat", "lateral_raise"]  # most reps first
    squat = exercises[0]
    assert (squat.reps, squat.standard) == (10, 7)
    assert squat.mean_score == (40 + 45 + 80 + 30 + 6 * 85) / 10
    # the trunk was said once in ten reps: a one-off, under a fifth of them
    assert squat.work_on == (("left knee: bend more", 3),)
    assert exercises[1].work_on == ()


def test_a_short_set_counts_every_fix_and_two_parts_of_one_rep_count_apart():
    reps = [rep("hurdle_step", 30, False, "right thigh: about 10° higher", "feet: closer together")]
    (step,), unknown = summarise_session(reps)
    assert unknown == 0
    assert step.work_on == (("right thigh: higher", 1), ("feet: closer together", 1))


def test_an_empty_session_has_nothing_to_say():
    assert summarise_session([]) == ([], 0)


def test_a_trunk_only_too_low_counts_with_the_lean_the_session_shows_plainly():
    forward = [rep("deep_squat", 30, False, LEAN_FORWARD_LESS) for _ in range(3)]
    low = [rep("deep_squat", 35, False, UPRIGHT, "left knee: bend about 10° more")] * 8
    (squat,), _ = summarise_session([*forward, *low])
    assert squat.work_on == ((LEAN_FORWARD_LESS, 11), ("left knee: bend more", 8))
    one_off = [
        rep("deep_squat", 30, False, LEAN_SIDEWAYS_LESS),
        *low,
        *[rep("deep_squat", 80, True, GOOD_REP)] * 6,
    ]
    (squat,), _ = summarise_session(one_off)  # a sideways lean once in 15 reps: no habit
    assert squat.work_on == ((UPRIGHT, 8), ("left knee: bend more", 8))


def test_a_rep_not_judged_is_a_rep_done_but_no_verdict_score_or_advice():
    """A live rep that needed correction only where the camera saw nothing (``judged``
    false, RepResult.judged_without) is counted, and left out of the rest."""
    blind = {
        **rep("deep_squat", 3, False, OUT_OF_VIEW_CUE, "left knee: bend more"),
        "judged": False,
    }
    reps = [
        rep("deep_squat", 80, True, GOOD_REP),
        rep("deep_squat", 40, False, "feet: wider"),
        blind,
    ]
    (squat,), _ = summarise_session(reps)
    assert (squat.reps, squat.standard, squat.not_judged) == (3, 1, 1)
    assert squat.mean_score == (80 + 40) / 2
    assert squat.work_on == (("feet: wider", 1),)
    (only,), _ = summarise_session([blind])
    assert (only.reps, only.mean_score, only.work_on) == (1, None, ())
    # advice said once in 20 reps is no habit, however few of them were judged ("work on:
    # feet: further apart (1 of 20)" beside 17 reps not judged)
    out_of_view = [rep("shoulder_press", 50, True, GOOD_REP)] * 2 + [
        rep("shoulder_press", 30, False, "feet: further apart")
    ]
    out_of_view += [{**rep("shoulder_press", 1, False, OUT_OF_VIEW_CUE), "judged": False}] * 17
    (press,), _ = summarise_session(out_of_view)
    assert (press.reps, press.not_judged, press.work_on) == (20, 17, ())
