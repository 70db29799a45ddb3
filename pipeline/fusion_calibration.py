"""The paper's calibration of the energy coefficients ωIK, ωS, ωD (Li et al., §3).

INPUT: accurate skeleton sequences (kinefit15, T × 15 × 3: simulator truth, or any clean
recording). OUTPUT: :class:`Coefficients`, normalised to ωIK = 1 (only ratios matter).

The paper: "from three accurate consecutive frames, perturb one point of the third frame;
with ωS = ωD = 1 find ωIK; then with ωD = 1 and that ωIK find ωS; then ωD; repeat and
average." Our reading, made concrete: a *sample* is a time n in a sequence; frames n−2 and
n−1 are the accurate history, frame n is observed with one joint moved by ``perturbation_m``
in a random direction. "Find ω" means: over a log-spaced grid, the value whose fit of frame
n lies closest (mean joint distance) to the true, unperturbed frame n — the best balance
between following the observation and rejecting the perturbed point — averaged over many
samples. The three searches run in the paper's order; ``rounds`` repeats them from the
values found, and the rounds' results are averaged (geometrically, as the grid is
logarithmic).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from pipeline.energy import FrameEnergy
from pipeline.fusion import Fuser, FusionConfig
from pipeline.observation import Observation

DT = 1 / 30


@dataclass(frozen=True)
class Coefficients:
    w_ik: float
    w_s: float
    w_d: float


@dataclass
class _Sample:
    fuser: Fuser  # state after frames ..n−1 (θ, history, body)
    observed: np.ndarray  # (15, 3) frame n with one joint perturbed
    truth: np.ndarray  # (15, 3) frame n


def _samples(
    sequences: list[np.ndarray], n_samples: int, perturbation_m: float, rng: np.random.Generator
) -> list[_Sample]:
    samples = []
    for k in range(n_samples):
        seq = sequences[k % len(sequences)]
        n = int(rng.integers(12, len(seq)))
        fuser = Fuser(FusionConfig(robust=False, calibration_frames=5))
        for i in range(n - 10, n):  # settle on the accurate history
            fuser.step_observations([Observation("truth", seq[i], np.ones(15))], i * DT, i)
        observed = seq[n].copy()
        direction = rng.normal(size=3)
        observed[rng.integers(15)] += perturbation_m * direction / np.linalg.norm(direction)
        samples.append(_Sample(fuser, observed, seq[n]))
    return samples


def _error(sample: _Sample, w: Coefficients) -> float:
    f = sample.fuser
    energy = FrameEnergy(
        f.kinematics,
        f.body,
        sample.observed[None],
        np.full((1, 15), w.w_ik),
        f.history[-1],
        f.history[-2],
        DT,
        w.w_s,
        w.w_d,
        w_theta=f.config.w_theta * w.w_ik,
        theta_prior=f.theta,
    )
    fitted = f.kinematics.forward(energy.solve(f.theta, f.config.lm).x, f.body).positions
    return float(np.linalg.norm(fitted - sample.truth, axis=1).mean())


def _search(samples: list[_Sample], grid: np.ndarray, current: Coefficients, name: str) -> float:
    """The grid value of coefficient ``name`` (others as in ``current``) with least error."""
    errors = [np.mean([_error(s, replace(current, **{name: v})) for s in samples]) for v in grid]
    return float(grid[int(np.argmin(errors))])


def calibrate_coefficients(
    sequences: list[np.ndarray],
    *,
    n_samples: int = 40,
    perturbation_m: float = 0.10,
    grid: np.ndarray | None = None,
    rounds: int = 2,
    seed: int = 0,
) -> Coefficients:
    """The paper's coefficient calibration on accurate sequences (see module docstring)."""
    if grid is None:
        grid = np.logspace(-6, 4, 21)
    rng = np.random.default_rng(seed)
    usable = [np.asarray(s, dtype=np.float64) for s in sequences if len(s) >= 13]
    if not usable:
        raise ValueError("need at least one accurate sequence of 13 frames or more")
    samples = _samples(usable, n_samples, perturbation_m, rng)
    found = []
    current = Coefficients(1.0, 1.0, 1.0)
    for _ in range(rounds):
        for name in ("w_ik", "w_s", "w_d"):  # the paper's order
            current = replace(current, **{name: _search(samples, grid, current, name)})
        found.append((current.w_ik, current.w_s, current.w_d))
    mean = np.exp(np.log(np.array(found)).mean(axis=0))
    return Coefficients(1.0, float(mean[1] / mean[0]), float(mean[2] / mean[0]))
