"""The form decision: one-class calibration across persons, two-class logistic regression."""

import numpy as np
import pytest

from pipeline.coach.form import fit_form, form_summary, summarise
from pipeline.coach.logistic import fit_logistic, probability

D = 12


def _person(rng, offset: float, n: int = 10) -> list[np.ndarray]:
    return list(rng.normal(0.0, 0.05, (n, D)) + offset)


def test_logistic_separates_and_weighs_the_classes_equally():
    rng = np.random.default_rng(0)
    good, bad = rng.normal(-1.0, 0.3, (40, 2)), rng.normal(1.0, 0.3, (4, 2))
    w, b = fit_logistic(np.vstack([good, bad]), np.arange(44) < 40, 0.1)
    assert (probability(good, w, b) > 0.5).mean() > 0.95
    assert (probability(bad, w, b) < 0.5).all()
    # balanced: the boundary lies between the classes, not pushed onto the rare one
    assert 0.3 < probability(np.zeros(2), w, b) < 0.7


def test_logistic_needs_both_classes():
    with pytest.raises(ValueError, match="both classes"):
        fit_logistic(np.zeros((3, 2)), np.ones(3, dtype=bool), 0.1)


def test_one_unusual_person_does_not_loosen_the_one_class_threshold():
    rng = np.random.default_rng(1)
    usual = [_person(rng, 0.0) for _ in range(4)]
    groups = [f"p{i}" for i in range(4) for _ in range(10)]
    plain = fit_form([x for p in usual for x in p], groups, [])
    odd = [*usual[:3], _person(rng, 1.0)]
    with_odd = fit_form([x for p in odd for x in p], groups, [])
    # a pooled quantile would jump to the odd person's z (~20); the median over persons stays
    assert with_odd.lam < 2.0 * plain.lam
    mistake = np.zeros(D)
    mistake[:3] = 0.6  # three numbers far off, the rest normal
    assert not plain.standard(mistake) and plain.standard(np.zeros(D))
    assert plain.score(np.zeros(D)) > 50 > plain.score(mistake)


def test_error_examples_learn_the_mistakes_direction():
    rng = np.random.default_rng(2)
    correct = [x for g in range(3) for x in _person(rng, 0.0)]
    groups = [f"p{g}" for g in range(3) for _ in range(10)]
    errors = list(rng.normal(0.0, 0.05, (6, D)) + np.r_[0.3, np.zeros(D - 1)])
    model = fit_form(correct, groups, errors)
    bad, good = np.r_[0.3, np.zeros(D - 1)], np.zeros(D)
    assert model.standard(good) and not model.standard(bad)
    assert model.score(good) > 50 > model.score(bad)
    assert model.standard(np.full(D, np.nan))  # nothing seen: no evidence of a mistake


@pytest.mark.parametrize("with_errors", [False, True])
def test_a_reference_with_no_number_or_a_number_no_reference_has_leaves_scores_finite(
    with_errors,
):
    """A template damaged on disk into one point has no number at all; its infinite z made
    the one-class threshold NaN, and a number no correct reference has made the logistic
    regression's probabilities NaN: every score of the exercise NaN, refused by the store."""
    rng = np.random.default_rng(3)
    correct = [x for g in range(3) for x in _person(rng, 0.0, n=2)]  # a person's 2 reps
    correct[0] = np.full(D, np.nan)  # the damaged one
    for x in correct:
        x[5] = np.nan  # a number no correct reference has
    groups = [f"p{g}" for g in range(3) for _ in range(2)]
    errors = list(rng.normal(0.0, 0.05, (6, D)) + np.r_[0.3, np.zeros(D - 1)])
    model = fit_form(correct, groups, errors if with_errors else [])
    assert np.isfinite(model.lam)
    for rep in (np.zeros(D), np.r_[0.3, np.zeros(D - 1)], np.full(D, 0.2)):
        assert np.isfinite(model.score(rep)), rep


def test_a_mistake_in_one_number_among_many_is_learnt_from_a_few_examples():
    # standardised by both classes' spread, the mistake's own number would be shrunk by the
    # separation and held back by the ridge (0.84-0.93 on these reps); by the correct
    # references' spread it keeps its weight
    rng = np.random.default_rng(3)
    many = 60

    def reps(n: int, mistake: float) -> np.ndarray:
        x = rng.normal(0.0, 0.05, (n, many))
        x[:, 0] += mistake
        return x

    model = fit_form(list(reps(20, 0.0)), [f"p{i // 5}" for i in range(20)], list(reps(20, 0.4)))
    hits = [model.standard(x) for x in reps(300, 0.0)]
    hits += [not model.standard(x) for x in reps(300, 0.4)]
    assert np.mean(hits) >= 0.97


def test_summary_is_movement_not_posture():
    t = np.linspace(0, np.pi, 30)[:, None]
    rep = np.hstack([np.sin(t), -np.sin(t)])
    shifted = summarise(rep + 0.5)  # same movement from another standing posture
    np.testing.assert_allclose(summarise(rep), shifted)
    np.testing.assert_allclose(summarise(rep)[:2], [1.0, 1.0], atol=0.01)  # ranges of motion


def test_a_one_frame_glitch_does_not_set_the_one_class_range_but_a_movement_does():
    t = np.linspace(0, np.pi, 60)[:, None]
    rep = np.hstack([np.sin(t), np.zeros_like(t)])
    glitched = rep.copy()
    glitched[20, 1] = 0.8  # a joint jumping for one frame (a Kinect tracking error)
    glitched[40, 0] = np.nan  # and a frame not seen
    one_class = form_summary(glitched, two_class=False)
    np.testing.assert_allclose(one_class, form_summary(rep, two_class=False), atol=1e-3)
    assert form_summary(glitched, two_class=True)[1] == pytest.approx(0.8)  # the plain one
    moved = rep.copy()
    moved[20:26, 1] = 0.8  # a fifth of a second held there is movement, not a glitch
    assert form_summary(moved, two_class=False)[1] == pytest.approx(0.8)


def test_spreads_are_the_references_own_when_many_and_the_sensors_when_few():
    """A number that barely varies between many correct reps keeps its small spread, so an
    incorrect rep that moves it stands out; between a few references such a spread may be
    small by chance, and is taken nearer the sensor's 0.6°."""
    rng = np.random.default_rng(1)
    still = 0.002  # radians: a channel that barely varies between correct reps
    spreads, rows = {}, {}
    for n in (6, 200):
        rows[n] = np.column_stack([rng.normal(0.0, still, n), rng.normal(0.0, 0.1, n)])
        spreads[n] = fit_form(list(rows[n]), [f"p{i % 3}" for i in range(n)], []).sd
    assert spreads[6][0] > 0.006  # a few references: about the sensor's floor
    assert spreads[200][0] < 0.004  # many: their own
    real = rows[200][:, 1].std()
    assert spreads[200][1] == pytest.approx(real, rel=0.02)  # a real spread is left as it is
