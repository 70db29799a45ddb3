"""Compiled (numba) inner loop of the fusion: FK, point Jacobian, energy, normal equations
and the paper's LM over them.

WHY compiled: a frame's problem is tiny (15 joints, ≤ 44 unknowns, ~18 LM iterations), so
as numpy it is dozens of small calls per iteration and the time is call overhead, not
arithmetic. Here one LM solve is one call.

- FK walks the tree in joint order (every parent has a lower index than its children):
  F_j = F_parent·Rz(γ)·Ry(β)·Rx(α), P_j = P_parent + F_j·rest_j·L_j.
- The point Jacobian (45 × n): an angle about world axis a at pivot p moves every joint j
  below it by a × (P_j − p); the axes of Rz·Ry·Rx are F·Rz·Ry·e_x, F·Rz·e_y, F·e_z with F
  the parent's frame (the root turns about the world's axes); a bone length moves its
  subtree along the bone's world direction F_j·rest_j.
- A = Jpᵀ·diag(d)·Jp is summed joint by joint over only the columns that move that joint
  (the root's six, its ancestors' angles and lengths: at most 18 of 44), so the sparse tree
  structure is used instead of a dense 45 × 44 product.
- :func:`solve` is :func:`pipeline.lm.levenberg_marquardt` (Nielsen damping, the paper's
  settings and stopping rules) calling these kernels inside the compiled loop, with a
  Cholesky solve of (A + μI)h = −g; a failed factorisation or a non-finite step raises μ
  exactly as a failed ``dposv`` does there.

Compiled with ``cache=True`` (:func:`pipeline.jit.cached_jit`), so only the first run
after an install pays the compile (~7 s on one core; loading it back ~0.3 s).
:func:`warm_up` does either when a ``Kinematics`` (so a ``Fuser``) is built.
"""

from __future__ import annotations

import math

import numpy as np

from pipeline.jit import cached_jit

N_JOINTS = 15
GRADIENT, STEP, ITERATIONS = 0, 1, 2  # :func:`solve`'s stopping reasons


@cached_jit
def _rotation(ax: float, ay: float, az: float, out: np.ndarray) -> None:
    """Rz(az)·Ry(ay)·Rx(ax) into ``out`` (3, 3), as :func:`pipeline.rotations.euler_zyx_matrix`."""
    cx, cy, cz = math.cos(ax), math.cos(ay), math.cos(az)
    sx, sy, sz = math.sin(ax), math.sin(ay), math.sin(az)
    out[0, 0] = cz * cy
    out[0, 1] = cz * sy * sx - sz * cx
    out[0, 2] = cz * sy * cx + sz * sx
    out[1, 0] = sz * cy
    out[1, 1] = sz * sy * sx + cz * cx
    out[1, 2] = sz * sy * cx - cz * sx
    out[2, 0] = -sy
    out[2, 1] = cy * sx
    out[2, 2] = cy * cx


@cached_jit
def forward(theta, angle_index, parents, lengths, rest, positions, frames, angles) -> None:
    """FK for θ into ``positions`` (15, 3), ``frames`` (15, 3, 3), ``angles`` (15, 3)."""
    for j in range(angles.shape[0]):
        angles[j, 0] = angles[j, 1] = angles[j, 2] = 0.0
    angles[0, 0], angles[0, 1], angles[0, 2] = theta[3], theta[4], theta[5]
    for k in range(angle_index.shape[0]):
        angles[angle_index[k, 0], angle_index[k, 1]] = theta[6 + k]
    rot = np.empty((3, 3))
    _rotation(angles[0, 0], angles[0, 1], angles[0, 2], frames[0])
    positions[0, 0], positions[0, 1], positions[0, 2] = theta[0], theta[1], theta[2]
    for j in range(1, parents.shape[0]):
        p = parents[j]
        _rotation(angles[j, 0], angles[j, 1], angles[j, 2], rot)
        for r in range(3):
            for c in range(3):
                frames[j, r, c] = (
                    frames[p, r, 0] * rot[0, c]
                    + frames[p, r, 1] * rot[1, c]
                    + frames[p, r, 2] * rot[2, c]
                )
        b0, b1, b2 = rest[j, 0] * lengths[j], rest[j, 1] * lengths[j], rest[j, 2] * lengths[j]
        for r in range(3):
            positions[j, r] = positions[p, r] + (
                frames[j, r, 0] * b0 + frames[j, r, 1] * b1 + frames[j, r, 2] * b2
            )


@cached_jit
def point_jacobian(
    positions, frames, angles, angle_index, parents, subtree, rest, with_lengths
) -> np.ndarray:
    """∂positions/∂θ (45, n) [+ 14 bone-length columns when ``with_lengths``]."""
    n_joints = positions.shape[0]
    n_theta = 6 + angle_index.shape[0]
    jac = np.zeros((3 * n_joints, n_theta + (n_joints - 1 if with_lengths else 0)))
    for j in range(n_joints):
        for c in range(3):
            jac[3 * j + c, c] = 1.0
    axis = np.empty(3)
    for col in range(3, n_theta):
        if col < 6:
            bone, turn = 0, col - 3
        else:
            bone, turn = angle_index[col - 6, 0], angle_index[col - 6, 1]
        p = parents[bone] if bone > 0 else 0
        cz, sz = math.cos(angles[bone, 2]), math.sin(angles[bone, 2])
        cy, sy = math.cos(angles[bone, 1]), math.sin(angles[bone, 1])
        for r in range(3):
            if bone == 0:  # the root turns about world axes at its own position
                ex, ey, ez = 1.0 * (r == 0), 1.0 * (r == 1), 1.0 * (r == 2)
            else:
                ex, ey, ez = frames[p, r, 0], frames[p, r, 1], frames[p, r, 2]
            if turn == 0:
                axis[r] = (ex * cz + ey * sz) * cy - ez * sy
            elif turn == 1:
                axis[r] = ey * cz - ex * sz
            else:
                axis[r] = ez
        for j in range(1, n_joints):
            if subtree[bone, j]:
                d0 = positions[j, 0] - positions[p, 0]
                d1 = positions[j, 1] - positions[p, 1]
                d2 = positions[j, 2] - positions[p, 2]
                jac[3 * j, col] = axis[1] * d2 - axis[2] * d1
                jac[3 * j + 1, col] = axis[2] * d0 - axis[0] * d2
                jac[3 * j + 2, col] = axis[0] * d1 - axis[1] * d0
    if with_lengths:
        for bone in range(1, n_joints):
            col = n_theta + bone - 1
            for r in range(3):
                direction = (
                    frames[bone, r, 0] * rest[bone, 0]
                    + frames[bone, r, 1] * rest[bone, 1]
                    + frames[bone, r, 2] * rest[bone, 2]
                )
                for j in range(n_joints):
                    if subtree[bone, j]:
                        jac[3 * j + r, col] = direction
    return jac


# ---- the fusion energy (pipeline.energy.FrameEnergy) ----------------------------------
# Every energy kernel takes the problem as the same trailing arguments, in this order:
#   n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
#   observed (S, 15, 3), weights (S, 15), previous, before (15, 3), has_previous,
#   has_before, w_vel = ωS/t², w_acc = ωD/t⁴, s_vel = √ωS/t, s_acc = √ωD/t²,
#   diag (45,) = diag(d) of Jpᵀ·diag(d)·Jp, prior_diag, prior_sqrt, prior_center (n,)


@cached_jit
def _lengths_of(x, n_theta, body_lengths, fit_lengths, lengths) -> None:
    """The lengths FK uses: the fitted ones at the end of x, else the body's."""
    lengths[0] = 0.0 if fit_lengths else body_lengths[0]
    for b in range(1, lengths.shape[0]):
        lengths[b] = x[n_theta + b - 1] if fit_lengths else body_lengths[b]


@cached_jit
def energy_cost(
    x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
    observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
    s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
    positions, frames, angles, lengths,
) -> float:  # fmt: skip
    """F(x) = ½E; FK lands in the buffers, for :func:`energy_normal` if x is accepted."""
    _lengths_of(x, n_theta, body_lengths, fit_lengths, lengths)
    forward(x, angle_index, parents, lengths, rest, positions, frames, angles)
    cost = 0.0
    for s in range(observed.shape[0]):
        for j in range(N_JOINTS):
            w = weights[s, j]
            for c in range(3):
                d = positions[j, c] - observed[s, j, c]
                cost += w * d * d
    if has_previous:
        velocity = 0.0
        for j in range(N_JOINTS):
            for c in range(3):
                d = positions[j, c] - previous[j, c]
                velocity += d * d
        cost += w_vel * velocity
        if has_before:
            accel = 0.0
            for j in range(N_JOINTS):
                d = positions[j, 2] - 2 * previous[j, 2] + before[j, 2]
                accel += d * d
            cost += w_acc * accel
    for i in range(x.shape[0]):
        r = prior_sqrt[i] * (x[i] - prior_center[i])
        cost += r * r
    return 0.5 * cost


@cached_jit
def energy_normal(
    x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
    observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
    s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
    positions, frames, angles, a, g,
) -> None:  # fmt: skip
    """A = JᵀJ and g = Jᵀf into ``a``, ``g`` at the pose :func:`energy_cost` left."""
    n = x.shape[0]
    jac = point_jacobian(positions, frames, angles, angle_index, parents, subtree, rest,
                         fit_lengths)  # fmt: skip
    residual = np.zeros(3 * N_JOINTS)  # Σ_terms weight · (point residual), per coordinate
    for j in range(N_JOINTS):
        for c in range(3):
            r = 0.0
            for s in range(observed.shape[0]):
                r += weights[s, j] * (positions[j, c] - observed[s, j, c])
            if has_previous:
                r += w_vel * (positions[j, c] - previous[j, c])
                if has_before and c == 2:
                    r += w_acc * (positions[j, 2] - 2 * previous[j, 2] + before[j, 2])
            residual[3 * j + c] = r
    for i in range(n):
        for k in range(n):
            a[i, k] = 0.0
        g[i] = prior_sqrt[i] * (prior_sqrt[i] * (x[i] - prior_center[i]))
        a[i, i] = prior_diag[i]
    columns = np.empty(n, dtype=np.int64)
    for j in range(N_JOINTS):
        rows = jac[3 * j : 3 * j + 3]
        m = 0
        for col in range(n):  # the columns that move joint j (the tree's sparsity)
            if rows[0, col] != 0.0 or rows[1, col] != 0.0 or rows[2, col] != 0.0:
                columns[m] = col
                m += 1
        d0, d1, d2 = diag[3 * j], diag[3 * j + 1], diag[3 * j + 2]
        r0, r1, r2 = residual[3 * j], residual[3 * j + 1], residual[3 * j + 2]
        for u in range(m):
            p = columns[u]
            e0, e1, e2 = d0 * rows[0, p], d1 * rows[1, p], d2 * rows[2, p]
            g[p] += rows[0, p] * r0 + rows[1, p] * r1 + rows[2, p] * r2
            for v in range(u, m):
                q = columns[v]
                a[p, q] += e0 * rows[0, q] + e1 * rows[1, q] + e2 * rows[2, q]
    for p in range(n):
        for q in range(p + 1, n):
            a[q, p] = a[p, q]


@cached_jit
def _posed(x, n_theta, angle_index, parents, body_lengths, rest, fit_lengths):
    """FK of x into fresh buffers: (positions, frames, angles), for the reference solvers'
    residuals and Jacobian (the LM loop reuses its own buffers instead)."""
    positions, frames = np.empty((N_JOINTS, 3)), np.empty((N_JOINTS, 3, 3))
    angles, lengths = np.empty((N_JOINTS, 3)), np.empty(N_JOINTS)
    _lengths_of(x, n_theta, body_lengths, fit_lengths, lengths)
    forward(x, angle_index, parents, lengths, rest, positions, frames, angles)
    return positions, frames, angles


@cached_jit
def residuals(
    x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
    observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
    s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
) -> np.ndarray:  # fmt: skip
    """The stacked residual vector f with F = ½‖f‖² (for reference solvers)."""
    positions, _, _ = _posed(x, n_theta, angle_index, parents, body_lengths, rest, fit_lengths)
    n_sources = observed.shape[0]
    rows = 3 * N_JOINTS * (n_sources + has_previous) + N_JOINTS * (has_previous and has_before)
    out = np.empty(rows + x.shape[0])
    k = 0
    for s in range(n_sources):
        for j in range(N_JOINTS):
            w = math.sqrt(weights[s, j])
            for c in range(3):
                out[k] = w * (positions[j, c] - observed[s, j, c])
                k += 1
    if has_previous:
        for j in range(N_JOINTS):
            for c in range(3):
                out[k] = s_vel * (positions[j, c] - previous[j, c])
                k += 1
        if has_before:
            for j in range(N_JOINTS):
                out[k] = s_acc * (positions[j, 2] - 2 * previous[j, 2] + before[j, 2])
                k += 1
    for i in range(x.shape[0]):
        out[k + i] = prior_sqrt[i] * (x[i] - prior_center[i])
    return out


@cached_jit
def _scaled_row(jac, row, scale, out, k) -> None:
    for col in range(jac.shape[1]):
        out[k, col] = scale * jac[row, col]


@cached_jit
def stacked_jacobian(
    x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
    observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
    s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
) -> np.ndarray:  # fmt: skip
    """∂f/∂x of :func:`residuals`."""
    positions, frames, angles = _posed(
        x, n_theta, angle_index, parents, body_lengths, rest, fit_lengths
    )
    jac = point_jacobian(positions, frames, angles, angle_index, parents, subtree, rest,
                         fit_lengths)  # fmt: skip
    n, n_sources = x.shape[0], observed.shape[0]
    rows = 3 * N_JOINTS * (n_sources + has_previous) + N_JOINTS * (has_previous and has_before)
    out = np.zeros((rows + n, n))
    k = 0
    for s in range(n_sources):
        for j in range(N_JOINTS):
            w = math.sqrt(weights[s, j])
            for c in range(3):
                _scaled_row(jac, 3 * j + c, w, out, k)
                k += 1
    if has_previous:
        for i in range(3 * N_JOINTS):
            _scaled_row(jac, i, s_vel, out, k)
            k += 1
        if has_before:
            for j in range(N_JOINTS):
                _scaled_row(jac, 3 * j + 2, s_acc, out, k)
                k += 1
    for i in range(n):
        out[k + i, i] = prior_sqrt[i]
    return out


# ---- Levenberg–Marquardt over the energy -----------------------------------------------


@cached_jit
def _cholesky_solve(m, rhs, h) -> bool:
    """Solve m·h = rhs for symmetric m by Cholesky, in place in ``m`` (lower triangle);
    False if m is not positive definite (a non-positive or NaN pivot, as LAPACK's) or h
    is not finite."""
    n = m.shape[0]
    for j in range(n):
        s = m[j, j]
        for k in range(j):
            s -= m[j, k] * m[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        m[j, j] = d
        for i in range(j + 1, n):
            t = m[i, j]
            for k in range(j):
                t -= m[i, k] * m[j, k]
            m[i, j] = t / d
    for i in range(n):  # L·y = rhs
        t = rhs[i]
        for k in range(i):
            t -= m[i, k] * h[k]
        h[i] = t / m[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ·h = y
        t = h[i]
        for k in range(i + 1, n):
            t -= m[k, i] * h[k]
        h[i] = t / m[i, i]
        if not math.isfinite(h[i]):
            return False
    return True


@cached_jit
def _dot(u, v) -> float:
    total = 0.0
    for i in range(u.shape[0]):
        total += u[i] * v[i]
    return total


@cached_jit
def _max_abs(u) -> float:
    """‖u‖∞, NaN if any entry is (as ``np.max(np.abs(u))``)."""
    top = 0.0
    for i in range(u.shape[0]):
        if math.isnan(u[i]):
            return math.nan
        top = max(top, abs(u[i]))
    return top


@cached_jit
def solve(
    x0, tau, eps1, eps2, k_max,
    n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
    observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
    s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
):  # fmt: skip
    """Minimise the energy from ``x0``: (x, F(x), iterations, evaluations, reason)."""
    n = x0.shape[0]
    x, x_new, h, minus_g = x0.copy(), np.empty(n), np.empty(n), np.empty(n)
    a, g, m = np.empty((n, n)), np.empty(n), np.empty((n, n))
    positions, frames = np.empty((N_JOINTS, 3)), np.empty((N_JOINTS, 3, 3))
    angles, lengths = np.empty((N_JOINTS, 3)), np.empty(N_JOINTS)
    trial_positions, trial_frames = np.empty((N_JOINTS, 3)), np.empty((N_JOINTS, 3, 3))
    trial_angles = np.empty((N_JOINTS, 3))
    cost = energy_cost(
        x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
        observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
        s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
        positions, frames, angles, lengths,
    )  # fmt: skip
    energy_normal(
        x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
        observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
        s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
        positions, frames, angles, a, g,
    )  # fmt: skip
    evaluations, k, nu = 1, 0, 2.0
    mu = a[0, 0]
    for i in range(1, n):
        mu = max(mu, a[i, i])
    mu *= tau
    if _max_abs(g) <= eps1:
        return x, cost, 0, evaluations, GRADIENT
    while k < k_max:
        k += 1
        for i in range(n):
            for c in range(n):
                m[i, c] = a[i, c]
            m[i, i] += mu
            minus_g[i] = -g[i]
        if not _cholesky_solve(m, minus_g, h):
            mu, nu = mu * nu, nu * 2
            continue
        if math.sqrt(_dot(h, h)) <= eps2 * (math.sqrt(_dot(x, x)) + eps2):
            return x, cost, k, evaluations, STEP
        predicted = 0.0
        for i in range(n):
            x_new[i] = x[i] + h[i]
            predicted += h[i] * (mu * h[i] - g[i])
        predicted *= 0.5
        cost_new = energy_cost(
            x_new, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
            observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
            s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
            trial_positions, trial_frames, trial_angles, lengths,
        )  # fmt: skip
        evaluations += 1
        rho = (cost - cost_new) / predicted if predicted > 0 else -1.0
        if rho > 0 and math.isfinite(cost_new):
            x, x_new = x_new, x
            cost = cost_new
            positions, trial_positions = trial_positions, positions
            frames, trial_frames = trial_frames, frames
            angles, trial_angles = trial_angles, angles
            energy_normal(
                x, n_theta, angle_index, parents, subtree, body_lengths, rest, fit_lengths,
                observed, weights, previous, before, has_previous, has_before, w_vel, w_acc,
                s_vel, s_acc, diag, prior_diag, prior_sqrt, prior_center,
                positions, frames, angles, a, g,
            )  # fmt: skip
            if _max_abs(g) <= eps1:
                return x, cost, k, evaluations, GRADIENT
            mu *= max(1 / 3, 1 - (2 * rho - 1) ** 3)
            nu = 2.0
        else:
            mu, nu = mu * nu, nu * 2
    return x, cost, k, evaluations, ITERATIONS


_warm = False


def warm_up(angle_index: np.ndarray, parents: np.ndarray, subtree: np.ndarray) -> None:
    """Compile (or load from the cache) :func:`solve` and :func:`forward` once per process
    on a trivial problem of the fusion's argument types. WHY: called when a ``Fuser`` is
    built, the one-off cost lands before a live worker's first frame, where a long silence
    would be taken for a hung worker."""
    global _warm
    if _warm:
        return
    n_theta = 6 + angle_index.shape[0]
    n = n_theta + N_JOINTS - 1
    zeros, weights = np.zeros((N_JOINTS, 3)), np.ones((1, N_JOINTS))
    rest, lengths = np.ones((N_JOINTS, 3)), np.ones(N_JOINTS)
    solve(
        np.ones(n), 1e-6, 1e-12, 1e-12, 100,
        n_theta, angle_index, parents, subtree, lengths, rest, True,
        zeros[None], weights, zeros, zeros, True, True, 1.0, 1.0,
        1.0, 1.0, np.ones(3 * N_JOINTS), np.zeros(n), np.zeros(n), np.zeros(n),
    )  # fmt: skip
    forward(np.zeros(n_theta), angle_index, parents, lengths, rest, zeros.copy(),
            np.zeros((N_JOINTS, 3, 3)), zeros.copy())  # fmt: skip
    _warm = True
