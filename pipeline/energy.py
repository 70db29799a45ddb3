"""The fusion energy E = ωIK·EIK + ωS·ES + ωD·ED of one frame (paper §3), for LM.

INPUT: observed kinefit15 skeletons with per-joint weights (which carry ωIK, confidence and
robustness), the two previous fused frames, the frame interval, the body model.
OUTPUT: F(x) = ½E at a parameter vector and the normal equations A = JᵀJ, g = Jᵀf.

- EIK = Σ_sources Σ_joints w_sj ‖P_j(θ) − O_sj‖² — fitted against *both* observed
  skeletons, each joint weighted by its confidence (the paper's future work);
- ES = ‖(P^n − P^(n−1)) / t‖² — velocity;
- ED = ‖[(P^n − 2P^(n−1) + P^(n−2)) / t²]_z‖² — acceleration along depth, the axis where
  RGB-D noise is worst.
All terms are weighted squared point residuals, so JᵀJ = Jpᵀ·diag(d)·Jp with Jp the
(45 × n) point Jacobian: the stacked residual Jacobian is never built in the LM loop.
``residuals``/``jacobian`` give the stacked form for reference solvers (scipy).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.kinematics import N_JOINTS, BodyModel, Kinematics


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
    w_theta: float = 0.0  # ties the bone angles to ``theta_prior`` (rad⁻²)
    theta_prior: np.ndarray | None = None
    w_length: float = 0.0  # ties fitted bone lengths to ``length_prior`` (m⁻²)
    length_prior: np.ndarray | None = None  # (15,) by child joint

    def __post_init__(self) -> None:
        self.observed = np.nan_to_num(self.observed)
        self.weights = np.where(np.isfinite(self.weights), self.weights, 0.0)
        self._n_theta = self.kinematics.n_params
        self._diag = np.repeat(self.weights.sum(axis=0), 3)
        n = self._n_theta + (len(self.body.lengths) - 1 if self.fit_lengths else 0)
        self._prior_diag = np.zeros(n)
        if self.theta_prior is not None and self.w_theta > 0:
            self._prior_diag[6 : self._n_theta] = self.w_theta
        if self.fit_lengths and self.length_prior is not None and self.w_length > 0:
            self._prior_diag[self._n_theta :] = self.w_length
        if self.previous is not None:
            self._diag += self.w_s / self.dt**2
            if self.before is not None:
                self._diag[2::3] += self.w_d / self.dt**4

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, BodyModel]:
        if not self.fit_lengths:
            return x, self.body
        lengths = np.concatenate([[0.0], x[self._n_theta :]])
        return x[: self._n_theta], self.body.with_lengths(lengths)

    def pack(self, theta: np.ndarray) -> np.ndarray:
        """The LM vector: θ, plus the 14 bone lengths when they are fitted."""
        return np.concatenate([theta, self.body.lengths[1:]]) if self.fit_lengths else theta

    def evaluate(self, x: np.ndarray):
        """F(x) = ½E; the state carries what :meth:`normal` needs if x is accepted (the
        gradient's residual is only formed then: most trial points near the end are not)."""
        theta, body = self._split(x)
        pose = self.kinematics.forward(theta, body)
        positions = pose.positions
        weighted = self.weights[:, :, None] * (positions[None] - self.observed)
        cost = float((weighted * (positions[None] - self.observed)).sum())
        velocity = accel = None
        if self.previous is not None:
            velocity = positions - self.previous
            cost += self.w_s * float((velocity * velocity).sum()) / self.dt**2
            if self.before is not None:
                accel = positions[:, 2] - 2 * self.previous[:, 2] + self.before[:, 2]
                cost += self.w_d * float(accel @ accel) / self.dt**4
        prior = self._prior_residual(x)
        cost += float(prior @ prior)
        return 0.5 * cost, (body, pose, weighted, velocity, accel, prior)

    def _prior_residual(self, x: np.ndarray) -> np.ndarray:
        """Regularisers, as residuals over the parameters they touch (zero elsewhere):
        √w_θ·(θ − θ_prior) over the bone angles keeps rotations the points cannot see (a
        straight arm's axial turn) where they were, so JᵀJ is never singular;
        √w_L·(L − L_prior) keeps fitted bone lengths near the observed ones, so a frame's
        fit cannot trade a stretched bone for a bent joint."""
        out = np.zeros(len(x))
        if self.theta_prior is not None and self.w_theta > 0:
            out[6 : self._n_theta] = np.sqrt(self.w_theta) * (
                x[6 : self._n_theta] - self.theta_prior[6 : self._n_theta]
            )
        if self.fit_lengths and self.length_prior is not None and self.w_length > 0:
            out[self._n_theta :] = np.sqrt(self.w_length) * (
                x[self._n_theta :] - self.length_prior[1:]
            )
        return out

    def normal(self, x: np.ndarray, state) -> tuple[np.ndarray, np.ndarray]:
        body, pose, weighted, velocity, accel, prior = state
        residual = weighted.sum(axis=0)
        if velocity is not None:
            residual += self.w_s / self.dt**2 * velocity
            if accel is not None:
                residual[:, 2] += self.w_d / self.dt**4 * accel
        jac = self.kinematics.jacobian(pose, body, with_lengths=self.fit_lengths)
        a = jac.T @ (self._diag[:, None] * jac)
        g = jac.T @ residual.reshape(-1)
        if self._prior_diag.any():
            a[np.diag_indices_from(a)] += self._prior_diag
            g += np.sqrt(self._prior_diag) * prior
        return a, g

    # stacked form, for reference solvers
    def _row_scales(self) -> list[np.ndarray]:
        scales = [np.repeat(np.sqrt(w), 3) for w in self.weights]
        if self.previous is not None:
            scales.append(np.full(N_JOINTS * 3, np.sqrt(self.w_s) / self.dt))
            if self.before is not None:
                scales.append(np.full(N_JOINTS, np.sqrt(self.w_d) / self.dt**2))
        return scales

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """The stacked residual vector f with F = ½‖f‖²."""
        theta, body = self._split(x)
        positions = self.kinematics.forward(theta, body).positions
        parts = [
            np.repeat(np.sqrt(w), 3) * (positions - o).ravel()
            for w, o in zip(self.weights, self.observed, strict=True)
        ]
        if self.previous is not None:
            parts.append(np.sqrt(self.w_s) / self.dt * (positions - self.previous).ravel())
            if self.before is not None:
                accel = positions[:, 2] - 2 * self.previous[:, 2] + self.before[:, 2]
                parts.append(np.sqrt(self.w_d) / self.dt**2 * accel)
        parts.append(self._prior_residual(x))
        return np.concatenate(parts)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """∂f/∂x of :meth:`residuals`."""
        theta, body = self._split(x)
        jac = self.kinematics.jacobian(
            self.kinematics.forward(theta, body), body, with_lengths=self.fit_lengths
        )
        scales = self._row_scales()
        blocks = [s[:, None] * jac for s in scales[: len(self.weights)]]
        if self.previous is not None:
            blocks.append(scales[len(self.weights)][:, None] * jac)
            if self.before is not None:
                blocks.append(scales[-1][:, None] * jac[2::3])
        blocks.append(np.diag(np.sqrt(self._prior_diag)))
        return np.vstack(blocks)
