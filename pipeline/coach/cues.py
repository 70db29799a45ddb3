"""Turn per-channel deviations into advice a person understands at a glance.

INPUT: the signed mean difference rep − template per feature channel (C,) along the DTW
path, how far correct people usually differ from each other in each channel (C,), whether
the rep was matched mirrored, and the error example it was nearest to (if any). OUTPUT: up
to ``MAX_CUES`` cues (:class:`Cue`), short sentences such as "left knee: bend about 15° more" or
"keep the trunk upright" with the joints each speaks of; two directions of one body
part make one cue ("right forearm: about 15° higher and 10° further forward"), and so do both
sides told the same ("knees: keep them out, in line with the feet").

Which channels: those whose deviation is both larger than ``MIN_DEVIATION`` and more than
``USUAL_FACTOR`` times the usual difference between correct people there (arm height in a
squat differs from person to person; a trunk lean does not), the largest first; for a rep
judged standard ``STANDARD_FACTOR`` times and at least ``STANDARD_MIN_DEVIATION``, so a good
rep is not picked at (at ``MIN_DEVIATION`` the simulator's good reps, default library, eight
exercises, got "right upper arm: about 5° lower" and the like on 17 of 81; now 2; UI-PRMD,
leave-one-subject-out: 131 of 362 correct reps judged standard got one, now 80, and the
incorrect reps judged standard whose tip names the error's joint stay 7). Beside the
first cue only a plain fault, at least ``STANDARD_MIN_DEVIATION`` (UI-PRMD: 497 of 551 reps
that needed correction got a second cue, often "about 5°", now 367). By size, not by
the exercise's channel weights: the weights say how much a channel moves in the exercise,
and the trunk hardly moves in a squat — which is why a lean there matters. Measured on
simulated form errors (``kinefit eval sim``'s errors, severity 1, every recognised rep):
the first cue names the error's joint for 0.55 of the reps on the Kinefit-fused skeleton
(size × weight: 0.38), and 0.34 of correct reps get a correction instead of 0.52; on
UI-PRMD (README, "Cues") 0.35 instead of 0.23, and 0.51 of correct reps instead of 0.63.

Size is the angle the cue would say (:func:`_sizes`), and the trunk is the root: the
shoulder and hip angles are measured against it, so a trunk leaning too far shows in them
too (the hips bend more, level-held arms rise against it) and they count only with what
is their own beyond the trunk's turn; the trunk's drop of its top is the same fault as its
lean, so it is said once, by the way it leans. On the form errors of ``kinefit eval sim``'s
2.5 m sessions (3 test people, every error) the first cue naming a joint names the error's
joint for 0.66 → 0.80 of the reps on the true skeleton and 0.58 → 0.67 on the Kinefit one
(a shallow squat: 0.14 → 1.0; a deadlift's half range 0 → 0.44; an arched press 0 →
0.22); a lateral raise's half range loses one rep in nine (0.78 → 0.67).

The trunk is also judged by how far it went (:func:`_trunk_excursion`): the mean along the
path halves a lean that comes and goes with the rep and cancels a swing back and forth, so a
trunk that went further than the template's one way is told its lean, and one that went
further both ways "keep the trunk still" (:data:`TRUNK_STILL`).

Each channel family has its own words; the direction of the change comes from the sign of
the deviation, its size in degrees (direction components are turned into the angle they
imply). A mirrored match (done with the other limb than the template's) swaps left and
right back, so the cue names the side actually used.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

from pipeline.coach.features import AXES, CHANNEL_JOINTS, CHANNELS, MIRROR_CHANNELS, STANCE
from pipeline.coach.templates import Template

MAX_CUES = 2
_AMOUNT = re.compile(r"(\d+)°")
AS_IS = np.array([name.endswith("_angle") or name.startswith(STANCE) for name in CHANNELS])
TRUNK = [CHANNELS.index(f"trunk_{axis}") for axis in AXES]
TRUNK_RELATIVE = [
    i for i, name in enumerate(CHANNELS) if name.endswith(("shoulder_angle", "hip_angle"))
]
MIN_DEVIATION = 0.10  # radians (angles) or direction units (≈ 6°)
USUAL_FACTOR = 1.5  # a deviation must exceed this many times correct people's usual one
STANDARD_FACTOR = 3.0  # the same for a rep judged standard
STANDARD_MIN_DEVIATION = 0.20  # ... and at least this (≈ 11°): no "about 5°" on a good rep
UPRIGHT = "keep the trunk upright"  # its top too low, the lean's direction not clear
LEAN_FORWARD_LESS = "keep the chest up, lean forward less"
LEAN_SIDEWAYS_LESS = "keep the trunk upright, do not lean to the side"
TRUNK_STILL = "keep the trunk still, do not swing it"  # it moved more than the template's
LEAN_BACK_LESS = "keep the trunk upright, do not lean back"  # behind where the rep began
GOOD_REP = "good rep"
NOT_QUITE = "close to the template, but not quite: slow down"  # needs correction, no cue
OUT_OF_VIEW_CUE = "part of you was out of the camera's view: step into full view to be judged"
"""A live rep's cue that needs correction but whose cues were about joints the camera did
not see (:meth:`~pipeline.coach.coach.RepResult.judged_without`)."""


class Cue(NamedTuple):
    """One piece of advice and the joints it speaks of, on the side actually used (none:
    about the whole rep), so a live rep can drop what it says about joints the camera did
    not see; a cue said of both sides keeps each side's own (``sides``), so the seen side's
    is still told when the other was not seen."""

    text: str
    joints: frozenset[str] = frozenset()
    sides: tuple[Cue, ...] = ()


def _side_and_part(name: str) -> tuple[str, str]:
    for side in ("left", "right"):
        if name.startswith(side + "_"):
            return side, name[len(side) + 1 :]
    return "", name


def _said(side: str, mirrored: bool) -> str:
    """The side to name: a mirrored match's channels are the other limb's."""
    return {"left": "right", "right": "left"}.get(side, side) if mirrored else side


def _degrees(value: float, is_angle: bool) -> int:
    radians = abs(value) if is_angle else float(np.arcsin(min(abs(value), 1.0)))
    return int(round(np.degrees(radians) / 5.0) * 5) or 5


def _sentence(name: str, diff: float, mirrored: bool) -> str | None:
    """The cue for one channel's deviation; None for the stance's forward part (left
    ankle − right ankle: whether the left foot is too far forward or the right one not far
    enough cannot be told apart, so naming a foot would be a guess)."""
    if name.startswith(f"{STANCE}_"):
        if not name.endswith("_x"):
            return None
        return "feet: closer together" if diff > 0 else "feet: further apart"
    side, part = _side_and_part(name)  # the channel's side: its x sign says what is out
    who = f"{_said(side, mirrored)} " if side else ""
    is_angle = part.endswith("_angle")
    deg = _degrees(diff, is_angle)
    more = diff > 0  # the rep's value is larger than the template's
    if is_angle:
        joint = part.removesuffix("_angle")
        if joint == "shoulder":
            return f"{who}arm: raise it about {deg}° {'less' if more else 'higher'}"
        return f"{who}{joint}: bend about {deg}° {'more' if more else 'less'}"
    segment, axis = part.rsplit("_", 1)
    if segment == "trunk":
        if axis == "z":
            return LEAN_FORWARD_LESS if more else "lean the trunk forward more"
        if axis == "x":
            return LEAN_SIDEWAYS_LESS
        # y: how upright; higher than the template's is a trunk that does not lean enough
        return "lean the trunk further" if more else UPRIGHT
    limb = segment.replace("_", " ")
    outward = (axis == "x") and (more == (side == "left"))
    if segment == "shank" and axis != "x":
        # knee → foot: the foot stands, so people steer the shin by its top, the knee
        if axis == "z":  # the foot further ahead of the knee: the knee is too far back
            return f"{who}knee: about {deg}° {'further forward' if more else 'further back'}"
        return f"{who}shin: about {deg}° {'more upright' if more else 'more tilted'}"
    if axis == "y":
        return f"{who}{limb}: about {deg}° {'lower' if more else 'higher'}"
    if axis == "x":
        if segment.endswith(("thigh", "shank")):
            # the thigh points down to the knee, the shank from it to the foot: a shank
            # turned out is a knee fallen in
            knee_out = outward != segment.endswith("shank")
            where = "in line, not out" if knee_out else "out, in line with the foot"
            return f"{who}knee: keep it {where}"
        where = "closer to the body" if outward else "further out to the side"
        return f"{who}{limb}: about {deg}° {where}"
    return f"{who}{limb}: about {deg}° {'further back' if more else 'further forward'}"


def describe(
    mean_diff: np.ndarray,
    usual: np.ndarray,
    *,
    mirrored: bool,
    error: Template | None,
    standard: bool,
    excursion: np.ndarray | None = None,
) -> list[Cue]:
    """Cues for one rep (see the module docstring); "good rep" when nothing stands out.
    ``excursion`` (2, C): how much further each channel rose and fell from its start in
    the rep than in the template, for :func:`_trunk_excursion`."""
    cues = []
    if error is not None and error.error:
        cues.append(Cue(f"looks like the mistake '{error.error.replace('_', ' ')}'"))
    diff = np.nan_to_num(np.asarray(mean_diff, dtype=np.float64))
    diff, swung, went_one_way = _trunk_excursion(diff, excursion)
    factor, least = (
        (STANDARD_FACTOR, STANDARD_MIN_DEVIATION) if standard else (USUAL_FACTOR, MIN_DEVIATION)
    )
    floor = np.maximum(least, factor * np.nan_to_num(usual))
    beside = np.maximum(floor, STANDARD_MIN_DEVIATION)  # a cue after the first
    size = _sizes(diff)
    spoken = diff.copy()  # what a cue says: of an angle against the trunk, what is its own
    spoken[TRUNK_RELATIVE] = np.sign(diff[TRUNK_RELATIVE]) * size[TRUNK_RELATIVE]
    told = size >= floor
    _trunk_once(size, told)
    still = swung >= floor[TRUNK].max()
    if still:  # said instead of the trunk's lean, at its own rank
        told[TRUNK] = False
    order = [(float(size[c]), int(c)) for c in np.flatnonzero(told)]
    if still:
        order.append((swung, -1))
    first = len(cues)  # the error example's cue, if any, comes before the joints'
    for rank, c in sorted(order, key=lambda entry: -entry[0]):
        # beside the main fault only a plain one: no "about 5°" next to it; and once the
        # cues are full, a fault only joins its other side's cue
        minor = len(cues) > first and rank < (beside[TRUNK].max() if c < 0 else beside[c])
        full = len(cues) >= MAX_CUES
        if c < 0:
            _add(cues, Cue(TRUNK_STILL, CHANNEL_JOINTS[TRUNK[0]]), minor, full)
            continue
        sentence = _sentence(CHANNELS[c], float(spoken[c]), mirrored)
        if c == TRUNK[2] and spoken[c] < 0 and went_one_way:  # behind where the rep began
            sentence = LEAN_BACK_LESS
        joints = CHANNEL_JOINTS[MIRROR_CHANNELS[c] if mirrored else c]  # the side used
        if sentence is not None:
            _add(cues, Cue(sentence, joints), minor, full)
    if not cues:
        cues.append(Cue(GOOD_REP if standard else NOT_QUITE))
    return cues


def _sizes(diff: np.ndarray) -> np.ndarray:
    """(C,) how far off each channel is, as the angle its cue would say (radians; the
    stance in trunk lengths), the angles measured against the trunk less the trunk's own
    turn: a trunk that leans 30° too far bends the hips 30° more and, arms held level,
    raises the arms 30° against it; the cue should name the trunk."""
    size = np.where(AS_IS, np.abs(diff), np.arcsin(np.minimum(np.abs(diff), 1.0)))
    trunk_turn = _turn(diff[TRUNK])
    size[TRUNK_RELATIVE] = np.maximum(size[TRUNK_RELATIVE] - trunk_turn, 0.0)
    return size


def _turn(direction_change: np.ndarray) -> float:
    """The angle (radians) between two unit directions that differ by ``direction_change``."""
    return 2.0 * np.arcsin(min(float(np.linalg.norm(direction_change)) / 2.0, 1.0))


def _trunk_excursion(
    diff: np.ndarray, excursion: np.ndarray | None
) -> tuple[np.ndarray, float, bool]:
    """The trunk judged by how far it went, not only where it was on average: the mean
    along the path halves a lean that comes and goes with the rep and cancels a swing
    back and forth (a lateral raise heaved up with a swinging trunk was told "left knee:
    bend about 5° more", a deadlift with a rounded back "left hip: ..."). Where the trunk
    went further than the template's both ways along an axis it swung: that turn is
    returned (said as :data:`TRUNK_STILL`), if larger than the one-way part and the mean's;
    where one way further than the mean lean says, that one-way excursion is the trunk's
    deviation in a copy of ``diff`` (said as a lean; one behind where the rep began as
    :data:`LEAN_BACK_LESS`). Returns the deviations, the swing's turn (0: none) and whether
    the trunk's deviation is its one-way excursion."""
    if excursion is None:
        return diff, 0.0, False
    up, down = np.maximum(np.nan_to_num(np.asarray(excursion, dtype=np.float64)[:, TRUNK]), 0.0)
    both_ways, one_way = np.minimum(up, down), up - down
    swung, went, mean = _turn(both_ways), _turn(one_way), _turn(diff[TRUNK])
    if swung >= max(went, mean):
        return diff, swung, False
    if went <= mean:
        return diff, 0.0, False
    diff = diff.copy()
    diff[TRUNK] = one_way
    return diff, 0.0, True


def _trunk_once(size: np.ndarray, told: np.ndarray) -> None:
    """A lean lowers the trunk's top: one fault, told (in place) by which way the trunk
    leans, sideways or forward, at the rank of its larger part."""
    trunk_x, trunk_y, trunk_z = TRUNK
    leaning = [axis for axis in (trunk_x, trunk_z) if told[axis]]
    if leaning:
        size[leaning] = np.maximum(size[leaning], size[trunk_y])
        told[trunk_y] = False


def _add(cues: list[Cue], cue: Cue, minor: bool = False, full: bool = False) -> None:
    """``cue`` as a cue of its own (unless said already), or joined to the cue about the
    same body part in the same words: "right forearm: about 15° higher and 10° further
    forward", not that part named twice; or, when the other side was told the same, one
    cue for both ("knees: keep them out, in line with the feet"), leaving room for another.
    A ``minor`` cue (beside the main fault, too small to be told beside it) only joins the
    other side's: it is the same fault, not one more. Past ``MAX_CUES`` (``full``) a cue
    joins the other side's by other amounts too, said as a range ("elbows: bend about
    35-40° less"): dropped instead, both elbows of a lateral raise done with bent arms were
    told as the left one's, beside its mistake's cue."""
    other = _other_side(cue.text)
    both = _both_sides(cue.text) if other else None
    if any(said.text in (cue.text, both) for said in cues):
        return  # said already (two channels of one joint say the same)
    part, sep, rest = cue.text.partition(": about ")
    for i, said in enumerate(cues):
        if sep and said.text.startswith(part + sep) and not (minor or full):
            cues[i] = Cue(f"{said.text} and {rest}", said.joints | cue.joints)
            return
        if both and said.text == other:
            cues[i] = Cue(both, said.joints | cue.joints, (said, cue))
            return
        if full and not minor and other and _words(said.text) == _words(other):
            text = _both_sides(_ranged(said.text, other))
            cues[i] = Cue(text, said.joints | cue.joints, (said, cue))
            return
    if not (minor or full):
        cues.append(cue)


def _words(text: str) -> str:
    """A cue's words without its amounts."""
    return _AMOUNT.sub("#°", text)


def _ranged(text: str, other: str) -> str:
    """``text`` with each amount a range of its own and ``other``'s ("about 35-40°")."""
    amounts = iter(_AMOUNT.findall(other))

    def merged(match: re.Match) -> str:
        low, high = sorted((int(match.group(1)), int(next(amounts))))
        return f"{low}°" if low == high else f"{low}-{high}°"

    return _AMOUNT.sub(merged, text)


def _other_side(text: str) -> str | None:
    """The same words about the other side's limb (None: the cue names no side)."""
    side = next((s for s in ("left", "right") if text.startswith(s + " ")), "")
    return _said(side, mirrored=True) + text[len(side) :] if side else None


def _both_sides(text: str) -> str:
    """A one-side cue said of both limbs: "left knee: keep it out, in line with the foot" →
    "knees: keep them out, in line with the feet"."""
    part, _, advice = text.split(" ", 1)[1].partition(": ")
    advice = advice.replace(" it ", " them ").replace("the foot", "the feet")
    return f"{part}s: {advice}"
