"""Persons inferred from the references when no file says whose move it is."""

import numpy as np
import pytest

from pipeline.coach.coach import Coach
from pipeline.coach.features import compute_features
from pipeline.coach.form import fit_form
from pipeline.coach.persons import persons, silhouette
from pipeline.coach.templates import Template
from pipeline.io import read_sequence

D = 12


def _people(rng, n_persons: int, reps: int, apart: float = 1.0) -> list[np.ndarray]:
    """Each person's reps around their own style: people differ more than reps do."""
    styles = rng.normal(0.0, apart, (n_persons, D))
    return [styles[p] + rng.normal(0.0, 0.2, D) for p in range(n_persons) for _ in range(reps)]


def _same_partition(a: list[str], b: list[str]) -> bool:
    pairs = {(x, y) for x, y in zip(a, b, strict=True)}
    return len(pairs) == len(set(a)) == len(set(b))


def test_silhouette_is_rousseeuws():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(17, 3))
    labels = rng.integers(0, 4, 17)
    labels[0] = 9  # a cluster of one point: silhouette 0 there
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    expected = []
    for i, own in enumerate(labels):
        mates = (labels == own) & (np.arange(17) != i)
        if not mates.any():
            expected.append(0.0)
            continue
        a = d[i, mates].mean()
        b = min(d[i, labels == c].mean() for c in set(labels) if c != own)
        expected.append((b - a) / max(a, b))
    assert np.isclose(silhouette(d, labels), np.mean(expected))
    assert silhouette(d, np.zeros(17, dtype=int)) == -1.0  # one cluster is no clustering


def test_unnamed_references_are_grouped_by_person():
    rng = np.random.default_rng(1)
    reps = _people(rng, 4, 10)
    truth = [f"p{p}" for p in range(4) for _ in range(10)]
    inferred = persons(reps, [f"file{i}" for i in range(40)])  # every file its own group
    assert _same_partition(inferred, truth)
    assert persons(reps, ["api"] * 40) == inferred  # one group for all says nothing either


def test_missing_numbers_and_identical_references_do_not_break_it():
    rng = np.random.default_rng(4)
    reps = _people(rng, 3, 6)
    for i, rep in enumerate(reps):
        rep[i % D] = np.nan  # a channel not seen in this rep
    reps[0][:] = np.nan  # nor any in this one
    labels = persons(reps, [f"file{i}" for i in range(18)])
    truth = [f"p{p}" for p in range(3) for _ in range(6)]
    assert _same_partition(labels[1:], truth[1:])
    files = [f"file{i}" for i in range(20)]
    assert persons([np.ones(D)] * 20, files) == files  # nothing tells anyone apart


def test_groups_that_tell_persons_apart_are_kept():
    rng = np.random.default_rng(2)
    reps = _people(rng, 4, 3)
    known = [f"p{p}" for p in range(4) for _ in range(3)]
    assert persons(reps, known) == known  # few reps each, but each a person's
    few = _people(rng, 2, 7)
    files = [f"file{i}" for i in range(14)]
    assert persons(few, files) == files  # too few references to find three persons of five


def test_inferred_persons_calibrate_lambda_as_the_real_ones_would():
    """With every rep its own group λ is a rep against its own person's other reps, too
    tight for a new person; with the persons inferred it comes out as with them named."""
    rng = np.random.default_rng(3)
    reps = _people(rng, 4, 10, apart=0.5)
    truth = [f"p{p}" for p in range(4) for _ in range(10)]
    files = [f"file{i}" for i in range(40)]
    named = fit_form(reps, truth, []).lam
    per_file = fit_form(reps, files, []).lam
    inferred = fit_form(reps, persons(reps, files), []).lam
    assert per_file < 0.8 * named
    assert abs(inferred - named) < 0.1 * named


@pytest.mark.parametrize("movement", ["m05", "m07"])  # sit to stand, shoulder abduction
def test_unnamed_uiprmd_references_get_the_threshold_named_ones_do(uiprmd_dir, movement):
    """Subjects 1-4's correct reps, enrolled with and without their subjects: without, and
    without inferring them, λ was 2.9 / 3.0 against 9.3 / 4.9 (a rep against its own
    person's other reps); inferred, 9.3 / 4.6."""
    files = sorted((uiprmd_dir / "correct" / "Positions").glob(f"{movement}_s0[1-4]_*"))
    values = []
    for path in files:
        k15 = read_sequence(str(path)).to_kinefit15()
        values.append(compute_features(k15.positions, k15.confidence).values)

    def lam(groups: list[str]) -> float:
        items = [
            (Template(f"t{i}", "x", True, None, len(v), 30.0, str(path), group), v)
            for i, (v, path, group) in enumerate(zip(values, files, groups, strict=True))
        ]
        return Coach.from_features(items).models()["x"].form.lam

    named = lam([path.name.split("_")[1] for path in files])
    assert abs(lam([str(path) for path in files]) - named) < 0.2 * named
