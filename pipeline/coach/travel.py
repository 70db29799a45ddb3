"""Where the person stands: a rep ends about where it began.

INPUT: kinefit15 positions (T, 15, 3) metres (+Y up). OUTPUT: each frame's *place* — the
floor positions (x, z) of the pelvis and of the feet's midpoint, and the trunk's length,
metres — and a span's net travel across the floor in trunk lengths.

Why: the movement features are invariant to where the person stands, so a person walking
into view, legs and trunk swinging, can look like a rep of some exercise (the simulator's
sideways walk-ins came within 1.2× of a deadlift's threshold and were taken for deadlifts
or hurdle steps; the first rep sets the live coach's focus, so the walk was counted and the
set's first reps lost). Every exercise the coach knows ends where it began, the whole body:
a lunge steps one foot out and back, standing up from a chair moves the pelvis over the
feet, but walking moves both. The travel is therefore the lesser of the pelvis's and the
feet's, from the span's first frames to its last: on UI-PRMD's 1000 reps at most 0.46
trunk lengths (the pelvis alone 0.62, rising from a chair; the feet alone 0.46, a lunge),
on the KIMORE sample 0.28; the simulator's walk-ins 0.8-1.4 over the spans cut from them.
``MAX_TRAVEL`` lies between, in trunk lengths so it reads the same for a tall and a short
person.
"""

from __future__ import annotations

import warnings

import numpy as np

from pipeline.median import nanmedian
from pipeline.skeleton import joint_index

MAX_TRAVEL = 0.6  # trunk lengths the whole body may end from where a rep began
EDGE_FRAMES = 5  # a span's start and end place: the median of its first and last frames

PELVIS, NECK = joint_index("spine_base"), joint_index("spine_shoulder")
FEET = [joint_index("left_foot"), joint_index("right_foot")]


def floor_places(positions: np.ndarray, confidence: np.ndarray | None = None) -> np.ndarray:
    """(T, 5): the pelvis's x and z, the feet's midpoint's x and z, and the trunk's length
    (metres); NaN where unseen (confidence 0)."""
    positions = np.array(positions, dtype=np.float64)
    if confidence is not None:
        positions[np.asarray(confidence) <= 0] = np.nan
    feet = positions[:, FEET].mean(axis=1)
    trunk = np.linalg.norm(positions[:, NECK] - positions[:, PELVIS], axis=1)
    return np.column_stack([positions[:, PELVIS][:, [0, 2]], feet[:, [0, 2]], trunk])


def travel(places: np.ndarray) -> float:
    """Net floor travel of the body over a span (T, 5) of :func:`floor_places`, in trunk
    lengths: the lesser of the pelvis's and the feet's, each from its median place over
    the span's first frames to that over its last. 0 when an end or the trunk was not
    seen (not seen is no evidence of walking)."""
    places = np.asarray(places, dtype=np.float64)
    if len(places) == 0:
        return 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an end never seen: NaN
        start = nanmedian(places[:EDGE_FRAMES, :4], axis=0)
        end = nanmedian(places[-EDGE_FRAMES:, :4], axis=0)
        trunk = np.nanmedian(places[:, 4])
    moved = np.linalg.norm((end - start).reshape(2, 2), axis=1) / trunk
    least = float(np.min(moved))
    return least if np.isfinite(least) else 0.0


def walked(places: np.ndarray) -> bool:
    """The span ended too far from where it began to be a rep (:data:`MAX_TRAVEL`)."""
    return travel(places) > MAX_TRAVEL
