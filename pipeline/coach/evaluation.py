"""Leave-one-subject-out evaluation of the coach on UI-PRMD (Vakanski et al. 2018).

INPUT: a UI-PRMD folder (``{correct,incorrect}/Positions/*.txt.gz`` with ``Angles/`` beside).
OUTPUT: a dict of figures, each averaged over the folds (one fold per subject: templates
from the other subjects, test on the held-out one; nothing is tuned on the test subject):
- movement recognition on correct reps and on all reps with correct references only, and
  on all reps with the training subjects' incorrect reps enrolled as error examples;
- correct-vs-incorrect accuracy with correct references only and with error examples,
  overall and per exercise (``by_exercise``, also recognition of all reps);
- rep count on the 10 reps of each subject × movement × correctness joined end to end:
  share counted exactly, and the largest miscount;
- the paper-faithful baseline in the same run: the paper's joint angles only, per-channel
  DTW normalised by path length (``paper_dtw``), 1-nearest-neighbour recognition, and one
  global λ (the 90 % quantile of the training references' cross-subject nearest values).
"""

from __future__ import annotations

import glob
import os
from dataclasses import dataclass

import numpy as np

from pipeline.coach.coach import Coach
from pipeline.coach.dtw import paper_dtw
from pipeline.coach.features import ANGLES, CHANNELS, compute_features
from pipeline.coach.live import LiveCoach
from pipeline.coach.templates import Template, group_of
from pipeline.errors import KinefitError
from pipeline.io import read_sequence

ANGLE_COLUMNS = np.array([CHANNELS.index(name) for name, *_ in ANGLES])


@dataclass(frozen=True)
class Rep:
    exercise: str
    subject: int
    correct: bool
    values: np.ndarray  # features (T, C)
    path: str


def load_uiprmd(folder: str) -> list[Rep]:
    files = sorted(glob.glob(os.path.join(folder, "*", "Positions", "*.txt*")))
    if not files:
        raise KinefitError(f"{folder}: no UI-PRMD Positions files (expected */Positions/*.txt.gz)")
    reps = []
    for path in files:
        seq = read_sequence(path)
        k15 = seq.to_kinefit15()
        reps.append(
            Rep(
                seq.metadata["exercise"],
                int(seq.metadata["subject"]),
                bool(seq.metadata["correct"]),
                compute_features(k15.positions, k15.confidence).values,
                path,
            )
        )
    return reps


def _template(i: int, rep: Rep, named: bool) -> Template:
    """A held-in rep as a template: its subject's, or with ``named`` off a group of its own,
    as a file that names no subject is enrolled (the coach then infers the persons)."""
    return Template(
        f"t{i}", rep.exercise, rep.correct, None if rep.correct else "incorrect",
        len(rep.values), 30.0, rep.path, group_of(rep.path, rep.subject if named else None),
    )  # fmt: skip


def _coach(train: list[Rep], with_errors: bool, named: bool = True) -> Coach:
    items = [
        (_template(i, r, named), r.values) for i, r in enumerate(train) if r.correct or with_errors
    ]
    return Coach.from_features(items)


def _paper_baseline(train: list[Rep], test: list[Rep]) -> dict[str, float]:
    refs = [r for r in train if r.correct]
    weights = np.ones(len(ANGLE_COLUMNS))

    def value(a: Rep, b: Rep) -> float:
        return paper_dtw(a.values[:, ANGLE_COLUMNS], b.values[:, ANGLE_COLUMNS], weights).value

    cross = [min(value(r, o) for o in refs if o.subject != r.subject) for r in refs[::4]]
    lam = float(np.quantile(cross, 0.9))
    recognised, standard_ok = [], []
    for rep in test:
        values = [value(rep, r) for r in refs]
        best = int(np.argmin(values))
        recognised.append(refs[best].exercise == rep.exercise)
        standard_ok.append((values[best] <= lam) == rep.correct)
    correct_only = [ok for ok, r in zip(recognised, test, strict=True) if r.correct]
    return {
        "recognition_correct": float(np.mean(correct_only)),
        "recognition_all": float(np.mean(recognised)),
        "correct_vs_incorrect": float(np.mean(standard_ok)),
    }


def _rep_counts(coach: Coach, test: list[Rep]) -> list[int]:
    """Reps found minus reps there, per joined stream, cut as ``kinefit score`` cuts them."""
    streams: dict[tuple[str, bool], list[Rep]] = {}
    for rep in test:
        streams.setdefault((rep.exercise, rep.correct), []).append(rep)
    errors = []
    for reps in streams.values():
        live = LiveCoach(coach)
        live.push_sequence(np.concatenate([r.values for r in sorted(reps, key=lambda r: r.path)]))
        live.flush()
        errors.append(len(live.results) - len(reps))
    return errors


def evaluate_uiprmd(
    folder: str, *, baseline: bool = True, subjects: list[int] | None = None, named: bool = True
) -> dict:
    """Run the leave-one-subject-out evaluation (see the module docstring); with ``named``
    off, the templates are enrolled without their subjects."""
    reps = load_uiprmd(folder)
    folds = subjects or sorted({r.subject for r in reps})
    per_fold: list[dict[str, float]] = []
    by_exercise: dict[str, dict[str, list[float]]] = {}
    count_errors: list[int] = []
    for subject in folds:
        train = [r for r in reps if r.subject != subject]
        test = [r for r in reps if r.subject == subject]
        fold: dict[str, float] = {}
        for with_errors, suffix in ((False, ""), (True, "_with_errors")):
            coach = _coach(train, with_errors, named)
            if not with_errors:
                count_errors.extend(_rep_counts(coach, test))
            results = [coach.score_features_array(r.values) for r in test]
            recognised = [res.exercise == r.exercise for res, r in zip(results, test, strict=True)]
            standard = [res.standard == r.correct for res, r in zip(results, test, strict=True)]
            if not with_errors:
                fold["recognition_correct"] = float(
                    np.mean([ok for ok, r in zip(recognised, test, strict=True) if r.correct])
                )
            fold["recognition_all" + suffix] = float(np.mean(recognised))
            fold["correct_vs_incorrect" + suffix] = float(np.mean(standard))
            for name in sorted({r.exercise for r in test}):
                rows = by_exercise.setdefault(name, {})
                mine = [i for i, r in enumerate(test) if r.exercise == name]
                for key, hits in (
                    ("recognition_all", recognised),
                    ("correct_vs_incorrect", standard),
                ):
                    rows.setdefault(key + suffix, []).append(
                        float(np.mean([hits[i] for i in mine]))
                    )
        if baseline:
            fold.update({f"paper_{k}": v for k, v in _paper_baseline(train, test).items()})
        per_fold.append(fold)
    summary = {key: float(np.mean([f[key] for f in per_fold])) for key in per_fold[0]}
    summary["rep_count_exact"] = float(np.mean(np.array(count_errors) == 0))
    summary["rep_count_max_off"] = int(np.max(np.abs(count_errors)))
    summary["by_exercise"] = {
        name: {key: round(float(np.mean(v)), 4) for key, v in rows.items()}
        for name, rows in sorted(by_exercise.items())
    }
    summary["subjects_named"] = named
    summary["folds"] = len(folds)
    summary["reps"] = len(reps)
    return summary
