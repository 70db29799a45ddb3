"""Which side a one-sided movement is done with: references turned to one side, and a rep
turned to move like them.

INPUT: feature sequences (T, C) or (T, 2C) (:mod:`pipeline.coach.features`). OUTPUT: the
same sequences, some mirrored (left and right swapped).

People do a one-sided move with whichever limb they like. References recorded with both
would put the movement's median half-way between the sides, on an axis neither side moves
along (the segmenter's motion axes), and widen the spread the form model judges a rep
against. So references are turned to one side (:func:`one_side`), and a rep is judged
mirrored where its mirror image clearly moves more like them (:func:`moving_like`).
"""

from __future__ import annotations

import warnings

import numpy as np

from pipeline.coach.features import CHANNELS, DIRECTION_COLUMNS, Features

ASYMMETRIC_COSINE = 0.9  # a move whose mirror image moves less alike than this is one-sided
SIDE_MARGIN = 0.5  # a template is the other side's when mirrored it is this much more alike


def filled(values: np.ndarray) -> np.ndarray:
    """Unseen values replaced by the channel's mean (0 when never seen)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a channel never seen: NaN, then 0
        fill = np.nan_to_num(np.nanmean(values, axis=0))
    return np.where(np.isfinite(values), values, fill)


def rest_and_peak(values: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """A template's resting pose (median of its first and last frames: a rep starts and
    ends at rest) and peak (mean of the frames ≥ 80 % of the way furthest from rest)."""
    x = filled(values)
    rest = np.median(np.vstack([x[:3], x[-3:]]), axis=0)
    distance = np.linalg.norm((x - rest)[:, DIRECTION_COLUMNS], axis=1)
    if len(x) < 2 or distance.max() <= 0:
        return None
    return rest, x[distance >= 0.8 * distance.max()].mean(axis=0)


def movement(values: np.ndarray) -> np.ndarray | None:
    """(D,) how the segment directions move from rest to peak; None for no movement."""
    rest_peak = rest_and_peak(values)
    return None if rest_peak is None else (rest_peak[1] - rest_peak[0])[DIRECTION_COLUMNS]


def _mirrored_movement(step: np.ndarray) -> np.ndarray:
    full = np.zeros(len(CHANNELS))
    full[DIRECTION_COLUMNS] = step
    return Features(full[None]).mirrored().values[0, DIRECTION_COLUMNS]


def _cosine(a: np.ndarray, b: np.ndarray) -> float:
    return float(a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-12))


def _other_side(step: np.ndarray, reference: np.ndarray) -> bool:
    """Whether a movement's mirror image moves clearly (``SIDE_MARGIN``) more like the
    reference movement than the movement itself does."""
    return _cosine(_mirrored_movement(step), reference) - _cosine(step, reference) >= SIDE_MARGIN


def one_sided(step: np.ndarray | None) -> bool:
    """Whether a :func:`movement` is one-sided: its mirror image moves less alike than
    ``ASYMMETRIC_COSINE`` (a squat's mirror image is a squat, a hurdle step's is the other
    leg's)."""
    if step is None:
        return False
    return bool(_mirrored_movement(step) @ step < ASYMMETRIC_COSINE * (step @ step))


def one_side(templates: list[np.ndarray]) -> list[np.ndarray]:
    """The templates of a one-sided move turned to one side: a template is mirrored when its
    mirror image clearly moves more like the template that moves most (cosines of their
    movements at least ``SIDE_MARGIN`` apart). On UI-PRMD a subject's hurdle steps with the
    other leg differ by 0.84-0.97, noisy inline lunges (arms drifting behind the back) by at
    most 0.35: those stay. A symmetric move (its mirror image moves alike, as for
    :meth:`~pipeline.coach.segmentation.TemplateSegmenter._asymmetric`) is left as recorded."""
    steps = [movement(values) for values in templates]
    sized = [step for step in steps if step is not None]
    if not sized:
        return templates
    reference = max(sized, key=np.linalg.norm)
    if not one_sided(reference):
        return templates
    turned = []
    for values, step in zip(templates, steps, strict=True):
        if step is not None and _other_side(step, reference):
            values = Features(values).mirrored().values
        turned.append(values)
    return turned


def moving_like(values: np.ndarray, reference: np.ndarray | None) -> np.ndarray:
    """``values`` mirrored when its mirror image clearly moves more like ``reference`` (a
    :func:`movement`; by ``SIDE_MARGIN``, as :func:`one_side` turns a template), else as
    given: a mirror image is the same movement done with the other limb."""
    step = movement(values)
    if reference is None or step is None:
        return values
    return Features(values).mirrored().values if _other_side(step, reference) else values
