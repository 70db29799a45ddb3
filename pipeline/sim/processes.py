"""Random processes the motion and sensor models share: slow sway and rare episodes."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d


def smooth_noise(rng: np.random.Generator, shape: tuple[int, ...], frames: float) -> np.ndarray:
    """Unit-variance noise low-passed along axis 0 with a Gaussian of ``frames`` frames.

    Smooth from frame to frame (its second difference is ~1/frames² of it), unlike an AR(1)
    process, whose steps are rough: that is how a tracker's slow errors look.
    """
    pad = int(3 * frames) + 1
    noise = rng.normal(size=(shape[0] + 2 * pad, *shape[1:]))
    smooth = gaussian_filter1d(noise, sigma=frames, axis=0)[pad : pad + shape[0]]
    return smooth * np.sqrt(2 * np.sqrt(np.pi) * frames)


def sway(rng: np.random.Generator, n: int, fps: float, sigma: float) -> np.ndarray:
    """(n,) slow postural sway, ~1 s time scale, std ``sigma``."""
    return smooth_noise(rng, (n,), fps) * sigma


def episodes(rng: np.random.Generator, hazard: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """(T,) bool: stretches of ``lo``-``hi`` frames, each starting with per-frame ``hazard``
    (a glitch, a swap, a tracking loss)."""
    n = len(hazard)
    active = np.zeros(n, dtype=bool)
    for start in np.flatnonzero(rng.uniform(size=n) < hazard):
        active[start : start + rng.integers(lo, hi + 1)] = True
    return active
