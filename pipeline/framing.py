"""Where the person stands in the camera's view, and what to tell them about it.

INPUT per frame: the fused kinefit15 skeleton in the depth camera's frame (metres) with its
confidence, the camera rig, whether the source has depth images, and the frame's time.
OUTPUT: a :class:`Framing` — how far away the person is, which body parts are out of view
and which limbs hidden, and at most one piece of advice ("Step back: your hands leave the
top of the view").

Why: the fusion is good where both cameras see the whole body, 2-4 m away and facing them,
and poor elsewhere (``bench/fusion.py``, the live fuser's abnormal frames): at 1.5 m a
press's raised hands leave both images (19 %, against 1.8-6 % at 2-4 m), at 4.5 m the
sensor's body tracking drops out and the 2D model misses the wrists (17 %), and at 60° of
yaw the far limbs are hidden from both (15 %, against 4 % facing). Most of those frames are
joints that no source measures, which no fusion can recover; the person can, by moving.

Each condition is judged over the last :data:`WINDOW_S` seconds, so a hand that leaves the
image once, or a tracking glitch, says nothing, and advice given is held until the
condition has mostly gone (a press's hands are out of view only at the top of each rep).
A joint counts as out of view when the fused skeleton puts it outside the colour image, or
outside the depth image or range where there is depth, or within :data:`EDGE_SHARE` of an
edge (the 2D model loses a limb at the edge before it is gone, and the fit holds a lost
hand where it left the image). A limb in view is hidden when the fit's confidence in its
elbow or hand (knee or foot) is below :data:`HIDDEN_SHARE` of the frame's median: no
source sees it well. Turning away hides the far limbs for most of the time, but a move's
own limbs hide each other for moments too, so a hidden limb needs half the window
(:data:`HIDDEN_SHOW`; simulator, 2.5 m, five exercises, two people: the most of any 3 s a
limb is hidden, facing the camera 0-0.32, turned 45° up to 0.53, 60° 0.50-0.94, 80°
0.54-1.0). The turn itself is hard to read off a skeleton whose far side is a guess. A webcam's
distances are the pose model's guess of the person's size, so without depth the distance
is not judged.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from pipeline.camera import CameraRig, Intrinsics
from pipeline.coach.features import heading_frames
from pipeline.skeleton import JOINTS

WINDOW_S = 3.0  # conditions are judged over this much of the stream
HISTORY_S = 12.0  # frames are kept this long, for what a rep's frames showed (the longest rep)
MIN_SPAN_S = 1.0  # ... once the person has been seen for this long
SHOW_SHARE = 0.2  # advice is given when its condition holds in this share of the window
CLEAR_SHARE = 0.05  # ... and held until it holds in less than this share
HIDDEN_SHOW, HIDDEN_CLEAR = 0.5, 0.2  # the same for a hidden limb: a limb is hidden for
# moments in many moves done facing the camera (a squat's arms: up to 0.32 of 3 s), for
# most of the time turned 60° away (0.5-0.94) or more
EDGE_SHARE = 0.02  # a joint this near an image edge (share of the image) is at it
DEPTH_RANGE_M = (0.5, 4.5)  # Kinect v2 depth range (SENSORS.md)
FAR_M = 4.0  # beyond this, closer (the bench: abnormal 1.8 % at 4 m, 17 % at 4.5 m)
HIDDEN_SHARE = 0.2  # a joint the fit trusts less than this share of the frame's median

PARTS = {
    "head": ("head",),
    "hands": ("left_hand", "right_hand"),
    "elbows": ("left_elbow", "right_elbow"),
    "feet": ("left_foot", "right_foot"),
    "knees": ("left_knee", "right_knee"),
}
"""The body parts advice names, most telling first; a part is out when any of its joints is."""

LIMBS = {
    "left arm": ("left_elbow", "left_hand"),
    "right arm": ("right_elbow", "right_hand"),
    "left leg": ("left_knee", "left_foot"),
    "right leg": ("right_knee", "right_foot"),
}
PART_JOINTS = {part: [JOINTS.index(j) for j in joints] for part, joints in PARTS.items()}
LIMB_JOINTS = {limb: [JOINTS.index(j) for j in joints] for limb, joints in LIMBS.items()}
NAMED_JOINTS = {**PARTS, **LIMBS}


def joints_of(unseen: list[str]) -> frozenset[str]:
    """The joints of the parts and limbs named in ``unseen`` (as :meth:`FramingTracker.
    unseen_between` names them)."""
    return frozenset(joint for name in unseen for joint in NAMED_JOINTS[name])


@dataclass(frozen=True)
class Framing:
    """The person in the camera's view over the last :data:`WINDOW_S`."""

    distance_m: float | None  # the spine base's depth (None: no depth, or nobody seen)
    out_of_view: list[str] = field(default_factory=list)  # parts out in ≥ SHOW_SHARE
    hidden: list[str] = field(default_factory=list)  # limbs hidden in ≥ HIDDEN_SHOW
    advice: str | None = None

    def to_json(self) -> dict:
        return {
            "distance_m": None if self.distance_m is None else round(self.distance_m, 2),
            "out_of_view": self.out_of_view,
            "hidden": self.hidden,
            "advice": self.advice,
        }


@dataclass(frozen=True)
class _Look:
    """One frame: each joint's edge it is out at (None: in view), the limbs hidden, the
    distance, those edges again for only the joints the fit barely trusts, and the
    person's left (which way "move to your left" is)."""

    edges: tuple[str | None, ...]
    hidden: frozenset[str]
    distance_m: float
    lost: tuple[str | None, ...]  # the edges of the joints the fit barely trusts as well
    left: np.ndarray  # (3,), level (NaN: neither hips nor shoulders seen)


def out_of_view(positions: np.ndarray, rig: CameraRig, depth: bool) -> list[str | None]:
    """Per joint of ``positions`` (15, 3), depth camera frame: the image edge it is beyond
    or at ("top", "bottom", "left", "right"), "near" or "far" when outside the depth
    range (or behind the camera: "near"), or None when in view; NaN joints are in view
    (nothing to say)."""
    edges = _edges(rig.color.project(rig.depth_to_color(positions)), rig.color)
    if depth:
        edges = np.where(edges == "", _edges(rig.depth.project(positions), rig.depth), edges)
        z = positions[:, 2]
        with np.errstate(invalid="ignore"):
            edges = np.where(edges == "", np.where(z < DEPTH_RANGE_M[0], "near", ""), edges)
            edges = np.where(edges == "", np.where(z > DEPTH_RANGE_M[1], "far", ""), edges)
    seen = np.isfinite(positions).all(axis=1)
    return [str(e) if ok and e else None for e, ok in zip(edges, seen, strict=True)]


EDGES = np.array(["top", "bottom", "left", "right"])


def _edges(pixels: np.ndarray, image: Intrinsics) -> np.ndarray:
    """(J,) the edge of ``image`` each pixel (J, 2) is beyond or within EDGE_SHARE of, ""
    where none, "near" where the point is behind the camera (no pixel)."""
    u, v = pixels[:, 0] / image.width, pixels[:, 1] / image.height
    beyond = np.nan_to_num(np.stack([-v, v - 1, -u, u - 1], axis=1), nan=-np.inf)
    edges = np.where(beyond.max(axis=1) > -EDGE_SHARE, EDGES[np.argmax(beyond, axis=1)], "")
    return np.where(np.isfinite(pixels).all(axis=1), edges, "near")


def barely_trusted(confidence: np.ndarray) -> np.ndarray:
    """(J,) the joints the fit trusts less than :data:`HIDDEN_SHARE` of the frame's median:
    no source sees them well."""
    confidence = np.nan_to_num(np.asarray(confidence, dtype=np.float64))
    return confidence < HIDDEN_SHARE * float(np.median(confidence))


def hidden_limbs(confidence: np.ndarray, edges: list[str | None]) -> frozenset[str]:
    """The limbs (``LIMBS``) in view that the fit barely trusts (:data:`HIDDEN_SHARE`)."""
    return _hidden_of(barely_trusted(confidence), edges)


def _hidden_of(low: np.ndarray, edges: list[str | None]) -> frozenset[str]:
    """:func:`hidden_limbs` of the joints already found barely trusted (``low``)."""
    return frozenset(
        limb
        for limb, joints in LIMB_JOINTS.items()
        if any(low[j] and edges[j] is None for j in joints)
    )


class FramingTracker:
    """Feed :meth:`push` once per frame of a camera source; :attr:`framing` (worked out
    when asked, e.g. with each status) says what to do."""

    def __init__(self) -> None:
        self.looks: deque[tuple[float, _Look]] = deque()
        self._advice_kind: str | None = None  # the advice given now, held (module docstring)

    def push(
        self,
        positions: np.ndarray,
        confidence: np.ndarray,
        rig: CameraRig,
        depth: bool,
        timestamp: float,
    ) -> None:
        positions = np.asarray(positions, dtype=np.float64)
        while self.looks and timestamp - self.looks[0][0] > HISTORY_S:
            self.looks.popleft()
        if np.isfinite(positions).all(axis=1).sum() >= len(JOINTS) // 2:  # somebody there
            edges = out_of_view(positions, rig, depth)
            low = barely_trusted(confidence)
            look = _Look(
                tuple(edges),
                _hidden_of(low, edges),
                float(positions[JOINTS.index("spine_base"), 2]) if depth else np.nan,
                tuple(e if lost else None for e, lost in zip(edges, low, strict=True)),
                heading_frames(positions[None])[0][:, 0],  # the person's left, level
            )
            self.looks.append((timestamp, look))

    def unseen_between(self, start: float, end: float) -> list[str]:
        """What a rep was judged without: the body parts out of view and barely trusted by
        the fit (``PARTS``, :func:`barely_trusted`) in at least :data:`SHOW_SHARE` of the
        frames from ``start`` to ``end`` (stream seconds), and the limbs hidden (``LIMBS``)
        in :data:`HIDDEN_SHOW` of them. Out of view alone is not enough: a part one source
        still sees is measured (a tall person's pressed hands 2.5 m from a Kinect, above
        the colour image but in the depth image, whose body tracking keeps them: fused 21
        mm from the simulator's truth, median, none 100 mm off). On the simulator (eight
        sessions at 1.5 and 2.5 m; hands, elbows, feet and the head out of view): barely
        trusted, 130 mm off (median) and 59 % of them more than 100 mm; trusted, 24 mm and
        0.4 %."""
        looks = [look for t, look in self.looks if start <= t <= end]
        if not looks:
            return []
        lost = _parts(looks, lost=True).items()
        parts = [part for part, (share, _) in lost if share >= SHOW_SHARE]
        return parts + [limb for limb, share in _hidden(looks).items() if share >= HIDDEN_SHOW]

    @property
    def framing(self) -> Framing:
        if not self.looks:
            self._advice_kind = None
            return Framing(None)
        now = self.looks[-1][0]
        recent = [(t, look) for t, look in self.looks if now - t <= WINDOW_S]
        if now - recent[0][0] < MIN_SPAN_S:
            self._advice_kind = None
            return Framing(None)
        looks = [look for _, look in recent]
        depths = [k.distance_m for k in looks if np.isfinite(k.distance_m)]
        distance = float(np.median(depths)) if depths else None
        parts, hidden = _parts(looks), _hidden(looks)
        candidates = _candidates(looks, distance, parts, hidden)
        shown = [kind for kind, (share, _) in candidates.items() if share >= _show(kind)]
        held = candidates.get(self._advice_kind) if self._advice_kind else None
        if held is not None and held[0] >= _clear(self._advice_kind):
            kind = self._advice_kind  # held until its condition has mostly gone
        else:
            kind = shown[0] if shown else None
        self._advice_kind = kind
        out = [part for part, (share, _) in parts.items() if share >= SHOW_SHARE]
        limbs = [limb for limb, share in hidden.items() if share >= HIDDEN_SHOW]
        return Framing(distance, out, limbs, candidates[kind][1] if kind else None)


def _parts(looks: list[_Look], lost: bool = False) -> dict[str, tuple[float, str | None]]:
    """Per body part: the share of frames it is out of view (``lost``: and barely
    trusted), and the edge most often."""
    out = {}
    for part, indices in PART_JOINTS.items():
        views = [k.lost if lost else k.edges for k in looks]
        edges = [next((v[i] for i in indices if v[i]), None) for v in views]
        seen = [e for e in edges if e is not None]
        common = max(set(seen), key=seen.count) if seen else None
        out[part] = (len(seen) / len(looks), common)
    return out


def _candidates(
    looks: list[_Look],
    distance: float | None,
    parts: dict[str, tuple[float, str | None]],
    hidden: dict[str, float],
) -> dict[str, tuple[float, str]]:
    """Each piece of advice that applies, by kind, with the share of frames it holds in,
    in order of what to fix first: a part out of view (the one out most), then the
    distance, then a hidden limb."""
    candidates: dict[str, tuple[float, str]] = {}
    out = [(share, part, edge) for part, (share, edge) in parts.items() if edge]
    if out:
        share, part, edge = max(out, key=lambda item: item[0])
        candidates["view"] = (share, _view_advice(part, edge, looks))
    if distance is not None:
        far = float(np.mean([k.distance_m > FAR_M for k in looks]))
        candidates["far"] = (
            far,
            f"Step closer: you are {distance:.1f} m away (best 2-{FAR_M:.0f} m)",
        )
    if hidden:
        limb, share = max(hidden.items(), key=lambda item: item[1])
        candidates["hidden"] = (share, f"Turn toward the camera: it cannot see your {limb} well")
    return candidates


def _show(kind: str) -> float:
    return HIDDEN_SHOW if kind == "hidden" else SHOW_SHARE


def _clear(kind: str) -> float:
    return HIDDEN_CLEAR if kind == "hidden" else CLEAR_SHARE


def _hidden(looks: list[_Look]) -> dict[str, float]:
    """Per limb hidden in any of ``looks``, the share of them it is hidden in."""
    return {
        limb: float(np.mean([limb in k.hidden for k in looks]))
        for limb in LIMBS
        if any(limb in k.hidden for k in looks)
    }


def _view_advice(part: str, edge: str, looks: list[_Look]) -> str:
    """What to do about ``part`` leaving the view at ``edge`` (:func:`out_of_view`): step
    back from the top or the bottom or when too near, closer when beyond the depth range,
    move sideways from a side."""
    verb, be = ("leaves", "is") if part == "head" else ("leave", "are")
    if edge == "near":
        return f"Step back: your {part} {be} too near the camera"
    if edge == "far":
        return f"Step closer: your {part} {be} beyond the depth camera's range"
    if edge in ("top", "bottom"):
        return f"Step back: your {part} {verb} the {edge} of the view"
    # +X is the image's right (pipeline.camera projects u = cx + fx·x/z); is it their left?
    lefts = np.array([k.left for k in looks if np.isfinite(k.left).all()])
    left_x = float(lefts[:, 0].mean()) if len(lefts) else -1.0  # facing: their left at -X
    theirs = "left" if (left_x > 0) == (edge == "right") else "right"
    other = "right" if theirs == "left" else "left"
    return f"Move to your {other}: your {part} {verb} the view on your {theirs}"
