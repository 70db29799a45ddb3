"""What a training session comes to, per exercise: its reps, how many were standard, the
mean score, and what to work on.

INPUT: a session's reps as ``kinefit score --json`` gives them (mappings with ``exercise``,
``score``, ``standard``, ``cues``; a live rep's ``judged`` false when it failed only where
the camera saw nothing). OUTPUT: one :class:`ExerciseSummary` per recognised exercise,
most reps first, and the number of reps recognised as no exercise. A rep not judged counts
as a rep done, but not in the standard reps, the mean score or the advice.

"What to work on" is the advice said most often to the reps that needed correction, with
its amounts left out: one rep is told "left knee: bend about 15° more" and the next "about
10° more", and both are the one fix "left knee: bend more" that the person keeps needing.
Advice said to fewer than a fifth of the exercise's reps is left out as a one-off; so is
what a standard rep was told (a small correction, not a habit), and the cues that are no
advice about the body (:data:`NOT_ADVICE`). Advice said to as many reps comes in the order
it was first said (the rep's own order puts its largest deviation first).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from pipeline.coach.coach import UNKNOWN
from pipeline.coach.cues import (
    GOOD_REP,
    LEAN_BACK_LESS,
    LEAN_FORWARD_LESS,
    LEAN_SIDEWAYS_LESS,
    NOT_QUITE,
    OUT_OF_VIEW_CUE,
    UPRIGHT,
)

AMOUNT = re.compile(r"(?:about )?\d+° ")
NOT_ADVICE = frozenset({GOOD_REP, NOT_QUITE, OUT_OF_VIEW_CUE})
HABIT_SHARE = 0.2  # advice said to at least this share of an exercise's reps is a habit
MAX_ADVICE = 3


@dataclass(frozen=True)
class ExerciseSummary:
    exercise: str
    reps: int
    standard: int
    mean_score: float | None  # over the judged reps; None if none was
    work_on: tuple[tuple[str, int], ...]  # (advice without amounts, reps it was said to)
    not_judged: int = 0  # reps that failed only where the camera saw nothing


def advice_of(cue: str) -> str:
    """The cue without its amounts: "left forearm: about 15° further back and 10° lower"
    → "left forearm: further back and lower"."""
    return AMOUNT.sub("", cue)


def summarise_session(reps: Iterable[Mapping]) -> tuple[list[ExerciseSummary], int]:
    """The session's summary per recognised exercise, most reps first (ties: by name), and
    how many reps were recognised as no exercise."""
    by_exercise: dict[str, list[Mapping]] = {}
    unknown = 0
    for rep in reps:
        if rep["exercise"] == UNKNOWN:
            unknown += 1
        else:
            by_exercise.setdefault(rep["exercise"], []).append(rep)
    summaries = [_summary(name, mine) for name, mine in by_exercise.items()]
    summaries.sort(key=lambda s: (-s.reps, s.exercise))
    return summaries, unknown


def _summary(exercise: str, reps: list[Mapping]) -> ExerciseSummary:
    judged = [rep for rep in reps if rep.get("judged", True)]
    said = Counter(
        advice
        for rep in judged
        if not rep["standard"]
        for advice in dict.fromkeys(advice_of(c) for c in rep["cues"] if c not in NOT_ADVICE)
    )
    habit = max(1.0, HABIT_SHARE * len(reps))  # of every rep done, as the page says "1 of 20"
    _fold_upright(said, habit)
    return ExerciseSummary(
        exercise=exercise,
        reps=len(reps),
        standard=sum(bool(rep["standard"]) for rep in judged),
        mean_score=sum(float(r["score"]) for r in judged) / len(judged) if judged else None,
        work_on=tuple((a, n) for a, n in said.most_common(MAX_ADVICE) if n >= habit),
        not_judged=len(reps) - len(judged),
    )


def _fold_upright(said: Counter, habit: float) -> None:
    """A trunk whose top was only too low ("keep the trunk upright") is the lean the session
    shows more plainly elsewhere: counted with the most frequent of the forward, the
    sideways and the backward lean when that one is a habit itself, so one fault is one
    habit ("keep the chest up, lean forward less (11 of 11)", not that and "keep the trunk
    upright (8 of 11)")."""
    leans = (LEAN_FORWARD_LESS, LEAN_SIDEWAYS_LESS, LEAN_BACK_LESS)
    lean = max(leans, key=lambda advice: said[advice])
    if said[UPRIGHT] and said[lean] >= habit:
        said[lean] += said.pop(UPRIGHT)
