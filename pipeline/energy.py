"""The fusion energy E = ωIK·EIK + ωS·ES + ωD·ED of one frame (paper §3), for LM.

INPUT: observed kinefit15 skeletons with per-joint weights (which carry ωIK, confidence and
robustness), the two previous fused frames, the frame interval, the body model.
OUTPUT: F(x) = ½E at a parameter vector and the normal equations A = JᵀJ, g = Jᵀf.

- EIK = Σ_sources Σ_joints w_sj ‖P_j(θ) − O_sj‖² — fitted against *both* observed
  skeletons, each joint weighted by its confidence (the paper's future work);
- ES = ‖(P^n − P^(n−1)) / t‖² — velocity;
- ED = ‖[(P^n − 2P^(n−1) + P^(n−2)) / t²]_z‖² — acceleration along depth, the axis where
  RGB-D noise is worst.
- priors: √ωθ·(θ − θ_prior) over the bone angles (ωθ per angle), √ωL·(L − L_prior) over
  fitted lengths.
All terms are weighted squared point residuals, so JᵀJ = Jpᵀ·diag(d)·Jp with Jp the
(45 × n) point Jacobian: the stacked residual Jacobian is never built in the LM loop.
Every method is one call into the compiled kernels (:mod:`pipeline.kernels`); ``solve``
runs the whole LM there. ``residuals``/``jacobian`` give the stacked form, from the same
kernels, for reference solvers (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline import kernels
from pipeline.kinematics import N_JOINTS, PARENT_ARRAY, SUBTREE, BodyModel, Kinematics
from pipeline.lm import LMResult, LMSettings

DOUBLE_MAX = np.finfo(np.float64).max


@dataclass
class FrameEnergy:
    """One frame's fusion problem. ``weights`` (S, 15) already include ωIK."""

    kinematics: Kinematics
    body: BodyModel
    observed: np.ndarray  # (S, 15, 3), NaN where missing (its weight is then 0)
    weights: np.ndarray  # (S, 15)
    previous: np.ndarray | None  # (15, 3) fused frame n−1
    before: np.ndarray | None  # (15, 3) fused frame n−2
    dt: float
    w_s: float
    w_d: float
    fit_lengths: bool = False
    w_theta: float | np.ndarray = 0.0  # ties the bone angles to ``theta_prior`` (rad⁻²),
    # one for all or one per parameter (n_params,)
    theta_prior: np.ndarray | None = None
    w_length: float = 0.0  # ties fitted bone lengths to ``length_prior`` (m⁻²)
    length_prior: np.ndarray | None = None  # (15,) by child joint

    def __post_init__(self) -> None:
        # np.nan_to_num's values (NaN → 0, ±inf → the largest floats) in a fifth of its time
        observed = np.asarray(self.observed, dtype=np.float64)
        observed = np.clip(np.where(np.isnan(observed), 0.0, observed), -DOUBLE_MAX, DOUBLE_MAX)
        self.observed = np.ascontiguousarray(observed)
        self.weights = np.ascontiguousarray(
            np.where(np.isfinite(self.weights), self.weights, 0.0), dtype=np.float64
        )
        kin, n_theta = self.kinematics, self.kinematics.n_params
        n = n_theta + (len(self.body.lengths) - 1 if self.fit_lengths else 0)
        diag = np.repeat(self.weights.sum(axis=0), 3)
        prior_diag, prior_center = np.zeros(n), np.zeros(n)
        w_theta = np.broadcast_to(np.asarray(self.w_theta, dtype=np.float64), n_theta)
        if self.theta_prior is not None and (w_theta > 0).any():
            # ties the bone angles to where they were: keeps rotations the points cannot see
            # (a straight arm's axial turn) in place, so JᵀJ is never singular
            prior_diag[6:n_theta] = w_theta[6:]
            prior_center[6:n_theta] = self.theta_prior[6:n_theta]
        if self.fit_lengths and self.length_prior is not None and self.w_length > 0:
            # keeps fitted bone lengths near the observed ones, so a frame's fit cannot trade
            # a stretched bone for a bent joint
            prior_diag[n_theta:] = self.w_length
            prior_center[n_theta:] = self.length_prior[1:]
        has_previous = self.previous is not None
        has_before = has_previous and self.before is not None
        if has_previous:
            diag += self.w_s / self.dt**2
            if has_before:
                diag[2::3] += self.w_d / self.dt**4
        zeros = np.zeros((N_JOINTS, 3))
        self._problem = (
            n_theta,
            kin.angle_index,
            PARENT_ARRAY,
            SUBTREE,
            np.ascontiguousarray(self.body.lengths, dtype=np.float64),
            np.ascontiguousarray(self.body.rest, dtype=np.float64),
            self.fit_lengths,
            self.observed,
            self.weights,
            np.ascontiguousarray(self.previous, dtype=np.float64) if has_previous else zeros,
            np.ascontiguousarray(self.before, dtype=np.float64) if has_before else zeros,
            has_previous,
            has_before,
            self.w_s / self.dt**2 if has_previous else 0.0,
            self.w_d / self.dt**4 if has_before else 0.0,
            np.sqrt(self.w_s) / self.dt if has_previous else 0.0,
            np.sqrt(self.w_d) / self.dt**2 if has_before else 0.0,
            diag,
            prior_diag,
            np.sqrt(prior_diag),
            prior_center,
        )

    def pack(self, theta: np.ndarray) -> np.ndarray:
        """The LM vector: θ, plus the 14 bone lengths when they are fitted."""
        return np.concatenate([theta, self.body.lengths[1:]]) if self.fit_lengths else theta

    def solve(self, x0: np.ndarray, settings: LMSettings | None = None) -> LMResult:
        """Minimise from ``x0`` with the compiled LM (:func:`pipeline.kernels.solve`): the
        same algorithm and settings as :func:`pipeline.lm.levenberg_marquardt` on
        :meth:`evaluate`/:meth:`normal`, in one call instead of dozens per iteration."""
        settings = settings or LMSettings()
        x, cost, iterations, evaluations, reason = kernels.solve(
            np.array(x0, dtype=np.float64),
            float(settings.tau),  # one argument type: one compiled specialisation
            float(settings.eps1),
            float(settings.eps2),
            int(settings.k_max),
            *self._problem,
        )
        return LMResult(x, cost, iterations, evaluations, _REASONS[reason])

    def evaluate(self, x: np.ndarray):
        """F(x) = ½E; the state (the pose) is what :meth:`normal` needs if x is accepted
        (the gradient is only formed then: most trial points near the end are not)."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        pose = (np.empty((N_JOINTS, 3)), np.empty((N_JOINTS, 3, 3)), np.empty((N_JOINTS, 3)))
        cost = kernels.energy_cost(x, *self._problem, *pose, np.empty(N_JOINTS))
        return cost, pose

    def normal(self, x: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        """A = JᵀJ, g = Jᵀf at an accepted x (JᵀJ from the point Jacobian, see above)."""
        n = len(x)
        a, g = np.empty((n, n)), np.empty(n)
        kernels.energy_normal(np.ascontiguousarray(x, dtype=np.float64), *self._problem,
                              *state, a, g)  # fmt: skip
        return a, g

    # stacked form, for reference solvers
    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The stacked residual vector f with F = ½‖f‖²."""
        return kernels.residuals(np.ascontiguousarray(x, dtype=np.float64), *self._problem)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂f/∂x of :meth:`residuals`."""
        return kernels.stacked_jacobian(np.ascontiguousarray(x, dtype=np.float64),
                                        *self._problem)  # fmt: skip


_REASONS = {kernels.GRADIENT: "gradient", kernels.STEP: "step", kernels.ITERATIONS: "iterations"}
