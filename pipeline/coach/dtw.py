"""Dynamic time warping for the coach: the paper's per-channel value, one joint alignment of a
rep with a template, and a fast nearest-template search.

INPUT: feature sequences ``a`` (n, C) and ``b`` (m, C), float, one row per frame (30 Hz), one
column per channel (a joint angle in radians, a segment-direction component, …), NaN where a
value is missing; per-channel weights (C,) ≥ 0, normalised here to sum to 1.
OUTPUT: :class:`PaperDTW` (the paper's value and every channel's D_j/K_j),
:class:`Alignment` (one warping path over all channels, the value along it, and every
channel's mean absolute and signed difference along it), :class:`Match` (the nearest
templates of a rep, each with its alignment).

Two measures:

- :func:`paper_dtw` is the paper's value exactly (Li et al. §4.2): an independent 1-D DTW
  per channel j with distance D_j and warping-path length K_j, value = Σ w_j·D_j/K_j with
  Σ w_j = 1. The per-step cost is |x − y|, so D_j/K_j is the mean absolute difference along
  channel j's path, in the channel's own unit (radians for an angle): it reads as "on
  average 0.15 rad off", is comparable across channels and rep lengths (a squared cost would
  give rad², and dtaidistance's default √Σ(x − y)² divided by K shrinks as 1/√K, so a longer
  rep would look better), and a single glitch frame of the Kinect counts linearly, not
  squared. dtaidistance computes it in C: ``dtw_cc.warping_path`` with ``inner_dist=1``
  (|x − y| for a 1-D series), called directly because ``dtw.warping_path_fast`` does not
  pass ``inner_dist`` on.
- :func:`aligned_dtw` is multivariate "dependent" DTW (DTW_D, Shokoohi-Yekta et al., Data
  Min. Knowl. Disc. 2017): one path for all channels, per-step cost Σ_j w_j (a_ij − b_kj)²,
  value = D/K (units²). One path says which template frame each rep frame corresponds to —
  what phase-specific cues need — and costs one dynamic programme instead of C; the
  per-channel mean signed difference a − b along it tells "go deeper" from "less deep".

Conventions shared by both:

- Path: among equal-cost predecessors the diagonal wins, then a step in b (j − 1), then a
  step in a (i − 1): dtaidistance's backtracking rule, so its C routines and the own kernel
  give the same path; K counts the cells on that path.
- Band (Sakoe–Chiba): with ``window`` = w frames (an int) or w = ⌈window·max(n, m)⌉ (a float
  in [0, 1]), cell (i, j) is allowed when i − j lies within w of the strip between the main
  diagonal and the diagonal through the end cell, min(0, n − m) − w ≤ i − j ≤
  max(0, n − m) + w, so the end is reachable whatever the two lengths (dtaidistance's band
  with its ``window`` = w + 1). ``None``: no band.
- Missing values: a NaN in either sequence makes its channel cost 0 at every step that
  touches that frame; a channel all-NaN in either input gets weight 0 and the others are
  renormalised; when no channel is left the value is NaN and ``valid`` is False, never an
  exception. dtaidistance's C kernels let NaN poison the result (they return inf), so a
  channel of :func:`paper_dtw` with NaN among its values goes through :func:`_dp`, an
  anti-diagonal dynamic programme with the same recursion and rule, compiled with numba
  (:mod:`pipeline.jit`); on NaN-free pairs (30–180 frames, 30 channels) ``bench/dtw.py``
  measured it at 1.4 against dtaidistance's 2.1 ms for the paper's 30 channels in one pass
  (5.3 against 5.8 ms in session 33): close, so the C routine stays the rule there.
- :func:`aligned_dtw` takes its per-step costs from matrix products
  (:func:`_cost_terms`) and its path from :func:`_path_kernel`, compiled, NaN or not.
  Until session 33 a NaN-free pair went through dtaidistance's ``warping_path_ndim``,
  whose sum over the channels per cell took ~0.9 ms a pair (100 × 110 frames, 45
  channels, on a slow day here) against ~0.3 ms for costs and path now, with the same
  paths and values (600 random pairs with and without gaps, bands and abandoning).
  Building a coach over UI-PRMD's 400 references took 41 s, 20 s with the screen below
  compiled too. Session 35 (a held-out fold's coach, the same values to the bit): 11.5 →
  9.2 s, 25.8 → 18.4 s with the error examples, by summing the cost terms in the path's
  kernel, dropping a pair there once its path's mean cost is past the bound, NaN
  profiles kept per sequence, no screen when every template is aligned anyway, and
  :meth:`TemplateBank.subset` for the calibration's searches among the others.
- Early abandoning (``max_value``): D*/K* > max_value whenever D* > max_value·(n + m − 1),
  because no path is longer than n + m − 1 cells; every path visits one of any two
  consecutive anti-diagonals (and every row) and costs are ≥ 0, so once the smallest
  accumulated cost on two consecutive anti-diagonals (:func:`_dp`) or on one row
  (:func:`_path_kernel`) exceeds that, the pair is dropped. The result is ``inf`` exactly
  when the value exceeds ``max_value``.

Fast path, :func:`nearest`: every template is first screened by dependent DTW between rep
and template both resampled to 32 frames (a linear time stretch; 32×32 cells, all
templates in one compiled call, :func:`_screen_kernel`, each template resampled once in
its :class:`TemplateBank`), then only the ``keep``
best-screened are aligned, in screen order, each abandoned as soon as it cannot beat the
k-th best so far. A Euclidean screen of the resampled sequences was
tried first and dropped: on synthetic exercises that share most of their movement it missed
the DTW-nearest template for 10–50 % of reps even at ``keep`` = 16, the DTW screen for
none at ``keep`` = 8. A template outside the ``keep`` ranks is never aligned;
``bench/dtw.py`` reports how often that loses the exhaustive nearest (``screen_miss_rate``).
Measured there (one core): a rep against 50 templates, nearest plus the paper's value of
it, 5.4 ms median (8.2 ms worst of 40 reps), 6.6 ms (9.9 ms worst) with a few missing
values (19-23 ms before the kernel was compiled); ``paper_dtw`` against all 50 takes
108 ms, so the paper's value is for the nearest candidates, not for the search (session
20's machine; on session 33's, about 3× slower that day, see the README).

Input is checked once by the public functions (``ValueError`` quoting the shapes); the
private kernels assume checked, C-contiguous float64 input.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from dtaidistance import dtw_cc

from pipeline.jit import cached_jit

SCREEN_FRAMES = 32
"""Length both sequences are resampled to for :func:`nearest`'s screen (reps are 28–180
frames; 32 keeps the shape of one repetition)."""

_ABANDON_SLACK = 1.0 + 1e-9
_ABANDON_FLOOR = 1e-12
"""Abandon only when a bound is exceeded by more than rounding: the kernel's costs come from
matrix products (:func:`_cost_terms`), whose rounding is ~1e-15 of Σ w·(a² + b²) a cell
(features of a few units), so the bound is loosened by 1e-9 of itself and 1e-12; the final
check on a value recomputed along the path from the differences is exact."""


@dataclass(frozen=True)
class PaperDTW:
    """The paper's DTW value of two feature sequences.

    Attributes
    ----------
    value : float
        Σ w_j·D_j/K_j over the compared channels, channel units (radians for angles); NaN
        when ``valid`` is False.
    per_channel : ndarray (C,)
        D_j/K_j, the mean |a − b| along channel j's own warping path; NaN for a channel that
        was not compared (all-NaN in either input, or weight 0).
    weights : ndarray (C,)
        The weights used, summing to 1 over the compared channels (0 elsewhere).
    valid : bool
        False when no channel could be compared.
    """

    value: float
    per_channel: np.ndarray
    weights: np.ndarray
    valid: bool


@dataclass(frozen=True)
class Alignment:
    """One warping path over all channels and what it says per channel.

    Attributes
    ----------
    value : float
        D/K: the mean over the path of Σ_j w_j (a_ij − b_kj)², channel units squared; inf
        when abandoned (it exceeds ``max_value``), NaN when ``valid`` is False.
    path : ndarray (K, 2) int
        Matched frame pairs (index into a, index into b), from (0, 0) to (n − 1, m − 1);
        empty (0, 2) when abandoned or not valid.
    mean_abs_diff : ndarray (C,)
        Mean |a − b| along the path over the steps where both values are present; NaN for
        a channel not compared (or when abandoned).
    mean_diff : ndarray (C,)
        Mean signed a − b along the path, same steps: > 0 means a is above b.
    weights : ndarray (C,)
        The weights used, summing to 1 over the compared channels.
    valid : bool
        False when no channel could be compared.
    """

    value: float
    path: np.ndarray
    mean_abs_diff: np.ndarray
    mean_diff: np.ndarray
    weights: np.ndarray
    valid: bool


@dataclass(frozen=True)
class Match:
    """A template found by :func:`nearest`: its position in the list and the alignment."""

    index: int
    alignment: Alignment


# --- public functions: check input, then call the kernels ------------------------------------


def paper_dtw(
    a: np.ndarray, b: np.ndarray, weights: np.ndarray, *, window: int | float | None = None
) -> PaperDTW:
    """The paper's DTW value: per-channel 1-D DTW, each normalised by its path length.

    Parameters
    ----------
    a, b : ndarray (n, C), (m, C)
        Feature sequences, n, m ≥ 2 frames; NaN = missing.
    weights : ndarray (C,)
        Per-channel weights ≥ 0, not all 0; normalised over the compared channels.
    window : int, float or None
        Sakoe–Chiba band: frames (int ≥ 0) or a fraction of the longer length (float in
        [0, 1]) beyond the strip the length difference needs; None = no band.

    Returns
    -------
    PaperDTW
        value = Σ w_j·D_j/K_j, D_j = Σ |a_ij − b_kj| along channel j's optimal path, K_j its
        number of cells.
    """
    a, b = _check_pair(a, b)
    w = _check_weights(weights, a.shape[1])
    return _paper(a, b, w, _band(_check_window(window), len(a), len(b)))


def aligned_dtw(
    a: np.ndarray,
    b: np.ndarray,
    weights: np.ndarray,
    *,
    window: int | float | None = None,
    max_value: float | None = None,
) -> Alignment:
    """One warping path over all channels (dependent DTW) and per-channel differences on it.

    Parameters
    ----------
    a, b : ndarray (n, C), (m, C)
        Feature sequences, n, m ≥ 2 frames; NaN = missing. Lengths may differ by any factor.
    weights : ndarray (C,)
        Per-channel weights ≥ 0, not all 0; normalised over the compared channels.
    window : int, float or None
        Sakoe–Chiba band as in :func:`paper_dtw`.
    max_value : float or None
        Early abandoning: when the value would exceed it, stop and return ``value = inf``.

    Returns
    -------
    Alignment
        value = D/K with D = Σ over the path of Σ_j w_j (a_ij − b_kj)², K the path length.
    """
    a, b = _check_pair(a, b)
    w = _check_weights(weights, a.shape[1])
    if max_value is not None and not max_value >= 0:
        raise ValueError(f"max_value must be ≥ 0 or None, got {max_value!r}")
    band = _band(_check_window(window), len(a), len(b))
    return _aligned(a, b, w, band, max_value, _gaps(a), _gaps(b))


def resample(seq: np.ndarray, n: int) -> np.ndarray:
    """Stretch a feature sequence to ``n`` frames by linear interpolation in time.

    Output frame k sits at input time k·(T − 1)/(n − 1), so the first and last frames are
    kept. It blends the two input frames around it by their distances; a missing neighbour
    is left out and the other carries the value; where both are missing (or the sample falls
    exactly on a missing frame) the output is NaN.

    Parameters
    ----------
    seq : ndarray (T, C)
        Feature sequence, T ≥ 2; NaN = missing.
    n : int
        Output length, ≥ 2.

    Returns
    -------
    ndarray (n, C)
    """
    seq = _check_sequence("seq", seq)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ValueError(f"n must be an int ≥ 2, got {n!r}")
    return _resample(seq, int(n))


class TemplateBank:
    """Templates checked, stacked and resampled for :func:`nearest`'s screen once, for
    every search among them.

    Per search, checking each template, stacking them for the compiled screen and
    resampling each to :data:`SCREEN_FRAMES` frames took ~60 % of the screen's time: for
    UI-PRMD's ~340 references of a held-out fold, ~6 ms checks, ~4 ms stacking and ~6 ms
    resampling of ~22 ms a search. The templates are held, not copied (a copy of each
    cost more than the search it served while a coach is built): a bank is of templates
    that no longer change, and a changed template needs a new bank.
    """

    def __init__(
        self, templates: Sequence[np.ndarray], like: tuple[int, ...] | None = None
    ) -> None:
        """``like``: a shape (a rep's) whose channels every template must have; else the
        first template's."""
        checked: list[np.ndarray] = []
        for i, t in enumerate(templates):
            checked.append(_check_sequence(f"templates[{i}]", t, like))
            like = like or checked[-1].shape
        self.templates: tuple[np.ndarray, ...] = tuple(checked)
        self.channels = like[1] if like else 0
        lengths = np.array([len(t) for t in checked], dtype=np.int64)
        starts = np.concatenate(([0], np.cumsum(lengths)))
        flat = np.concatenate(checked) if checked else np.zeros((0, self.channels))
        self.screen = np.empty((len(checked), SCREEN_FRAMES, self.channels))
        _resample_kernel(flat, starts, self.screen)
        self.gaps = [_gaps(t) for t in checked]

    def __len__(self) -> int:
        return len(self.templates)

    def subset(self, indices: Sequence[int]) -> TemplateBank:
        """The bank of the templates at ``indices`` (in that order), without checking or
        resampling them again: a coach's calibration searches each reference among all the
        others but its own person's, ~40 searches an exercise, and building a bank of the
        others for each took ~15 % of the coach's build (UI-PRMD)."""
        bank = object.__new__(TemplateBank)
        bank.templates = tuple(self.templates[i] for i in indices)
        bank.channels = self.channels
        bank.screen = self.screen[np.asarray(indices, dtype=np.int64)]
        bank.gaps = [self.gaps[i] for i in indices]
        return bank


def nearest(
    a: np.ndarray,
    templates: Sequence[np.ndarray] | TemplateBank,
    weights: np.ndarray,
    *,
    k: int = 1,
    keep: int = 8,
    window: int | float | None = None,
) -> tuple[Match, ...]:
    """The ``k`` templates nearest to ``a`` by :func:`aligned_dtw`, fast.

    Screens every template by DTW of 32-frame resampled copies (see the module docstring),
    aligns the ``keep`` best-screened in screen order and abandons each once it cannot beat
    the k-th best so far; exact among those ``keep``. With ``keep`` ≥ the templates there
    is no screen: all are aligned, in their order. Templates with no channel comparable
    to ``a`` are skipped.

    Parameters
    ----------
    a : ndarray (n, C)
        The rep.
    templates : sequence of ndarray (m_t, C), or TemplateBank
        Templates, any lengths ≥ 2; a :class:`TemplateBank` of them when the same
        templates are searched again and again (the coach's, for every rep).
    weights : ndarray (C,)
        Per-channel weights ≥ 0, not all 0.
    k : int
        How many nearest to return, ≥ 1.
    keep : int
        How many best-screened templates to align, ≥ k (``len(templates)``: all of them).
    window : int, float or None
        Sakoe–Chiba band as in :func:`paper_dtw`, per pair.

    Returns
    -------
    tuple of Match
        Up to ``k`` matches, nearest first (fewer when fewer templates are comparable).
    """
    a = _check_sequence("a", a)
    w = _check_weights(weights, a.shape[1])
    bank = templates
    if not isinstance(bank, TemplateBank):
        bank = TemplateBank(bank, a.shape)
    elif len(bank) and bank.channels != a.shape[1]:
        raise ValueError(f"the bank's templates have {bank.channels} channels, a has {a.shape}")
    window = _check_window(window)
    for name, value, least in (("k", k, 1), ("keep", keep, k)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
            raise ValueError(f"{name} must be an int ≥ {least}, got {value!r}")
    if not len(bank):
        return ()
    ts = bank.templates
    if keep >= len(bank):  # all aligned: the order only sets how soon the bound is tight
        order = list(range(len(bank)))
    else:
        order = [int(i) for i in np.argsort(_screen(a, bank, w), kind="stable")[:keep]]
    a_gaps = _gaps(a)
    values: dict[int, float] = {}
    done: dict[int, Alignment] = {}
    for i in order:
        ranked = sorted(values.values())
        band = _band(window, len(a), len(ts[i]))
        bound = ranked[k - 1] if len(ranked) >= k else None
        al = _aligned(a, ts[i], w, band, bound, a_gaps, bank.gaps[i])
        if np.isfinite(al.value):
            values[i], done[i] = al.value, al
    return tuple(Match(i, done[i]) for i in sorted(values, key=values.__getitem__)[:k])


# --- validation ------------------------------------------------------------------------------


def _check_sequence(name: str, x: np.ndarray, like: tuple[int, ...] | None = None) -> np.ndarray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] < 1:
        raise ValueError(f"{name} must be (frames, channels), got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 frames, got shape {arr.shape}")
    if like is not None and arr.shape[1] != like[1]:
        raise ValueError(f"{name} has shape {arr.shape}, its channels differ from {like}")
    if np.isinf(arr).any():
        raise ValueError(f"{name} {arr.shape} holds ±inf; a missing value must be NaN")
    return np.ascontiguousarray(arr)


def _check_pair(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    a = _check_sequence("a", a)
    return a, _check_sequence("b", b, a.shape)


def _check_weights(weights: np.ndarray, channels: int) -> np.ndarray:
    w = np.asarray(weights, dtype=np.float64)
    if w.shape != (channels,):
        raise ValueError(f"weights must have shape ({channels},), got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError(f"weights {w.shape} must be finite and ≥ 0")
    if not w.sum() > 0:
        raise ValueError(f"weights {w.shape} sum to 0")
    return w


def _check_window(window: int | float | None) -> int | float | None:
    if window is None:
        return None
    if isinstance(window, bool) or not isinstance(window, int | float | np.integer | np.floating):
        raise ValueError(
            f"window must be an int (frames), a float in [0, 1] or None, got {window!r}"
        )
    if isinstance(window, float | np.floating) and not 0 <= window <= 1:
        raise ValueError(f"window as a fraction must be in [0, 1], got {window!r}")
    if window < 0:
        raise ValueError(f"window in frames must be ≥ 0, got {window!r}")
    return window


def _band(window: int | float | None, n: int, m: int) -> tuple[int, int] | None:
    """(lowest, highest) allowed i − j for a checked ``window``, or None for no band."""
    if window is None:
        return None
    w = math.ceil(window * max(n, m)) if isinstance(window, float | np.floating) else int(window)
    return min(0, n - m) - w, max(0, n - m) + w


# --- kernels: checked input only -------------------------------------------------------------


def _gaps(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C,) each channel of ``x`` all-NaN, and (C,) holding any NaN: worked out once per
    sequence, not once per pair (a coach's calibration aligns each reference with ~60
    others; per pair they took ~15 % of its time)."""
    missing = np.isnan(x)
    return missing.all(axis=0), missing.any(axis=0)


def _normalised(w: np.ndarray, a_empty: np.ndarray, b_empty: np.ndarray) -> np.ndarray | None:
    """Weights with all-NaN channels of a or b (``a_empty``, ``b_empty``) zeroed, summing to
    1; None if nothing is left."""
    seen = ~a_empty & ~b_empty
    w = np.where(seen, w, 0.0)
    total = w.sum()
    return w / total if total > 0 else None


def _dtai_window(band: tuple[int, int] | None, n: int, m: int) -> int:
    """dtaidistance's ``window`` for a band (0 = none); theirs counts the diagonal itself."""
    return 0 if band is None else band[1] - max(0, n - m) + 1


def _paper(a: np.ndarray, b: np.ndarray, w: np.ndarray, band: tuple[int, int] | None) -> PaperDTW:
    n, m = len(a), len(b)
    per = np.full(a.shape[1], np.nan)
    wn = _normalised(w, np.isnan(a).all(axis=0), np.isnan(b).all(axis=0))
    if wn is None:
        return PaperDTW(math.nan, per, np.zeros_like(w), False)
    used = np.flatnonzero(wn > 0)
    gaps = np.isnan(a[:, used]).any(axis=0) | np.isnan(b[:, used]).any(axis=0)
    at, bt = a.T.copy(), b.T.copy()
    window = _dtai_window(band, n, m)
    for j in used[~gaps]:
        path, dist = dtw_cc.warping_path(
            at[j], bt[j], include_distance=True, inner_dist=1, window=window
        )
        per[j] = dist / len(path)
    with_gaps = used[gaps]
    if with_gaps.size:
        cost = np.abs(a[:, None, with_gaps] - b[None, :, with_gaps])
        cost[np.isnan(cost)] = 0.0
        total, length = _dp(cost, band, math.inf)
        per[with_gaps] = total / length
    return PaperDTW(float(wn[used] @ per[used]), per, wn, True)


def _aligned(
    a: np.ndarray,
    b: np.ndarray,
    w: np.ndarray,
    band: tuple[int, int] | None,
    max_value: float | None,
    a_gaps: tuple[np.ndarray, np.ndarray],
    b_gaps: tuple[np.ndarray, np.ndarray],
) -> Alignment:
    """``a_gaps``, ``b_gaps``: :func:`_gaps` of a and b."""
    n, m, c = len(a), len(b), a.shape[1]
    wn = _normalised(w, a_gaps[0], b_gaps[0])
    if wn is None:
        nan = np.full(c, np.nan)
        return Alignment(math.nan, np.zeros((0, 2), np.int64), nan, nan, np.zeros(c), False)
    used = np.flatnonzero(wn > 0)
    if len(used) == c:  # the same values as the copies a[:, used], b[:, used] would hold
        au, bu, wu = a, b, wn
    else:
        au, bu, wu = a[:, used], b[:, used], wn[used]
    complete = not (a_gaps[1][used].any() or b_gaps[1][used].any())
    mean_limit = math.inf if max_value is None else max_value * _ABANDON_SLACK + _ABANDON_FLOOR
    lo_band, hi_band = (-m, n) if band is None else band
    path = _path_kernel(*_cost_terms(au, bu, wu, complete), lo_band, hi_band, mean_limit)
    if not len(path):
        return _abandoned(wn)
    diff = a[path[:, 0]] - b[path[:, 1]]
    present = ~np.isnan(diff)
    diff0 = np.where(present, diff, 0.0)
    value = float((diff0[:, used] ** 2 @ wu).sum() / len(path))
    if max_value is not None and value > max_value:
        return _abandoned(wn)
    count = present.sum(axis=0)
    compared = (wn > 0) & (count > 0)
    denom = np.maximum(count, 1)
    mean_abs = np.where(compared, np.abs(diff0).sum(axis=0) / denom, np.nan)
    mean_diff = np.where(compared, diff0.sum(axis=0) / denom, np.nan)
    return Alignment(value, path, mean_abs, mean_diff, wn, True)


def _cost_terms(
    au: np.ndarray, bu: np.ndarray, wu: np.ndarray, complete: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three (n, m) terms whose sum first + second − cross is the per-step cost
    Σ_j w_j (a_ij − b_kj)² over the channels present in both frames.

    Expanded as Σ w a² [b seen] + Σ w b² [a seen] − 2 Σ w a b with missing values as 0:
    matrix products instead of an (n, m, C) array or a sum over C per cell. On the lift's
    gappy reps (120 frames, 45 channels) that array made recognition take 0.17 s, two
    thirds of it here; dtaidistance's per-cell sum took ~0.9 ms a pair (100 × 110 frames,
    45 channels) where the products take ~0.1 ms. :func:`_path_kernel` adds the terms up
    cell by cell, as it reaches them: summed here in NumPy they took two thirds of a
    pair's ~0.14 ms of costs (the products themselves ~0.04 ms), mostly for pairs that
    are then abandoned. ``complete``: neither holds a NaN; then the first two terms are
    a column (n, 1) and a row (1, m)."""
    if complete:
        return ((au * au) @ wu)[:, None], ((bu * bu) @ wu)[None, :], 2.0 * (au * wu) @ bu.T
    a_seen, b_seen = ~np.isnan(au), ~np.isnan(bu)
    a0, b0 = np.where(a_seen, au, 0.0), np.where(b_seen, bu, 0.0)
    first = (a0 * a0 * wu) @ b_seen.T.astype(np.float64)
    second = a_seen.astype(np.float64) @ (b0 * b0 * wu).T
    return first, second, 2.0 * (a0 * wu) @ b0.T


@cached_jit
def _path_kernel(
    first: np.ndarray,
    second: np.ndarray,
    cross: np.ndarray,
    lo_band: int,
    hi_band: int,
    mean_limit: float,
) -> np.ndarray:
    """The warping path within lo_band ≤ i − j ≤ hi_band, by the module's tie rule, through
    the per-step costs first + second − cross from :func:`_cost_terms` (cross (n, m);
    first and second broadcast against it as NumPy would, each (n, m), a column (n, 1) or
    a row (1, m); rounding can leave a cell a few 1e-16 below 0, so it is clipped).

    Empty when abandoned, that is when its mean cost along the path exceeds
    ``mean_limit``: every path crosses every row and has at most n + m − 1 cells, so once
    a row's smallest accumulated cost exceeds ``mean_limit`` · (n + m − 1) the total does
    too, and at the end the path's own length decides. Without that last check ~95 % of
    the pairs a coach's calibration aligns (UI-PRMD) went on to have their value
    recomputed only to be dropped. Row by row, the accumulated matrix kept for the path's
    read-back, which is compiled too (in Python its ~200 steps cost more than the matrix)."""
    n, m = cross.shape
    fi, fj = min(first.shape[0] - 1, 1), min(first.shape[1] - 1, 1)  # 0 along a broadcast axis
    si, sj = min(second.shape[0] - 1, 1), min(second.shape[1] - 1, 1)
    limit = mean_limit * (n + m - 1)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(n):
        row_min = np.inf
        for j in range(max(0, i - hi_band), min(m - 1, i - lo_band) + 1):
            cost = max(first[i * fi, j * fj] + second[i * si, j * sj] - cross[i, j], 0.0)
            value = min(acc[i, j], acc[i + 1, j], acc[i, j + 1]) + cost
            acc[i + 1, j + 1] = value
            row_min = min(row_min, value)
        if row_min > limit:
            return np.zeros((0, 2), np.int64)
    if not acc[n, m] <= limit:
        return np.zeros((0, 2), np.int64)
    path = np.empty((n + m - 1, 2), np.int64)
    i, j, k = n - 1, m - 1, 0
    while True:
        path[k, 0], path[k, 1] = i, j
        k += 1
        if i == 0 and j == 0:
            break
        diag, left, up = acc[i, j], acc[i + 1, j], acc[i, j + 1]
        if diag <= left and diag <= up:
            i, j = i - 1, j - 1
        elif left <= up:
            j -= 1
        else:
            i -= 1
    if acc[n, m] > mean_limit * k:
        return np.zeros((0, 2), np.int64)
    return path[:k][::-1].copy()


def _abandoned(wn: np.ndarray) -> Alignment:
    nan = np.full(len(wn), np.nan)
    return Alignment(math.inf, np.zeros((0, 2), np.int64), nan, nan, wn, True)


def _resample(x: np.ndarray, n: int) -> np.ndarray:
    t = np.linspace(0.0, len(x) - 1, n)
    i0 = np.minimum(t.astype(np.int64), len(x) - 2)
    f = (t - i0)[:, None]
    lo, hi = x[i0], x[i0 + 1]
    out = (1.0 - f) * lo + f * hi
    gap = np.isnan(out)
    if gap.any():
        only_hi = gap & np.isnan(lo) & ~np.isnan(hi) & (f > 0)
        only_lo = gap & np.isnan(hi) & ~np.isnan(lo) & (f < 1)
        out[only_hi], out[only_lo] = hi[only_hi], lo[only_lo]
    return out


def _screen(a: np.ndarray, bank: TemplateBank, w: np.ndarray) -> np.ndarray:
    """(N,) dependent-DTW distance √D between ``a`` and each template, both resampled to
    :data:`SCREEN_FRAMES` frames and scaled by √w. A value still missing after resampling
    is copied from the other sequence at the same relative time (0 when both miss it), so
    it contributes nothing, as in the full measures.

    One compiled call for all templates (:func:`_screen_kernel`), resampled beforehand
    (:class:`TemplateBank`): resampling each template with NumPy and calling dtaidistance
    per template cost ~0.3 ms a template in Python steps, more than the 32 × 32 cells
    themselves (a coach of UI-PRMD's 400 references took 19 of its 36 s to build here; a
    rep's recognition among them 0.1 s)."""
    used = np.flatnonzero(w > 0)
    scale = np.sqrt(w[used])
    rep = _resample(a[:, used], SCREEN_FRAMES) * scale
    out = np.empty(len(bank))
    _screen_kernel(rep, bank.screen, used, scale, out)
    return out


@cached_jit(fastmath={"reassoc", "contract"})
def _resample_kernel(flat: np.ndarray, starts: np.ndarray, out: np.ndarray) -> None:
    """Each template stacked in ``flat`` (template t in rows starts[t] to starts[t + 1])
    resampled to ``out[t]`` as :func:`_resample` does, a gap filled from its one finite
    neighbour (compiled with the screen's flags, so its values are the ones the screen
    computed itself before session 34, to the bit)."""
    frames, channels = out.shape[1], out.shape[2]
    for t in range(len(starts) - 1):
        first, m = starts[t], starts[t + 1] - starts[t]
        step = (m - 1) / (frames - 1)
        for k in range(frames):
            at = k * step if k < frames - 1 else float(m - 1)
            i0 = min(int(at), m - 2)
            f = at - i0
            for c in range(channels):
                lo, hi = flat[first + i0, c], flat[first + i0 + 1, c]
                v = (1.0 - f) * lo + f * hi
                if np.isnan(v):
                    if np.isnan(lo) and not np.isnan(hi) and f > 0:
                        v = hi
                    elif np.isnan(hi) and not np.isnan(lo) and f < 1:
                        v = lo
                out[t, k, c] = v


@cached_jit(fastmath={"reassoc", "contract"})
def _screen_kernel(
    rep: np.ndarray,
    screen: np.ndarray,
    used: np.ndarray,
    scale: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`_screen` for templates resampled in ``screen`` (T, frames, C'): the ``used``
    channels scaled, filled and compared as dtaidistance's ``distance_ndim`` (squared
    differences summed over the channels, the same recursion). The sum may be
    reassociated (``fastmath`` reassoc, not the NaN flags), so the values equal the
    per-template NumPy version's to rounding (1e-14)."""
    frames, channels = rep.shape
    x, y = np.empty((frames, channels)), np.empty((frames, channels))
    acc = np.empty((frames + 1, frames + 1))
    for t in range(screen.shape[0]):
        for k in range(frames):
            for c in range(channels):
                v = screen[t, k, used[c]] * scale[c]
                r = rep[k, c]
                if np.isnan(r) and np.isnan(v):
                    x[k, c], y[k, c] = 0.0, 0.0
                elif np.isnan(r):
                    x[k, c], y[k, c] = v, v
                elif np.isnan(v):
                    x[k, c], y[k, c] = r, r
                else:
                    x[k, c], y[k, c] = r, v
        acc[:, :] = np.inf
        acc[0, 0] = 0.0
        for i in range(frames):
            for j in range(frames):
                cell = 0.0
                for c in range(channels):
                    e = x[i, c] - y[j, c]
                    cell += e * e
                acc[i + 1, j + 1] = cell + min(acc[i, j], acc[i, j + 1], acc[i + 1, j])
        out[t] = math.sqrt(acc[frames, frames])


def _dp(
    cost: np.ndarray,
    band: tuple[int, int] | None,
    limit: float,
) -> tuple[np.ndarray, np.ndarray]:
    """DTW over B cost matrices at once, one anti-diagonal d = i + j at a time.

    Parameters
    ----------
    cost : ndarray (n, m, B)
        Per-step costs ≥ 0, finite.
    band : (lowest, highest) allowed i − j, or None
    limit : float
        Abandon (return inf totals) once every matrix's accumulated cost on two consecutive
        anti-diagonals exceeds it.

    Returns
    -------
    total : ndarray (B,)
        D, the accumulated cost at the end cell (n − 1, m − 1); inf when abandoned.
    length : ndarray (B,)
        K, the cells on the path the tie rule picks (diagonal, then j − 1, then i − 1).

    Every cell of one anti-diagonal depends only on the two before it, so the cells are
    visited anti-diagonal by anti-diagonal (what the abandoning rule reads) in
    :func:`_dp_kernel`; B batches the channels of :func:`paper_dtw`. Exact: the same
    additions and comparisons as the textbook loop.
    """
    n, m, nb = cost.shape
    lo_band, hi_band = (-m, n) if band is None else band
    acc = np.full((3, n + 1, nb), math.inf)
    acc[0, 0] = 0.0
    total, path_length = np.full(nb, math.inf), np.zeros(nb)
    cost = np.ascontiguousarray(cost, dtype=np.float64)
    if _dp_kernel(cost, lo_band, hi_band, limit, acc, total, path_length):
        return np.full(nb, math.inf), np.zeros(nb)
    return total, path_length


@functools.cache
def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels once per process, on tiny
    problems, when a coach is built: else the first rep pays it (~0.2 s from the cache,
    seconds after an install), and a live rep's result comes late."""
    _dp(np.zeros((2, 2, 1)), None, math.inf)
    for complete in (True, False):  # broadcast terms, and full ones
        _path_kernel(*_cost_terms(np.zeros((2, 1)), np.zeros((2, 1)), np.ones(1), complete),
                     -2, 2, math.inf)  # fmt: skip
    _screen(np.zeros((2, 1)), TemplateBank([np.zeros((2, 1))]), np.ones(1))


@cached_jit
def _dp_kernel(
    cost: np.ndarray,
    lo_band: int,
    hi_band: int,
    limit: float,
    acc: np.ndarray,
    total: np.ndarray,
    path_length: np.ndarray,
) -> bool:
    """:func:`_dp`'s loop, compiled: as NumPy steps per anti-diagonal it cost ~3 ms for
    one 120 × 120 path (per-step overhead), which made a gappy rep's recognition 0.06 s.
    Fills ``acc`` (row d mod 3 for anti-diagonal d; cell i of it at i + 1), ``total`` and
    ``path_length`` in place; True when abandoned."""
    n, m, nb = cost.shape
    length = np.zeros((3, n + 1, nb))
    last_min = np.full(nb, np.inf)
    now_min = np.empty(nb)
    for d in range(n + m - 1):
        r, r1, r2 = (d + 2) % 3, (d + 1) % 3, d % 3
        acc[r] = np.inf
        lo = max(0, d - m + 1, -((-(d + lo_band)) // 2))
        hi = min(n - 1, d, (d + hi_band) // 2)
        if lo > hi:
            last_min[:] = np.inf
            continue
        now_min[:] = np.inf
        for i in range(lo, hi + 1):
            j = d - i
            for b in range(nb):
                diag, left, up = acc[r2, i, b], acc[r1, i + 1, b], acc[r1, i, b]
                low = min(left, up)
                value = min(diag, low) + cost[i, j, b]
                acc[r, i + 1, b] = value
                if diag <= low:
                    came = length[r2, i, b]
                elif left <= up:
                    came = length[r1, i + 1, b]
                else:
                    came = length[r1, i, b]
                length[r, i + 1, b] = came + 1.0
                now_min[b] = min(now_min[b], value)
        if d == n + m - 2:
            total[:], path_length[:] = acc[r, n], length[r, n]
        if limit < np.inf:
            if np.all(np.minimum(now_min, last_min) > limit):
                return True
            last_min[:] = now_min
    return False
