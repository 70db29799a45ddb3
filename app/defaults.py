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
a first start ~6 s more of simulation (132 templates against 48), now spent on a thread
while the server already answers (:class:`DefaultEnrolment`), and every coach build ~3 s
more.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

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


class EnrolmentStopped(Exception):
    """The server stopped while the defaults were being simulated: nothing was written."""


def _specs() -> Iterator[SessionSpec]:
    for exercise in EXERCISES:
        for seed in PEOPLE:
            yield SessionSpec(exercise=exercise, reps=GOOD_REPS, seed=seed)
        for error in get_exercise(exercise).form_errors:
            for seed in PEOPLE:  # a short stand before and after: only the rep is kept
                yield SessionSpec(
                    exercise=exercise, reps=ERROR_REPS, seed=seed, form_error=error.name,
                    idle_before=0.5, idle_after=0.5,
                )  # fmt: skip


def default_reps(stop: threading.Event | None = None) -> Iterator[NewTemplate]:
    """The default enrolment's reps, in a fixed order (the same ids on every install);
    raises :class:`EnrolmentStopped` between sessions once ``stop`` is set."""
    for spec in _specs():
        if stop is not None and stop.is_set():
            raise EnrolmentStopped
        yield from _session_reps(spec)


def has_defaults(library: TemplateLibrary) -> bool:
    """Whether the defaults were enrolled once (a marker file remembers), or the library
    holds templates of its own and needs none."""
    return (library.root / MARKER).exists() or bool(library.templates())


def enroll_defaults(library: TemplateLibrary, stop: threading.Event | None = None) -> int:
    """Enrol the defaults once per library, all or none; returns how many."""
    if has_defaults(library):
        return 0
    added = len(library.add_many(default_reps(stop)))
    (library.root / MARKER).write_text(f"{added} templates\n")
    return added


class DefaultEnrolment:
    """The first start's enrolment on a thread, so the server answers at once: simulating
    the 108 sessions takes ~9 s, and a first start used to answer nothing for 12 s. The
    worker starts on the empty library and builds its coach when the index appears, as it
    does for any enrolment. The thread has a library object of its own (the folder's lock
    keeps it and the server's writes apart), and a stop between sessions leaves the folder
    as it was, so the next start enrols them again."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.problem: str | None = None  # why the enrolment failed, for /api/health
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="kinefit-defaults", daemon=True)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        began = time.monotonic()
        try:
            added = enroll_defaults(TemplateLibrary(self.root, create=True), self._stop)
            print(
                f"kinefit: {added} default templates enrolled in {time.monotonic() - began:.1f} s",
                flush=True,
            )
        except EnrolmentStopped:
            pass
        except Exception as exc:  # a name a user enrolled meanwhile, a full disk: said, kept
            self.problem = f"the default templates were not enrolled: {exc}"
            print(f"kinefit: {self.problem}", flush=True)
