"""The compiled fusion kernels against the reference forms they replace: the generic LM loop
(pipeline.lm) on the energy's evaluate/normal, the stacked residual Jacobian, numpy's
solves and the rotation convention."""

import numpy as np
import pytest

from pipeline import kernels
from pipeline.energy import FrameEnergy
from pipeline.kinematics import PARENT_ARRAY, BodyModel, Kinematics
from pipeline.lm import LMSettings, levenberg_marquardt
from pipeline.rotations import euler_zyx_matrix

# (sources, has previous frame, has the one before, fit lengths, priors)
LAYOUTS = [
    (2, True, True, True, True),
    (2, True, True, False, True),
    (1, True, False, False, True),
    (1, False, False, True, False),
    (2, False, False, False, False),
]


def _energy(layout, seed: int) -> tuple[FrameEnergy, np.ndarray]:
    sources, previous, before, fit_lengths, priors = layout
    kin, body = Kinematics(), BodyModel.average(1.6 + seed / 50)
    rng = np.random.default_rng(seed)
    theta = rng.normal(scale=0.4, size=kin.n_params)
    theta[:3] = (0.1, -0.1, 2.5)
    p = kin.forward(theta, body).positions
    observed = np.stack([p + rng.normal(scale=0.02, size=p.shape) for _ in range(sources)])
    observed[0, 4] = np.nan  # a missing joint: its weight must not matter
    weights = rng.uniform(0.2, 1, (sources, 15))
    energy = FrameEnergy(
        kin, body, observed, weights, p + 0.01 if previous else None,
        p - 0.01 if before else None, 1 / 30, 1e-4, 1e-8, fit_lengths=fit_lengths,
        w_theta=1e-2 if priors else 0.0, theta_prior=theta if priors else None,
        w_length=200.0 if priors else 0.0,
        length_prior=body.lengths * 1.05 if priors and fit_lengths else None,
    )  # fmt: skip
    start = energy.pack(theta) + rng.normal(scale=0.05, size=len(energy.pack(theta)))
    return energy, start


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("k_max", [1, 2, 4])
def test_compiled_lm_takes_the_reference_loops_steps(layout, k_max):
    """Before rounding noise can matter, every iterate is the reference loop's."""
    energy, start = _energy(layout, seed=k_max)
    settings = LMSettings(k_max=k_max)
    ours = energy.solve(start, settings)
    reference = levenberg_marquardt(energy.evaluate, energy.normal, start, settings)
    np.testing.assert_allclose(ours.x, reference.x, rtol=0, atol=1e-11)
    assert ours.cost == pytest.approx(reference.cost, rel=1e-12)
    assert (ours.iterations, ours.evaluations, ours.reason) == (
        reference.iterations,
        reference.evaluations,
        reference.reason,
    )


@pytest.mark.parametrize("layout", LAYOUTS)
def test_compiled_lm_reaches_the_reference_minimum(layout):
    """With ε = 1e-12 the last iterations chase rounding noise (either loop may stop by the
    step rule or run to Kmax), so the two agree on the minimum, not on the count."""
    energy, start = _energy(layout, seed=7)
    ours = energy.solve(start)
    reference = levenberg_marquardt(energy.evaluate, energy.normal, start)
    assert ours.cost == pytest.approx(reference.cost, rel=1e-10)
    np.testing.assert_allclose(ours.x, reference.x, rtol=0, atol=1e-6)
    g_start = energy.normal(start, energy.evaluate(start)[1])[1]
    g_end = energy.normal(ours.x, energy.evaluate(ours.x)[1])[1]
    assert np.abs(g_end).max() < 1e-2 * np.abs(g_start).max()


def test_compiled_lm_finds_a_pose_the_points_fully_determine():
    kin, body = Kinematics(), BodyModel.average()
    theta = np.random.default_rng(3).normal(scale=0.5, size=kin.n_params)
    theta[:3] = (0.0, 0.2, 3.0)
    truth = kin.forward(theta, body).positions
    energy = FrameEnergy(kin, body, truth[None], np.ones((1, 15)), None, None, 1 / 30, 0, 0)
    result = energy.solve(theta + 0.05)
    assert result.cost < 1e-20
    np.testing.assert_allclose(kin.forward(result.x, body).positions, truth, atol=1e-10)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_normal_equations_are_those_of_the_stacked_residuals(layout):
    """A = JᵀJ and g = Jᵀf for every layout of terms (the sparse sum over joints)."""
    energy, x = _energy(layout, seed=11)
    cost, state = energy.evaluate(x)
    a, g = energy.normal(x, state)
    f, jac = energy.residuals(x), energy.jacobian(x)
    assert jac.shape == (len(f), len(x))
    assert cost == pytest.approx(0.5 * f @ f, rel=1e-13)
    np.testing.assert_allclose(a, jac.T @ jac, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(g, jac.T @ f, rtol=1e-12, atol=1e-9)
    numeric = np.array(
        [(energy.residuals(x + d) - energy.residuals(x - d)) / 2e-6 for d in np.eye(len(x)) * 1e-6]
    ).T
    np.testing.assert_allclose(jac, numeric, atol=1e-6)


def test_cholesky_solve_matches_numpy_and_refuses_indefinite_matrices():
    rng = np.random.default_rng(0)
    m = rng.normal(size=(44, 44))
    spd = m @ m.T + np.eye(44)
    rhs, h = rng.normal(size=44), np.empty(44)
    assert kernels._cholesky_solve(spd.copy(), rhs, h)
    np.testing.assert_allclose(h, np.linalg.solve(spd, rhs), rtol=1e-10)
    indefinite = spd - 2 * np.abs(np.linalg.eigvalsh(spd)).min() * np.eye(44) * 1e3
    assert not kernels._cholesky_solve(indefinite, rhs, h)
    assert not kernels._cholesky_solve(np.zeros((3, 3)), np.ones(3), np.empty(3))


def test_fk_frames_chain_the_papers_rotations():
    """F_j = F_parent·Rz(γ)·Ry(β)·Rx(α), the convention of pipeline.rotations."""
    kin, body = Kinematics(), BodyModel.average()
    theta = np.random.default_rng(5).normal(size=kin.n_params)
    pose = kin.forward(theta, body)
    rot = euler_zyx_matrix(kin.angles(theta))
    np.testing.assert_allclose(pose.frames[0], rot[0], atol=1e-15)
    for j in range(1, 15):
        np.testing.assert_allclose(
            pose.frames[j], pose.frames[PARENT_ARRAY[j]] @ rot[j], atol=1e-14
        )
        bone = pose.frames[j] @ body.rest[j] * body.lengths[j]
        np.testing.assert_allclose(pose.positions[j], pose.positions[PARENT_ARRAY[j]] + bone,
                                   atol=1e-14)  # fmt: skip
