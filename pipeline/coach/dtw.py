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
  channel (paper) or a pair (aligned) with NaN among its used values goes through
  :func:`_dp`, a NumPy anti-diagonal dynamic programme with the same recursion and rule.
  On the same NaN-free pairs (30–180 frames, 30 channels) ``bench/dtw.py`` measured it 2.4×
  slower than dtaidistance for the paper's 30 channels (4.2 against 1.8 ms, the channels
  batched in one pass) and 23× for one joint path (2.3 against 0.1 ms, nearly all per-step
  overhead), which is why it is only the fallback.
- Early abandoning (``max_value``): D*/K* > max_value whenever D* > max_value·(n + m − 1),
  because no path is longer than n + m − 1 cells; every path visits one of any two
  consecutive anti-diagonals and costs are ≥ 0, so once the smallest accumulated cost on
  two consecutive anti-diagonals exceeds that, the pair is dropped (dtaidistance gets the
  same threshold on D as ``max_dist`` and prunes in C). The result is ``inf`` exactly when
  the value exceeds ``max_value``.

Fast path, :func:`nearest`: every template is first screened by dependent DTW between rep
and template both resampled to 32 frames (a linear time stretch; 32×32 cells in C, about
25 µs a template), then only the ``keep`` best-screened are aligned, in screen order, each
abandoned as soon as it cannot beat the k-th best so far; candidates with missing values
go through :func:`_dp` together in one pass (the kernel's time is per-step overhead, so B
matrices cost little more than one). A Euclidean screen of the resampled sequences was
tried first and dropped: on synthetic exercises that share most of their movement it missed
the DTW-nearest template for 10–50 % of reps even at ``keep`` = 16, the DTW screen for
none at ``keep`` = 8. A template outside the ``keep`` ranks is never aligned;
``bench/dtw.py`` reports how often that loses the exhaustive nearest (``screen_miss_rate``).
Measured there (one core): a rep against 50 templates, nearest plus the paper's value of
it, 4.5 ms median (6.8 ms worst of 40 reps), 19 ms (27 ms worst) with a few missing
values; ``paper_dtw`` against all 50 takes 91 ms, so the paper's value is for the nearest
candidates, not for the search.

Input is checked once by the public functions (``ValueError`` quoting the shapes); the
private kernels assume checked, C-contiguous float64 input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from dtaidistance import dtw_cc

SCREEN_FRAMES = 32
"""Length both sequences are resampled to for :func:`nearest`'s screen (reps are 28–180
frames; 32 keeps the shape of one repetition)."""

_ABANDON_SLACK = 1.0 + 1e-9
"""Abandon only when the bound is exceeded by more than rounding (the final check is exact)."""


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
    return _aligned(a, b, w, _band(_check_window(window), len(a), len(b)), max_value)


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


def nearest(
    a: np.ndarray,
    templates: Sequence[np.ndarray],
    weights: np.ndarray,
    *,
    k: int = 1,
    keep: int = 8,
    window: int | float | None = None,
) -> tuple[Match, ...]:
    """The ``k`` templates nearest to ``a`` by :func:`aligned_dtw`, fast.

    Screens every template by DTW of 32-frame resampled copies (see the module docstring),
    aligns the ``keep`` best-screened in screen order and abandons each once it cannot beat
    the k-th best so far; exact among those ``keep``. Templates with no channel comparable
    to ``a`` are skipped.

    Parameters
    ----------
    a : ndarray (n, C)
        The rep.
    templates : sequence of ndarray (m_t, C)
        Templates, any lengths ≥ 2.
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
    ts = [_check_sequence(f"templates[{i}]", t, a.shape) for i, t in enumerate(templates)]
    window = _check_window(window)
    for name, value, least in (("k", k, 1), ("keep", keep, k)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
            raise ValueError(f"{name} must be an int ≥ {least}, got {value!r}")
    if not ts:
        return ()
    order = [int(i) for i in np.argsort(_screen(a, ts, w), kind="stable")[:keep]]
    bands = {i: _band(window, len(a), len(ts[i])) for i in order}
    gappy = [i for i in order if _has_gaps(a, ts[i], w)]
    batch = _batch_values(a, [ts[i] for i in gappy], w, [bands[i] for i in gappy])
    values = dict(zip(gappy, batch, strict=True))
    done: dict[int, Alignment] = {}
    for i in order:
        if i in values:
            continue
        ranked = sorted(values.values())
        al = _aligned(a, ts[i], w, bands[i], ranked[k - 1] if len(ranked) >= k else None)
        if np.isfinite(al.value):
            values[i], done[i] = al.value, al
    nearest_k = sorted(values, key=values.__getitem__)[:k]
    return tuple(
        Match(i, done[i] if i in done else _aligned(a, ts[i], w, bands[i], None)) for i in nearest_k
    )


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


def _normalised(w: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Weights with all-NaN channels of a or b zeroed, summing to 1; None if nothing is left."""
    seen = ~np.isnan(a).all(axis=0) & ~np.isnan(b).all(axis=0)
    w = np.where(seen, w, 0.0)
    total = w.sum()
    return w / total if total > 0 else None


def _dtai_window(band: tuple[int, int] | None, n: int, m: int) -> int:
    """dtaidistance's ``window`` for a band (0 = none); theirs counts the diagonal itself."""
    return 0 if band is None else band[1] - max(0, n - m) + 1


def _paper(a: np.ndarray, b: np.ndarray, w: np.ndarray, band: tuple[int, int] | None) -> PaperDTW:
    n, m = len(a), len(b)
    per = np.full(a.shape[1], np.nan)
    wn = _normalised(w, a, b)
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
        total, length, _ = _dp(cost, band, math.inf, keep=False)
        per[with_gaps] = total / length
    return PaperDTW(float(wn[used] @ per[used]), per, wn, True)


def _aligned(
    a: np.ndarray,
    b: np.ndarray,
    w: np.ndarray,
    band: tuple[int, int] | None,
    max_value: float | None,
) -> Alignment:
    n, m, c = len(a), len(b), a.shape[1]
    wn = _normalised(w, a, b)
    if wn is None:
        nan = np.full(c, np.nan)
        return Alignment(math.nan, np.zeros((0, 2), np.int64), nan, nan, np.zeros(c), False)
    used = np.flatnonzero(wn > 0)
    au, bu, wu = a[:, used], b[:, used], wn[used]
    limit = math.inf if max_value is None else max_value * (n + m - 1) * _ABANDON_SLACK
    if np.isnan(au).any() or np.isnan(bu).any():
        total, _, acc = _dp(_squared_cost(au, bu, wu)[:, :, None], band, limit, keep=True)
        if not np.isfinite(total[0]):
            return _abandoned(wn)
        path = _backtrack(acc[:, :, 0], n, m)
    else:
        scale = np.sqrt(wu)
        steps, dist = dtw_cc.warping_path_ndim(  # its C code assumes C order
            np.ascontiguousarray(au * scale),
            np.ascontiguousarray(bu * scale),
            ndim=len(used),
            include_distance=True,
            window=_dtai_window(band, n, m),
            max_dist=0.0 if math.isinf(limit) else math.sqrt(limit),
        )
        if not np.isfinite(dist):
            return _abandoned(wn)
        path = np.asarray(steps, dtype=np.int64)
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


def _squared_cost(au: np.ndarray, bu: np.ndarray, wu: np.ndarray) -> np.ndarray:
    """(n, m) Σ_j w_j (a_ij − b_kj)² over the channels present in both frames."""
    cost = au[:, None, :] - bu[None, :, :]
    cost[np.isnan(cost)] = 0.0
    cost *= cost
    return cost @ wu


def _has_gaps(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> bool:
    """Whether the pair is comparable and a channel it uses has a NaN (the own kernel's job)."""
    wn = _normalised(w, a, b)
    if wn is None:
        return False
    used = np.flatnonzero(wn > 0)
    return bool(np.isnan(a[:, used]).any() or np.isnan(b[:, used]).any())


def _batch_values(
    a: np.ndarray, ts: list[np.ndarray], w: np.ndarray, bands: list[tuple[int, int] | None]
) -> np.ndarray:
    """(N,) :func:`aligned_dtw` values of ``a`` against comparable templates with gaps, in one
    :func:`_dp` pass: B matrices cost about as much as one while B is small (the kernel's
    time goes to per-step overhead), where one pass per template would cost B times."""
    if not ts:
        return np.zeros(0)
    n, longest = len(a), max(len(t) for t in ts)
    cost = np.full((n, longest, len(ts)), math.inf)
    for k, (t, band) in enumerate(zip(ts, bands, strict=True)):
        wn = _normalised(w, a, t)
        used = np.flatnonzero(wn > 0)
        c = _squared_cost(a[:, used], t[:, used], wn[used])
        if band is not None:
            offset = np.subtract.outer(np.arange(n), np.arange(len(t)))
            c[(offset < band[0]) | (offset > band[1])] = math.inf
        cost[:, : len(t), k] = c
    ends = np.array([len(t) for t in ts])
    total, length, _ = _dp(cost, None, math.inf, keep=False, ends=ends)
    return total / length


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


def _screen(a: np.ndarray, templates: list[np.ndarray], w: np.ndarray) -> np.ndarray:
    """(N,) dependent-DTW distance √D between ``a`` and each template, both resampled to
    :data:`SCREEN_FRAMES` frames and scaled by √w, in C. A value still missing after
    resampling is copied from the other sequence at the same relative time (0 when both
    miss it), so it contributes nothing, as in the full measures."""
    used = np.flatnonzero(w > 0)
    every = len(used) == len(w)
    scale = np.sqrt(w[used])
    rep = _resample(a if every else a[:, used], SCREEN_FRAMES) * scale
    out = np.empty(len(templates))
    for i, t in enumerate(templates):
        x, y = rep, _resample(t if every else t[:, used], SCREEN_FRAMES) * scale
        if np.isnan(x).any() or np.isnan(y).any():
            x = np.where(np.isnan(x), y, x)
            y = np.where(np.isnan(y), x, y)
            x, y = np.where(np.isnan(x), 0.0, x), np.where(np.isnan(y), 0.0, y)
        out[i] = dtw_cc.distance_ndim(np.ascontiguousarray(x), np.ascontiguousarray(y))
    return out


def _dp(
    cost: np.ndarray,
    band: tuple[int, int] | None,
    limit: float,
    *,
    keep: bool,
    ends: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """DTW over B cost matrices at once, one anti-diagonal d = i + j at a time.

    Parameters
    ----------
    cost : ndarray (n, m, B)
        Per-step costs ≥ 0, finite.
    band : (lowest, highest) allowed i − j, or None
    limit : float
        Abandon (return inf totals) once every matrix's accumulated cost on two consecutive
        anti-diagonals exceeds it.
    keep : bool
        Keep the whole accumulated matrix (for :func:`_backtrack`), else only three
        anti-diagonals.
    ends : ndarray (B,) int or None
        Matrix b ends at column ends[b] − 1 (shorter templates padded, any padding cost);
        None: all end at m − 1.

    Returns
    -------
    total : ndarray (B,)
        D, the accumulated cost at the end cell (n − 1, ends − 1); inf when abandoned.
    length : ndarray (B,)
        K, the cells on the path the tie rule picks (diagonal, then j − 1, then i − 1).
    acc : ndarray (n + m + 1, n + 1, B) or None
        With ``keep``: acc[d + 2, i + 1] = accumulated cost at (i, d − i), inf outside; row
        0 holds the virtual origin (−1, −1) = 0.

    Every cell of one anti-diagonal depends only on the two before it, so each step is a
    handful of NumPy operations on contiguous (cells, B) slices; B batches the channels of
    :func:`paper_dtw`. Exact: the same additions and comparisons as the textbook loop.
    """
    n, m, nb = cost.shape
    lo_band, hi_band = (-m, n) if band is None else band
    flat = cost.reshape(n * m, nb)
    rows = n + m + 1 if keep else 3
    acc = np.full((rows, n + 1, nb), math.inf)
    acc[0, 0] = 0.0
    length = np.zeros((3, n + 1, nb))
    start = np.arange(n) * (m - 1)  # flat index of (i, d − i) is start[i] + d
    smaller = np.empty((n, nb))
    diag_wins = np.empty((n, nb), dtype=bool)
    left_wins = np.empty((n, nb), dtype=bool)
    last_min = np.full(nb, math.inf)
    total, path_length = np.full(nb, math.inf), np.zeros(nb)
    finish: dict[int, list[int]] = {}
    for b, end in enumerate(np.full(nb, m) if ends is None else ends):
        finish.setdefault(n + int(end) - 2, []).append(b)
    for d in range(n + m - 1):
        r, r1, r2 = (d + 2) % rows, (d + 1) % rows, d % rows
        q, q1, q2 = (d + 2) % 3, (d + 1) % 3, d % 3
        if not keep:
            acc[r].fill(math.inf)
        lo = max(0, d - m + 1, -((-(d + lo_band)) // 2))
        hi = min(n - 1, d, (d + hi_band) // 2)
        if lo > hi:
            last_min = np.full(nb, math.inf)
            continue
        k = hi + 1 - lo
        diag, left, up = acc[r2, lo : hi + 1], acc[r1, lo + 1 : hi + 2], acc[r1, lo : hi + 1]
        low = np.minimum(left, up, out=smaller[:k])
        dw = np.less_equal(diag, low, out=diag_wins[:k])
        lw = np.less_equal(left, up, out=left_wins[:k])
        out = acc[r, lo + 1 : hi + 2]
        np.minimum(diag, low, out=out)
        out += flat[start[lo : hi + 1] + d]
        came = np.where(
            dw,
            length[q2, lo : hi + 1],
            np.where(lw, length[q1, lo + 1 : hi + 2], length[q1, lo : hi + 1]),
        )
        np.add(came, 1.0, out=length[q, lo + 1 : hi + 2])
        if d in finish:
            total[finish[d]], path_length[finish[d]] = acc[r, n, finish[d]], length[q, n, finish[d]]
        if limit < math.inf:
            now_min = out.min(axis=0)
            if (np.minimum(now_min, last_min) > limit).all():
                return np.full(nb, math.inf), np.zeros(nb), None
            last_min = now_min
    return total, path_length, acc if keep else None


def _backtrack(acc: np.ndarray, n: int, m: int) -> np.ndarray:
    """The path through ``_dp``'s kept matrix (one batch column), by the same tie rule."""
    i, d = n - 1, n + m - 2
    cells: list[tuple[int, int]] = []
    while d >= 0:
        cells.append((i, d - i))
        diag, left, up = acc[d, i], acc[d + 1, i + 1], acc[d + 1, i]
        if diag <= left and diag <= up:
            i, d = i - 1, d - 2
        elif left <= up:
            d -= 1
        else:
            i, d = i - 1, d - 1
    return np.array(cells[::-1], dtype=np.int64)
