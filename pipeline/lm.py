"""Levenberg–Marquardt with Nielsen's damping update, as Li et al. state it (paper §3).

Minimises F(x) = ½‖f(x)‖². The problem supplies F at a trial point and the normal
equations A = JᵀJ, g = Jᵀf at an accepted one, so a caller that can form JᵀJ cheaply (the
fusion energy is a weighted sum of squared point residuals) never builds the stacked J.

    μ0 = τ·max(aii); solve (A + μI)h = −g;
    stop when ‖g‖∞ ≤ ε1, or ‖h‖ ≤ ε2(‖x‖ + ε2), or k > Kmax;
    ρ = (F(x) − F(x + h)) / (½ hᵀ(μh − g));
    ρ > 0: accept, μ ← μ·max(1/3, 1 − (2ρ − 1)³), ν ← 2;  else μ ← μ·ν, ν ← 2ν.

Defaults are the paper's: τ = 1e-6, ε1 = ε2 = 1e-12, Kmax = 100, ν0 = 2 (Madsen, Nielsen &
Tingleff, *Methods for Non-linear Least Squares Problems*, 2004, Algorithm 3.16).

This loop takes any problem as two callables. The per-frame fusion runs the same algorithm
compiled together with its energy (:meth:`pipeline.energy.FrameEnergy.solve`, in
:mod:`pipeline.kernels`), where a Python loop's call overhead would be most of the time;
this one is its reference (``tests/pipeline/test_kernels.py`` checks they take the same
steps).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg.lapack import dposv


@dataclass(frozen=True)
class LMSettings:
    tau: float = 1e-6
    eps1: float = 1e-12
    eps2: float = 1e-12
    k_max: int = 100


@dataclass(frozen=True)
class LMResult:
    x: np.ndarray
    cost: float  # F(x) = ½‖f(x)‖² at the solution
    iterations: int
    evaluations: int
    reason: str  # "gradient", "step", "iterations"


Evaluate = Callable[[np.ndarray], tuple[float, Any]]
"""x → (F(x), state); the state is handed to ``normal`` if x is accepted."""
Normal = Callable[[np.ndarray, Any], tuple[np.ndarray, np.ndarray]]
"""(x, state) → (A = JᵀJ, g = Jᵀf)."""


def levenberg_marquardt(
    evaluate: Evaluate, normal: Normal, x0: np.ndarray, settings: LMSettings = LMSettings()
) -> LMResult:
    """Minimise ½‖f‖² from ``x0`` (see the module docstring for the algorithm)."""
    x = np.array(x0, dtype=np.float64)
    cost, state = evaluate(x)
    a, g = normal(x, state)
    evaluations, k, nu = 1, 0, 2.0
    mu = settings.tau * float(np.max(np.diag(a)))
    if np.max(np.abs(g)) <= settings.eps1:
        return LMResult(x, cost, 0, evaluations, "gradient")
    eye = np.eye(len(x))
    while k < settings.k_max:
        k += 1
        # A + μI is symmetric positive definite for μ > 0: a Cholesky solve (LAPACK dposv,
        # no input checks) is the cheapest exact solve, and a failure means "raise μ"
        _, h, info = dposv(a + mu * eye, -g)
        if info != 0 or not np.isfinite(h).all():
            mu, nu = mu * nu, nu * 2
            continue
        if math.sqrt(h @ h) <= settings.eps2 * (math.sqrt(x @ x) + settings.eps2):
            return LMResult(x, cost, k, evaluations, "step")
        x_new = x + h
        cost_new, state_new = evaluate(x_new)
        evaluations += 1
        predicted = 0.5 * float(h @ (mu * h - g))
        rho = (cost - cost_new) / predicted if predicted > 0 else -1.0
        if rho > 0 and np.isfinite(cost_new):
            x, cost, state = x_new, cost_new, state_new
            a, g = normal(x, state)
            if np.max(np.abs(g)) <= settings.eps1:
                return LMResult(x, cost, k, evaluations, "gradient")
            mu *= max(1 / 3, 1 - (2 * rho - 1) ** 3)
            nu = 2.0
        else:
            mu, nu = mu * nu, nu * 2
    return LMResult(x, cost, k, evaluations, "iterations")
