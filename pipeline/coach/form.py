"""Standard or needs correction: a rep's movement statistics against the references'.

INPUT: a rep's features (T, C) and an exercise's templates (correct, and error examples
when enrolled), each with its group (person). OUTPUT: a z-statistic, a score and a decision.

Why not the DTW value: on real data the distance between two people's correct reps is as
large as between a correct and an incorrect rep of one person (UI-PRMD: a DTW threshold
separates them 52-65 %, leave-one-subject-out). What the mistakes change are a few numbers
per rep — how far each channel moves, how far it goes up and down from the start (a trunk
that leans, a hip that hikes, a squat not deep enough) — so a rep is summarised by those
(:func:`summarise`, 3C numbers). The posture held (each channel's mean) is left out: it
says more about the person than about the rep (UI-PRMD, LOSO: 83 % two-class with it,
86 % without). The one-class statistic reads the summary of the rep's 3-frame running median
(:func:`form_summary`): it is made of the largest deviations, so one frame's noise or
tracking glitch in any channel would set it (UI-PRMD, LOSO: one-class 75.9 → 76.8 %); the
logistic regression weighs every number and learns to discount noisy ones, and reads the
plain summary (with the smoothed one 86.1 → 85.4 %).
- correct references only (one class): z = the mean of the three largest |x − μ| / σ over
  the summary numbers (μ, σ over the references: an error is a few channels far off, the
  rest normal); standard when z ≤ λ. λ is calibrated across persons: each person's reps
  against the other persons' statistics give that person's 80 % quantile of z, and λ is
  the median of those over the persons, so one unusual person cannot loosen it for all
  (LOSO on UI-PRMD: 76 %, against 70 % for the pooled quantile of a 90th-percentile z and
  61 % for the DTW threshold); without persons of several reps each (templates enrolled
  from files with no subject are a group each, unless :mod:`pipeline.coach.persons` infers
  the persons), the pooled 80 % quantile;
- with error examples (two classes): an L2-regularised, class-balanced logistic regression
  on the summary numbers (:mod:`pipeline.coach.logistic`) learns which channels and
  directions tell the exercise's mistakes from its correct reps (LOSO on UI-PRMD: 86 %,
  against 81 % for per-number separation weights and 78 % for nearest-neighbour DTW).
  Each number is standardised as the one-class statistic is, by how much it varies among
  the correct references (μ, σ): standardised by the spread of both classes, a number
  the mistakes move far is shrunk by that very separation, and the ridge then holds its
  weight back most (LOSO form harness on the true exercise: 0.871 → 0.887; by the correct
  references' unshrunk spread + 0.01, 0.879; pooled within both classes, 0.872).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from pipeline.coach.features import START_FRAMES
from pipeline.coach.logistic import fit_logistic, probability
from pipeline.median import nanmedian

SD_FLOOR = 0.01  # radians / direction units: below this a spread is noise, not a signal
PRIOR_REPS = 5  # the one-class spreads are shrunk toward SD_FLOOR as if by this many reps
GUARD = 0.001  # ... and kept off zero
QUANTILE = 0.8
TOP = 3  # the z-statistic averages this many of the largest deviations
MIN_REPS = 5  # a person's own quantile of z needs this many of their reps
RIDGE = 0.1  # the logistic regression's L2 strength, on standardised numbers
SMOOTH_FRAMES = 3  # the one-class summary is of the running median over this many frames


def running_median(values: np.ndarray, frames: int = SMOOTH_FRAMES) -> np.ndarray:
    """(T, C) each channel's median over ``frames`` frames centred on each frame (edges
    held, NaN ignored): a Kinect glitch of up to ``frames // 2`` frames (a foot jumping tens
    of centimetres) would otherwise set a channel's extreme, and so its range, by itself;
    5 frames would flatten a fast rep's peak by more than 1 %."""
    half = frames // 2
    padded = np.pad(np.asarray(values, dtype=np.float64), ((half, half), (0, 0)), mode="edge")
    ordered = np.sort(np.lib.stride_tricks.sliding_window_view(padded, frames, axis=0), axis=-1)
    seen = np.isfinite(ordered).sum(axis=-1, keepdims=True)  # NaN sorts last
    low = np.take_along_axis(ordered, np.maximum(seen - 1, 0) // 2, axis=-1)
    high = np.take_along_axis(ordered, seen // 2, axis=-1)  # == low when ``seen`` is odd
    return ((low + high) / 2.0)[..., 0]  # NaN where the window saw nothing


def summarise(values: np.ndarray) -> np.ndarray:
    """(3C,) range of motion, furthest rise and furthest fall from the start, per channel."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a channel never seen: NaN
        start = nanmedian(values[:START_FRAMES], axis=0)
        return np.concatenate(
            [
                np.nanmax(values, axis=0) - np.nanmin(values, axis=0),
                np.nanmax(values - start, axis=0),
                np.nanmin(values - start, axis=0),
            ]
        )


def form_summary(values: np.ndarray, two_class: bool) -> np.ndarray:
    """The summary a form model reads (see the module docstring): of the running median for
    the one-class statistic, plain for the two-class logistic regression."""
    return summarise(values if two_class else running_median(values))


def _standardised(x: np.ndarray, mu: np.ndarray, sd: np.ndarray) -> np.ndarray:
    """(x − μ)/σ for the logistic regression, 0 (the references' mean) where x is missing
    or no correct reference has the number (μ NaN): such a number made every probability,
    and so every score of the exercise, NaN."""
    with np.errstate(invalid="ignore"):
        standard = (x - mu) / sd
    return np.where(np.isfinite(standard), standard, 0.0)


def _z(x: np.ndarray, mu: np.ndarray, sd: np.ndarray) -> float:
    z = np.abs((x - mu) / sd)
    z = np.sort(z[np.isfinite(z)])
    return float(z[-TOP:].mean()) if z.size else float("inf")


@dataclass(frozen=True)
class FormModel:
    mu: np.ndarray
    sd: np.ndarray
    lam: float
    coef: np.ndarray | None = None  # two-class part, when error examples exist
    intercept: float = 0.0

    def z(self, summary: np.ndarray) -> float:
        return _z(summary, self.mu, self.sd)

    def p_correct(self, summary: np.ndarray) -> float:
        """The two-class probability that the rep is correct (needs error examples)."""
        return float(
            probability(_standardised(summary, self.mu, self.sd), self.coef, self.intercept)
        )

    @property
    def two_class(self) -> bool:
        return self.coef is not None

    def standard(self, summary: np.ndarray) -> bool:
        if self.two_class:
            return self.p_correct(summary) >= 0.5
        return self.z(summary) <= self.lam

    def score(self, summary: np.ndarray) -> float:
        """0-100, 50 at the decision: 100·P(correct) with two classes, else 100·2^(−z/λ)."""
        if self.two_class:
            return 100.0 * self.p_correct(summary)
        return 100.0 * 2.0 ** (-self.z(summary) / max(self.lam, 1e-6))


def _stats(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and spread of the references' summary numbers, the spread's variance shrunk
    toward the sensor's (``SD_FLOOR``, 0.6°) as if ``PRIOR_REPS`` more reps had shown it:
    with many references their own spread decides, with a few the floor. Added as a
    constant, the floor discounted the numbers that barely vary between many correct reps,
    which an incorrect rep may move (UI-PRMD, 40 references per exercise, LOSO one-class:
    0.767 as a constant, 0.785 left out, 0.775 shrunk), and left out, a few references'
    accidentally small spreads set the statistic (the default library's six: simulated form
    errors flagged 35 → 24 of 52); shrunk, the simulator keeps 36 of 52."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a number never seen: NaN
        n = np.sum(np.isfinite(rows), axis=0)
        variance = (n * np.nanvar(rows, axis=0) + PRIOR_REPS * SD_FLOOR**2) / (n + PRIOR_REPS)
        return np.nanmean(rows, axis=0), np.sqrt(variance) + GUARD


def _threshold(rows: np.ndarray, groups: list[str]) -> float:
    """λ: the median over persons of each person's 80 % quantile of z against the other
    persons; a person needs ``MIN_REPS`` reps for a quantile of their own, so with fewer
    such persons (files without a subject are a group each), the 80 % quantile of all the
    cross z values, and with one group only, of leave-one-rep-out z. A reference with no
    number comparable (z infinite: a template damaged on disk into a body of one point)
    says nothing of the spread and is left out; among the others its infinity made the
    quantile NaN, and every rep's score NaN (which the live store refused, losing it)."""
    distinct = sorted(set(groups))
    cross: dict[str, list[float]] = {}
    for g in distinct if len(distinct) > 1 else []:
        inside = np.array([grp == g for grp in groups])
        m, s = _stats(rows[~inside])
        cross[g] = [_z(x, m, s) for x in rows[inside]]
    if not cross:
        cross = {
            str(i): [_z(rows[i], *_stats(np.delete(rows, i, axis=0)))] for i in range(len(rows))
        }
    cross = {g: [z for z in zs if math.isfinite(z)] for g, zs in cross.items()}
    persons = [np.quantile(z, QUANTILE) for z in cross.values() if len(z) >= MIN_REPS]
    if len(persons) > 1:
        return float(np.median(persons))
    pooled = [z for zs in cross.values() for z in zs]
    return float(np.quantile(pooled, QUANTILE)) if len(rows) > 1 and pooled else 2.0


def fit_form(correct: list[np.ndarray], groups: list[str], errors: list[np.ndarray]) -> FormModel:
    """A form model from correct summaries (with their groups) and error summaries."""
    rows = np.array(correct)
    mu, sd = _stats(rows)
    lam = _threshold(rows, groups)
    if not errors:
        return FormModel(mu, sd, lam)
    both = np.vstack([rows, np.array(errors)])
    labels = np.arange(len(both)) < len(rows)
    coef, intercept = fit_logistic(_standardised(both, mu, sd), labels, RIDGE)
    return FormModel(mu, sd, lam, coef, intercept)
