"""The exercises the simulator can perform, and the form errors of each, as data.

An exercise moves the body from a start pose (phase 0) to a peak pose (phase 1) and back.
Each animated parameter is a :class:`Channel`: start and peak values, an optional bump
that peaks half-way (the forward lean of sit-to-stand), and an optional phase window (the
Arnold press turns the arms out in the first part of the press). A :class:`FormError`
changes channels in proportion to a severity in [0, 1]: ``scale`` shrinks the range of
motion (a shallow squat), ``add`` adds an offset that grows with the phase (knees caving).

The five exercises of Li et al. (lateral raise — the paper's "lateral press" —, shoulder
press, Arnold press, deep squat, deadlift) and three UI-PRMD-like movements (standing
shoulder abduction, hurdle step, sit to stand). Angles in degrees as in :mod:`body`.
One-sided movements are defined for the right limb; the left is their mirror image.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class Channel:
    start: float
    peak: float
    bump: float = 0.0  # added as bump·sin(π·phase)
    window: tuple[float, float] = (0.0, 1.0)  # phase interval over which start → peak happens


@dataclass(frozen=True)
class FormError:
    """A typical mistake. ``joint`` is the kinefit15 joint a good cue names."""

    name: str
    description: str
    joint: str
    scale: dict[str, float] = field(default_factory=dict)  # channel → ROM lost at severity 1
    add: dict[str, float] = field(default_factory=dict)  # channel → offset at peak, severity 1
    # the knees move, the feet stay planted: each shank's knee_valgus is solved per frame so
    # its ankle stands where the movement without the mistake puts it
    planted_feet: bool = False


@dataclass(frozen=True)
class Exercise:
    name: str
    description: str
    channels: dict[str, Channel]
    stance: Literal["both", "left", "right"] = "both"
    rep_seconds: float = 3.0  # typical duration of one rep, start → peak → start
    peak_pause: float = 0.3  # seconds held at the peak
    one_sided: bool = False
    form_errors: tuple[FormError, ...] = ()

    def form_error(self, name: str) -> FormError:
        for error in self.form_errors:
            if error.name == name:
                return error
        known = ", ".join(e.name for e in self.form_errors)
        raise KeyError(f"{self.name} has no form error {name!r}; known: {known}")


def _both(**arm: Channel) -> dict[str, Channel]:
    return {f"{side}_{k}": v for side in ("left", "right") for k, v in arm.items()}


def _both_names(*params: str) -> list[str]:
    return [f"{side}_{p}" for side in ("left", "right") for p in params]


EXERCISES: dict[str, Exercise] = {}


def _register(exercise: Exercise) -> None:
    EXERCISES[exercise.name] = exercise


_register(
    Exercise(
        "lateral_raise",
        "Dumbbell lateral raise: straight arms out to the sides up to shoulder height.",
        _both(
            elev=Channel(8, 88), plane=Channel(15, 15), elbow=Channel(12, 15), axial=Channel(0, 0)
        ),
        rep_seconds=2.8,
        form_errors=(
            FormError(
                "half_range",
                "arms stop well below shoulder height",
                "left_shoulder",
                scale=dict.fromkeys(_both_names("elev"), 0.5),
            ),
            FormError(
                "bent_elbows",
                "elbows bend instead of staying long",
                "left_elbow",
                add=dict.fromkeys(_both_names("elbow"), 65.0),
            ),
            FormError(
                "asymmetric_arms",
                "the right arm rises less than the left",
                "right_shoulder",
                scale={"right_elev": 0.55},
            ),
            FormError(
                "trunk_swing",
                "leans back to swing the weights up",
                "spine_shoulder",
                add={"trunk_flex": -15.0},
            ),
        ),
    )
)

# mistakes both presses share
_PRESS_HALF_RANGE = FormError(
    "half_range",
    "stops half-way, elbows stay bent",
    "left_elbow",
    scale=dict.fromkeys(_both_names("elev", "elbow"), 0.5),
)
_PRESS_ASYMMETRIC = FormError(
    "asymmetric_arms",
    "the right arm lags below the left",
    "right_elbow",
    scale={"right_elev": 0.5, "right_elbow": 0.5},
)

_register(
    Exercise(
        "shoulder_press",
        "Dumbbell shoulder press: from the shoulders straight overhead.",
        _both(
            elev=Channel(85, 168),
            plane=Channel(25, 20),
            axial=Channel(90, 80),
            elbow=Channel(100, 8),
        ),
        rep_seconds=2.6,
        form_errors=(
            _PRESS_HALF_RANGE,
            FormError(
                "elbows_flared",
                "elbows pushed back behind the shoulders",
                "left_elbow",
                add=dict.fromkeys(_both_names("plane"), -35.0),
            ),
            _PRESS_ASYMMETRIC,
            FormError(
                "arched_back",
                "leans back, arching the lower back",
                "spine_base",
                add={"trunk_flex": -18.0},
            ),
        ),
    )
)

_register(
    Exercise(
        "arnold_press",
        "Arnold press: from palms-in in front of the face, turn the arms out and press up.",
        _both(
            elev=Channel(75, 168),
            plane=Channel(88, 20, window=(0.0, 0.6)),
            axial=Channel(0, 80, window=(0.0, 0.6)),
            elbow=Channel(140, 10),
        ),
        rep_seconds=3.4,
        form_errors=(
            FormError(
                "no_rotation",
                "presses straight up without turning the arms out",
                "left_shoulder",
                scale=dict.fromkeys(_both_names("plane", "axial"), 0.85),
            ),
            _PRESS_HALF_RANGE,
            _PRESS_ASYMMETRIC,
        ),
    )
)

_SQUAT_ARMS = _both(elev=Channel(8, 85), plane=Channel(80, 88), elbow=Channel(10, 10))

_register(
    Exercise(
        "deep_squat",
        "Deep squat: hips back and down until the thighs pass parallel, arms forward.",
        {
            "trunk_flex": Channel(2, 38),
            **_both(hip_flex=Channel(0, 105), knee=Channel(2, 125), hip_abd=Channel(5, 12)),
            **_SQUAT_ARMS,
        },
        rep_seconds=3.2,
        peak_pause=0.2,
        form_errors=(
            FormError(
                "shallow",
                "does not go deep enough",
                "left_knee",
                scale=dict.fromkeys([*_both_names("hip_flex", "knee"), "trunk_flex"], 0.55),
            ),
            FormError(
                "knees_caving",
                "knees collapse inward",
                "left_knee",
                add=dict.fromkeys(_both_names("hip_abd"), -22.0),
                planted_feet=True,  # a fixed valgus of 34° slid each foot ~13 cm outward
            ),
            FormError(
                "forward_lean",
                "chest drops forward",
                "spine_shoulder",
                add={"trunk_flex": 30.0},
            ),
            FormError(
                "asymmetric",
                "shifts the weight onto the left leg",
                "spine_base",
                add={"trunk_side": 10.0, "left_hip_abd": -9.0, "right_hip_abd": 9.0},
            ),
        ),
    )
)

_register(
    Exercise(
        "deadlift",
        "Deadlift: hinge at the hips with a flat back, arms hanging straight to the bar.",
        {
            "trunk_flex": Channel(2, 78),
            **_both(hip_flex=Channel(0, 18), knee=Channel(3, 30)),
            # arm angles are in the heading frame, so hanging arms stay vertical
            **_both(elev=Channel(3, 3), plane=Channel(90, 90), elbow=Channel(3, 3)),
            "head_flex": Channel(0, -15),
        },
        rep_seconds=3.4,
        form_errors=(
            FormError(
                "rounded_back",
                "back rounds instead of staying flat",
                "spine_shoulder",
                add={"trunk_upper_flex": 32.0, "head_flex": 30.0},
            ),
            FormError(
                "squatting",
                "bends the knees too much, turning it into a squat",
                "left_knee",
                add={
                    **dict.fromkeys(_both_names("knee"), 55.0),
                    **dict.fromkeys(_both_names("hip_flex"), 40.0),
                    "trunk_flex": -25.0,
                },
            ),
            FormError(
                "half_range",
                "hinges only half-way down",
                "spine_base",
                scale={"trunk_flex": 0.5},
            ),
        ),
    )
)

_register(
    Exercise(
        "standing_shoulder_abduction",
        "Standing shoulder abduction (UI-PRMD m07): one straight arm up to the side.",
        {"right_elev": Channel(8, 150), "right_plane": Channel(5, 5), "right_elbow": Channel(8, 8)},
        rep_seconds=3.6,
        one_sided=True,
        form_errors=(
            FormError(
                "half_range",
                "the arm stops at shoulder height",
                "right_shoulder",
                scale={"right_elev": 0.45},
            ),
            FormError(
                "trunk_lean",
                "leans the trunk away to lift the arm",
                "spine_shoulder",
                add={"trunk_side": 14.0},
            ),
            FormError(
                "bent_elbow",
                "the elbow bends on the way up",
                "right_elbow",
                add={"right_elbow": 70.0},
            ),
            FormError(
                "arm_forward",
                "raises the arm to the front instead of the side",
                "right_shoulder",
                add={"right_plane": 55.0},
            ),
        ),
    )
)

_register(
    Exercise(
        "hurdle_step",
        "Hurdle step (UI-PRMD m02): lift one leg high over a hurdle and back, arms relaxed.",
        {
            "right_hip_flex": Channel(0, 80),
            "right_knee": Channel(3, 105),
            "right_ankle": Channel(0, -20),
            "trunk_flex": Channel(2, 4),
        },
        stance="left",
        rep_seconds=2.8,
        one_sided=True,
        form_errors=(
            FormError(
                "low_step",
                "the knee stays low",
                "right_hip",
                scale={"right_hip_flex": 0.5, "right_knee": 0.5},
            ),
            FormError(
                "trunk_lean",
                "the trunk tips sideways",
                "spine_shoulder",
                add={"trunk_side": 14.0},
            ),
            FormError(
                "leg_out",
                "the leg swings out to the side",
                "right_hip",
                add={"right_hip_abd": 28.0},
            ),
        ),
    )
)

_register(
    Exercise(
        "sit_to_stand",
        "Sit to stand (UI-PRMD m05): from a chair to standing and back, arms crossed.",
        {
            "trunk_flex": Channel(15, 2, bump=30),
            **_both(hip_flex=Channel(88, 0), knee=Channel(92, 3)),
            **_both(elev=Channel(25, 25), plane=Channel(85, 85), elbow=Channel(120, 120)),
        },
        rep_seconds=3.6,
        peak_pause=0.4,
        form_errors=(
            FormError(
                "incomplete_stand",
                "does not stand up fully",
                "left_knee",
                scale=dict.fromkeys(_both_names("hip_flex", "knee"), 0.45),
            ),
            FormError(
                "no_forward_lean",
                "rises without leaning the trunk forward",
                "spine_shoulder",
                add={"trunk_flex": -22.0},
            ),
            FormError(
                "asymmetric",
                "pushes up mostly with the left leg",
                "spine_base",
                add={"trunk_side": 10.0, "left_hip_abd": -8.0, "right_hip_abd": 8.0},
            ),
        ),
    )
)

PAPER_EXERCISES = ("lateral_raise", "shoulder_press", "arnold_press", "deep_squat", "deadlift")


def get_exercise(name: str) -> Exercise:
    try:
        return EXERCISES[name]
    except KeyError:
        raise KeyError(f"unknown exercise {name!r}; known: {', '.join(EXERCISES)}") from None
