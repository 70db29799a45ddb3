"""Our Levenberg–Marquardt on problems with a known minimum."""

import numpy as np
import pytest

from pipeline.lm import LMSettings, levenberg_marquardt


def _problem(residual, jacobian):
    def evaluate(x):
        f = residual(x)
        return 0.5 * float(f @ f), f

    def normal(x, f):
        j = jacobian(x)
        return j.T @ j, j.T @ f

    return evaluate, normal


def test_rosenbrock_reaches_its_minimum():
    evaluate, normal = _problem(
        lambda x: np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]]),
        lambda x: np.array([[-20 * x[0], 10.0], [-1.0, 0.0]]),
    )
    result = levenberg_marquardt(evaluate, normal, np.array([-1.2, 1.0]))
    np.testing.assert_allclose(result.x, [1.0, 1.0], atol=1e-9)
    assert result.cost < 1e-20 and result.reason in ("gradient", "step")


def test_linear_least_squares_equals_lstsq():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(30, 5)), rng.normal(size=30)
    evaluate, normal = _problem(lambda x: a @ x - b, lambda x: a)
    result = levenberg_marquardt(evaluate, normal, np.zeros(5))
    np.testing.assert_allclose(result.x, np.linalg.lstsq(a, b, rcond=None)[0], atol=1e-10)


def test_stops_at_k_max_and_reports_it():
    evaluate, normal = _problem(
        lambda x: np.array([10 * (x[1] - x[0] ** 2), 1 - x[0]]),
        lambda x: np.array([[-20 * x[0], 10.0], [-1.0, 0.0]]),
    )
    result = levenberg_marquardt(evaluate, normal, np.array([-1.2, 1.0]), LMSettings(k_max=3))
    assert result.iterations == 3 and result.reason == "iterations"


def test_starting_at_the_minimum_returns_at_once():
    evaluate, normal = _problem(lambda x: x - 2.0, lambda x: np.eye(2))
    result = levenberg_marquardt(evaluate, normal, np.array([2.0, 2.0]))
    assert result.iterations == 0 and result.cost == pytest.approx(0.0)


def test_paper_settings_are_the_defaults():
    assert LMSettings() == LMSettings(tau=1e-6, eps1=1e-12, eps2=1e-12, k_max=100)
