"""The templates a new installation starts with: every exercise the simulator knows, done
well and with each of its form errors.

Three simulated people (seeds) do two good reps and one rep of each form error; every
labelled rep of their Kinect v2 SDK skeleton becomes a template with the person as its
group, so the coach's spreads are measured across people as with real enrolments. The SDK
skeleton rather than the simulator's truth, because live reps come through a sensor too:
templates as noisy as the reps score them on the same footing (truth templates made every
live rep "needs correction"). Every exercise, not only the paper's five: the dashboard
offers them all, and a hurdle step against the paper's five was called a deadlift on every
rep.

The error examples are what the dashboard's "form error" picker shows. Measured on six
other simulated people (seeds 0-5), every exercise and error, two reps each, each rep
scored whole: with the good reps alone, 85 of 96 good reps were standard, 210 of 336 reps
with an error needed correction and 415 of 432 reps were recognised; with the error
examples 90 of 96, 277 of 336 (259 of them told the error by name) and all 432. They cost
a first start ~6 s more (132 templates against 48) and every coach build ~3 s more.
"""

from __future__ import annotations

from collections.abc import Iterator

from pipeline.coach.templates import NewTemplate, TemplateLibrary
from pipeline.sim.exercises import EXERCISES, get_exercise
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import simulate

PEOPLE = (101, 102, 103)  # seeds apart from the live simulator's (0, 1, ...)
GOOD_REPS = 2  # per person and exercise
ERROR_REPS = 1  # per person and form error
MARKER = ".defaults-enrolled"


def _session_reps(spec: SessionSpec) -> Iterator[NewTemplate]:
    """Every labelled rep of one simulated session's SDK skeleton, as a template."""
    recording = simulate(spec, with_depth=False)
    sequence = recording.sensor_sequence()
    for start, end in recording.reps.tolist():
        yield NewTemplate(
            sequence.slice(int(start), int(end) + 1),
            spec.exercise,
            error=spec.form_error,
            source=f"simulator seed {spec.seed}",
            group=f"simulated-person-{spec.seed}",
        )


def default_reps() -> Iterator[NewTemplate]:
    """The default enrolment's reps, in a fixed order (the same ids on every install)."""
    for exercise in EXERCISES:
        for seed in PEOPLE:
            yield from _session_reps(SessionSpec(exercise=exercise, reps=GOOD_REPS, seed=seed))
        for error in get_exercise(exercise).form_errors:
            for seed in PEOPLE:
                # a short stand before and after: only the rep is kept
                spec = SessionSpec(
                    exercise=exercise, reps=ERROR_REPS, seed=seed, form_error=error.name,
                    idle_before=0.5, idle_after=0.5,
                )  # fmt: skip
                yield from _session_reps(spec)


def has_defaults(library: TemplateLibrary) -> bool:
    """Whether the defaults were enrolled once (a marker file remembers), or the library
    holds templates of its own and needs none."""
    return (library.root / MARKER).exists() or bool(library.templates())


def enroll_defaults(library: TemplateLibrary) -> int:
    """Enrol the defaults once per library; returns how many."""
    if has_defaults(library):
        return 0
    added = len(library.add_many(default_reps()))
    (library.root / MARKER).write_text(f"{added} templates\n")
    return added
