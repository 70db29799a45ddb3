"""L2-regularised logistic regression, class-balanced, by Newton's method (numpy only).

INPUT: rows X (n, d) already standardised, labels y (n,) bool, the ridge strength λ.
OUTPUT: weights (d,) and intercept: P(y) = σ(X·w + b).

Why this and not scikit-learn: the coach needs one small binary classifier per exercise,
refitted whenever the template library changes (tens of rows, ~100 columns); Newton's
method on the penalised log-likelihood converges in a few iterations of a d × d solve, so a
dependency is not worth it. Each class weighs half in total whatever its count, because
the share of error examples in a library says nothing about how often people make them.
The intercept is not penalised.
"""

from __future__ import annotations

import numpy as np

ITERATIONS = 50
TOLERANCE = 1e-8


def fit_logistic(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, float]:
    """(w, b) minimising Σ_i c_i log(1 + exp(−s_i (x_i·w + b))) + λ/2 ‖w‖², s_i = ±1,
    with class weights c_i = 1 / (2 · count of i's class)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    n, d = x.shape
    if y.all() or not y.any():
        raise ValueError("fit_logistic needs rows of both classes")
    c = np.where(y, 0.5 / y.sum(), 0.5 / (~y).sum())
    design = np.hstack([x, np.ones((n, 1))])
    ridge = np.full(d + 1, lam)
    ridge[-1] = 0.0
    theta = np.zeros(d + 1)
    target = y.astype(np.float64)
    for _ in range(ITERATIONS):
        p = 1.0 / (1.0 + np.exp(-np.clip(design @ theta, -50.0, 50.0)))
        grad = design.T @ (c * (p - target)) + ridge * theta
        hess = (design * (c * p * (1.0 - p))[:, None]).T @ design + np.diag(ridge + 1e-9)
        step = np.linalg.solve(hess, grad)
        theta -= step
        if np.max(np.abs(step)) < TOLERANCE:
            break
    return theta[:-1], float(theta[-1])


def probability(x: np.ndarray, w: np.ndarray, b: float) -> np.ndarray:
    """P(y) for rows (n, d) or one row (d,)."""
    return 1.0 / (1.0 + np.exp(-np.clip(np.asarray(x) @ w + b, -50.0, 50.0)))
