import numpy as np
import pytest

from pipeline.fusion_calibration import calibrate_coefficients
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession


def test_the_paper_procedure_returns_normalised_positive_coefficients():
    truth = SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=1)).truth
    found = calibrate_coefficients([truth], n_samples=4, rounds=1, grid=np.logspace(-4, 2, 4))
    assert found.w_ik == 1.0 and found.w_s > 0 and found.w_d > 0


def test_too_short_sequences_are_refused():
    with pytest.raises(ValueError, match="13 frames"):
        calibrate_coefficients([np.zeros((5, 15, 3))])
