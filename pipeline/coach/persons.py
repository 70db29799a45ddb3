"""Who did which reference, when nobody said: persons inferred from the reps themselves.

λ, the spread beyond which a rep is ``unknown`` and the cues' usual deviations are
calibrated across persons (:mod:`pipeline.coach.form`, :func:`pipeline.coach.coach.build_model`):
a new person differs from the references more than one person's reps differ from each
other. Files enrolled without a subject or a person are a group each, and then the
calibration compares a rep with the rest of the references, its own person's other reps
among them, and comes out too tight for a new person (UI-PRMD, leave-one-subject-out,
correct references only, every file its own group: one-class 0.689 and recognition of all
reps 0.826, against 0.775 and 0.955 with the subjects known).

The reps of one person are far more alike than two people's: on UI-PRMD a correct rep's
nearest other rep of the same exercise, by its form summary, is the same person's in 86-100 %
of reps per exercise. So the references are clustered by their summaries (Ward's linkage
on the standardised numbers), into as many clusters as give the best mean silhouette, from
three up to ``MIN_REPS`` reps a cluster on average (a person needs that many for a quantile
of their own). At least three, since λ is the median over persons of their quantiles: with
two it is their mean, and a cluster that merges three people, measured against one
person's tight spread, sets it (UI-PRMD hurdle steps, four subjects: λ 14.3 with two
clusters, 4.5 with the subjects named, 4.5 with four clusters). LOSO as above with the
clusters as persons: 0.765 and 0.950 (one-class 0.735 when two clusters may win). Ward
on the first five principal components or on ranks did no better (0.743 / 0.738 with two
allowed).
"""

from __future__ import annotations

from collections import Counter

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import pdist, squareform

from pipeline.coach.form import MIN_REPS


def persons_known(groups: list[str]) -> bool:
    """Whether the groups tell persons apart: at least two of them hold two references or
    more, so a rep can be compared with other groups' reps and not only its own group's."""
    return sum(size >= 2 for size in Counter(groups).values()) >= 2


def silhouette(distances: np.ndarray, labels: np.ndarray) -> float:
    """Mean silhouette (Rousseeuw 1987) of a clustering, from the (n, n) distance matrix: how
    much nearer each point is to its own cluster than to the next one; 0 for a point alone."""
    clusters = np.unique(labels)
    if len(clusters) < 2:
        return -1.0
    member = labels[None, :] == clusters[:, None]  # (k, n)
    sums = distances @ member.T  # (n, k): each point's summed distance to each cluster
    sizes = member.sum(axis=1).astype(float)
    own = np.searchsorted(clusters, labels)
    rows = np.arange(len(labels))
    a = sums[rows, own] / np.maximum(sizes[own] - 1, 1)
    mean_to = sums / sizes
    mean_to[rows, own] = np.inf
    b = mean_to.min(axis=1)
    s = np.where(sizes[own] > 1, (b - a) / np.maximum(np.maximum(a, b), 1e-12), 0.0)
    return float(s.mean())


def persons(summaries: list[np.ndarray], groups: list[str]) -> list[str]:
    """The references' groups where they tell persons apart (:func:`persons_known`), else
    persons inferred from the summaries, one label per reference; the groups as given when
    there are too few references (fewer than ``3 * MIN_REPS``) for three persons."""
    n = len(summaries)
    if persons_known(groups) or n < 3 * MIN_REPS:
        return list(groups)
    x = np.array(summaries, dtype=np.float64)
    with np.errstate(all="ignore"):
        fill = np.nan_to_num(np.nanmean(x, axis=0))
        x = np.where(np.isfinite(x), x, fill)
        spread = x.std(axis=0)
    varies = spread > 1e-9
    if not varies.any():
        return list(groups)
    z = (x[:, varies] - x[:, varies].mean(axis=0)) / spread[varies]
    condensed = pdist(z)
    tree = linkage(condensed, "ward")
    distances = squareform(condensed)
    candidates = [fcluster(tree, k, "maxclust") for k in range(3, n // MIN_REPS + 1)]
    best = max(candidates, key=lambda labels: silhouette(distances, labels))
    return [f"inferred person {label}" for label in best]
