"""The templates a new installation starts with: every exercise the simulator knows.

Three simulated people (seeds) do two reps each; every labelled rep of their Kinect v2 SDK
skeleton becomes a template with the person as its group, so the coach's spreads are
measured across people as with real enrolments. The SDK skeleton rather than the
simulator's truth, because live reps come through a sensor too: templates as noisy as the
reps score them on the same footing (truth templates made every live rep "needs
correction"). It takes about 2 s, so a new user sees reps scored within seconds. Every
exercise, not only the paper's five: the dashboard offers them all, and a hurdle step
against the paper's five was called a deadlift on every rep.
"""

from __future__ import annotations

from pipeline.coach.templates import TemplateLibrary
from pipeline.sim.exercises import EXERCISES
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import simulate

PEOPLE = (101, 102, 103)  # seeds apart from the live simulator's (0, 1, ...)
MARKER = ".defaults-enrolled"


def enroll_defaults(library: TemplateLibrary) -> int:
    """Enrol the defaults once per library (a marker file remembers); returns how many."""
    marker = library.root / MARKER
    if marker.exists() or library.templates():
        return 0
    added = 0
    for exercise in EXERCISES:
        for seed in PEOPLE:
            recording = simulate(
                SessionSpec(exercise=exercise, reps=2, seed=seed), with_depth=False
            )
            sequence = recording.sensor_sequence()
            for start, end in recording.reps.tolist():
                library.add(
                    sequence.slice(int(start), int(end) + 1),
                    exercise,
                    source=f"simulator seed {seed}",
                    group=f"simulated-person-{seed}",
                )
                added += 1
    marker.write_text(f"{added} templates\n")
    return added
