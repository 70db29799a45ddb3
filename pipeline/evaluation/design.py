"""Which simulator sessions the evaluation runs: people, placements, form errors.

Templates come from *template people*, tests from *test people* who never enrol (leave
people out, as ``kinefit eval uiprmd`` leaves subjects out): nothing is tuned on a test
person. Everyone enrols the way a user would, standing ``template_distance`` metres in
front of the sensor and facing it; the tests then sweep distance (facing the sensor) and
body yaw (at ``sweep_distance``, the paper's best distance), and every form error of each
exercise is done at ``error_distance``. People differ in height, build and tempo; each
session has its own seed, and the motion varies tempo, range and pauses per rep on top.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from pipeline.sim.exercises import PAPER_EXERCISES, get_exercise
from pipeline.sim.motion import SessionSpec

Role = Literal["template", "grid", "error"]


@dataclass(frozen=True)
class Person:
    """A simulated person: seeds of their sessions start at ``1000 · id``."""

    id: int
    height: float  # metres
    build: float  # girth scale, 0.85-1.25
    tempo: float  # > 1 is slower


@dataclass(frozen=True)
class Plan:
    name: str
    template_people: tuple[Person, ...]
    test_people: tuple[Person, ...]
    reps: int  # per session
    distances: tuple[float, ...]  # metres, facing the sensor
    yaws: tuple[float, ...]  # degrees, at sweep_distance
    errors_per_exercise: int | None = None  # None: every form error of the exercise
    severity: float = 1.0
    exercises: tuple[str, ...] = PAPER_EXERCISES
    template_distance: float = 2.5
    sweep_distance: float = 3.0
    error_distance: float = 2.5
    working_range: tuple[float, float] = (2.0, 3.5)  # where the goal asks ≥ 98 %
    idle_before: float = 1.5  # seconds: the fuser calibrates, the segmenter learns rest
    idle_after: float = 1.0
    live_sources: tuple[str, ...] = ("kinect", "kinefit")  # streamed through LiveCoach
    # which sessions also get the whole-recording fusion (it costs more than a session's
    # other three fusions together, ~1.7x): every one, or only the ablation's
    whole_recording: Literal["all", "ablation"] = "all"

    def in_working_range(self, distance: float, yaw: float) -> bool:
        lo, hi = self.working_range
        return yaw == 0 and lo <= distance <= hi


@dataclass(frozen=True)
class SessionJob:
    role: Role
    person: int
    spec: SessionSpec
    ablation: bool  # also fuse with the paper's LM without its temporal terms
    whole_recording: bool = True  # also fuse the whole recording at once (fuse_batch)


def quick_plan() -> Plan:
    """Under two minutes on two cores: the structure of every table, few reps."""
    return Plan(
        "quick",
        template_people=(Person(1, 1.60, 0.95, 1.0), Person(2, 1.84, 1.15, 0.9)),
        test_people=(Person(11, 1.72, 1.05, 1.1),),
        reps=2,
        distances=(3.0, 4.5),
        yaws=(0.0, 60.0),
        errors_per_exercise=1,
        live_sources=("kinefit",),
        whole_recording="ablation",
    )


def full_plan() -> Plan:
    """The paper's sweeps in full: 3 template and 3 test people, every form error."""
    return Plan(
        "full",
        template_people=(
            Person(1, 1.60, 0.95, 1.0),
            Person(2, 1.84, 1.15, 0.9),
            Person(3, 1.70, 1.05, 1.15),
        ),
        test_people=(
            Person(11, 1.55, 0.90, 1.1),
            Person(12, 1.72, 1.05, 0.9),
            Person(13, 1.92, 1.20, 1.0),
        ),
        reps=3,
        distances=(1.5, 2.0, 3.0, 3.5, 4.0, 4.5),
        yaws=(0.0, 30.0, 45.0, 60.0, 90.0),
    )


def placements(plan: Plan) -> list[tuple[float, float]]:
    """(distance, yaw) of the test grid: the distance sweep facing the sensor, then the yaw
    sweep at ``sweep_distance`` (its yaw 0 is the distance sweep's cell when shared)."""
    out = [(d, 0.0) for d in plan.distances]
    out += [(plan.sweep_distance, y) for y in plan.yaws if (plan.sweep_distance, y) not in out]
    return out


def jobs(plan: Plan) -> list[SessionJob]:
    """Every session of the plan, templates first."""
    out: list[SessionJob] = []

    def add(
        role: Role,
        person: Person,
        exercise: str,
        distance: float,
        yaw: float,
        error: str | None = None,
    ) -> None:
        spec = SessionSpec(
            exercise=exercise,
            reps=plan.reps,
            seed=1000 * person.id + len(out),
            distance=distance,
            yaw=yaw,
            height=person.height,
            build=person.build,
            form_error=error,
            severity=plan.severity,
            tempo=person.tempo,
            idle_before=plan.idle_before,
            idle_after=plan.idle_after,
        )
        ablation = role == "template" or (error is None and plan.in_working_range(distance, yaw))
        whole = plan.whole_recording == "all" or ablation
        out.append(SessionJob(role, person.id, spec, ablation, whole))

    for person in plan.template_people:
        for exercise in plan.exercises:
            add("template", person, exercise, plan.template_distance, 0.0)
    for person in plan.test_people:
        for exercise in plan.exercises:
            for distance, yaw in placements(plan):
                add("grid", person, exercise, distance, yaw)
            errors = get_exercise(exercise).form_errors[: plan.errors_per_exercise]
            for error in errors:
                add("error", person, exercise, plan.error_distance, 0.0, error.name)
    return out
