"""The template ghost: a reference rep of the current exercise, played at the user's phase.

INPUT per frame: the fused kinefit15 skeleton. OUTPUT: the template's pose at the matching
phase, placed beside the user's spot and turned to face as they do, its main joint angle, the
phase (0-1) and each joint's deviation from it (metres, the template scaled to the user's
size). The ghost moves as in the template (it squats, the user's spot stays), with its feet
on the floor the user stands on.

Deviation compares *movements*, segment by segment (:meth:`Ghost._difference`), in the
template's heading, less the difference the two had while both were at rest. How a person
holds their hands or sets their feet at rest says more about them than about the rep (the
coach's form model leaves the held posture out for the same reason): compared pose to pose,
a simulated person standing still showed their hands 15-26 cm "off" the template's, red on
the avatar. Until the user has been seen at rest, poses are compared.

Phase: the template's main angle (:func:`~app.angles.main_angle`) is a curve over the rep;
the live angle is matched to it online, searching a little behind and further ahead of the
last match, on the template's way out until the user turns back and then on its way back,
so the ghost moves forward through a rep. Once the template's rep is over
(back within ``REST_SHARE`` of its start after the turning point) the ghost holds it until
the user sets off again, and then starts over (a template that ends a little off its start
pose was restarted while the user was still rising, 10-20 cm off for the rest of the rep);
while the user is at rest it shows its start or end pose, whichever the user is nearer.
Cheap (a few numpy ops per frame) and needs no segmentation, so it follows the user from the
first frame of a rep, not after it ends.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.angles import angle_name, joint_angles, main_angle
from pipeline.coach.form import running_median
from pipeline.coach.templates import TemplateLibrary
from pipeline.median import nanmedian
from pipeline.skeleton import BONES, bone_lengths, mirror_positions

ROOT, LEFT_HIP, RIGHT_HIP = 0, 9, 12
PARENT_OF, CHILDREN = (list(ends) for ends in zip(*BONES, strict=True))
FEET = [11, 14]
BEHIND, AHEAD = 3, 10  # template frames searched around the last match
REST_SHARE = 0.15  # within this share of the range from the start pose: at rest
RESTART_SHARE = 0.05  # moving this share of the range away from rest again: a new rep
TURN_SHARE = 0.1  # back this share of the range from the deepest: the user turned back
TURN_FRAMES = 3  # ... for this many frames in a row (a one-frame dip is no turn)
ANCHOR_SMOOTHING = 0.02  # per-frame EWMA of the user's spot (x, z) and floor (lowest foot)
STEADY_FRAMES = 5  # the template's running median (a sixth of a second at 30 Hz)
REST_SMOOTHING = 0.1  # per-frame EWMA of the held posture (about a third of a second)
POSTURE_STEP_M = 0.02  # ... whose steps are held to this length (a glitch is not posture)
SIDE_SWITCH_SHARE = 0.25  # the other limb's main angle this share of the range further out
ONE_SIDED_SHARE = 0.5  # a template whose other limb moves less than this share is one-sided


@dataclass(frozen=True)
class GhostFrame:
    positions: np.ndarray  # (15, 3) the template's pose, placed at the user's spot
    deviation: np.ndarray  # (15,) metres from the user's pose, root-centred; NaN unknown
    angle_name: str
    angle: float  # the user's main angle, degrees
    ghost_angle: float  # the template's at the matched phase
    phase: float  # 0-1 through the template rep
    template: str


@dataclass(frozen=True)
class _Reference:
    """A template rep as the ghost plays it, recorded or mirrored."""

    positions: np.ndarray  # (T, 15, 3)
    index: int  # its main angle (ANGLES)
    curve: np.ndarray  # (T,) that angle, degrees
    range: float
    turn: int  # the frame furthest from the start
    set_off: int  # the last frame at rest before it
    back: int  # the first frame back at rest after it
    heading: float
    bones: np.ndarray  # (14,) median bone lengths


def _reference(positions: np.ndarray) -> _Reference:
    index = main_angle(positions)
    curve = joint_angles(positions)[:, index]
    curve = np.where(np.isfinite(curve), curve, np.nanmean(curve))
    span = max(float(np.ptp(curve)), 1e-6)
    turn = int(np.argmax(np.abs(curve - curve[0])))
    resting = np.abs(curve - curve[0]) < REST_SHARE * span
    back = np.flatnonzero(resting[turn:])
    with np.errstate(all="ignore"):
        bones = nanmedian(bone_lengths(positions), axis=0)  # NaN for a bone never seen
    return _Reference(
        positions,
        index,
        curve,
        span,
        turn,
        int(np.argmin(resting[: turn + 1])),
        turn + int(back[0]) if back.size else len(curve) - 1,
        _heading(positions[0]) or 0.0,
        bones,
    )


def _one_sided(recorded: _Reference, mirrored: _Reference) -> bool:
    """The template moves one limb: its main angle's twin (the mirror's main angle, read
    on the recorded rep) moves less than ``ONE_SIDED_SHARE`` as far. A squat's knees move
    alike, so its ghost never switches sides."""
    twin = joint_angles(recorded.positions)[:, mirrored.index]
    with np.errstate(all="ignore"):
        moved = float(np.nan_to_num(np.nanmax(twin) - np.nanmin(twin)))
    return mirrored.index != recorded.index and moved < ONE_SIDED_SHARE * recorded.range


def _heading(positions: np.ndarray) -> float | None:
    """Yaw (rad, about +Y) of the hips' left-right axis."""
    axis = positions[LEFT_HIP] - positions[RIGHT_HIP]
    if not np.isfinite(axis).all() or np.hypot(axis[0], axis[2]) < 1e-3:
        return None
    return float(np.arctan2(axis[2], axis[0]))


def _scale(bones: np.ndarray, template_bones: np.ndarray) -> float:
    """The user's size over the template person's: the ratio of their summed bone lengths
    over the bones seen in both. Bone lengths stay put as the body folds; the joints'
    spread about the root (the previous measure) shrinks in a squat and shrank the ghost
    with it, so a user doing the template's own rep showed 30 cm off at the bottom."""
    seen = np.isfinite(bones) & np.isfinite(template_bones)
    if not seen.any():
        return 1.0
    return float(np.clip(bones[seen].sum() / template_bones[seen].sum(), 0.7, 1.4))


def _steadied(positions: np.ndarray) -> np.ndarray:
    """The template's joints, each the median of its ``STEADY_FRAMES`` about it: a sensor's
    glitch of a frame or two in a template (the default squat's right ankle jumps 17 cm for
    two frames) is no pose to follow, and it would flash the joint red. Longer ones stay
    (the same ankle later sits off for eight frames): a longer median would clip peaks."""
    flat = positions.reshape(len(positions), -1)
    return running_median(flat, STEADY_FRAMES).reshape(positions.shape)


def _mean(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else np.inf


class Ghost:
    """Follows one exercise's first correct template; re-reads it when the library changes."""

    def __init__(self, library: TemplateLibrary) -> None:
        self.library = library
        self.exercise: str | None = None
        self._version: float | None = None
        self._template: str | None = None
        self._anchor: np.ndarray | None = None
        self._restart()
        self._refs: tuple[_Reference, ...] = ()  # the template as recorded [, mirrored]
        self._side = 0  # which of them is played

    def _load(self, exercise: str) -> bool:
        version = self.library.version
        if exercise == self.exercise and version == self._version:
            return self._template is not None
        self.exercise, self._version, self._template = exercise, version, None
        self._restart()
        templates = [t for t in self.library.templates(exercise) if t.correct]
        if not templates:
            return False
        template = templates[0]
        positions = _steadied(self.library.sequence(template).to_kinefit15().positions)
        recorded = _reference(positions)
        mirrored = _reference(mirror_positions(positions))
        self._refs = (recorded, mirrored) if _one_sided(recorded, mirrored) else (recorded,)
        self._side = 0
        self._template = template.id
        return True

    @property
    def _ref(self) -> _Reference:
        return self._refs[self._side]

    def _follow_side(self, angles: np.ndarray) -> None:
        """Play the template mirrored when the user moves the other limb (a left-leg hurdle
        step against a right-leg template): that side's main angle is further from its rest
        than the template side's by ``SIDE_SWITCH_SHARE`` of the range. Before, the ghost
        stepped with the right leg while the user stepped with the left, its phase stuck under
        0.12 (the user's right knee hardly moves) and the moving leg shown up to 47 cm off.
        ``angles``: the user's (:func:`~app.angles.joint_angles`) this frame."""
        if len(self._refs) < 2:
            return
        away = [abs(angles[r.index] - r.curve[0]) for r in self._refs]
        other = 1 - self._side
        if away[other] - away[self._side] > SIDE_SWITCH_SHARE * self._ref.range:
            self._side = other
            self._restart()  # then found on its way out, where the user is now
            ref = self._ref
            self._k = int(np.nanargmin(np.abs(ref.curve[: ref.turn + 1] - angles[ref.index])))

    def _match(self, angle: float) -> int:
        """The template frame for the user's main angle: searched near the last match, on
        the template's way out until the user turns back (``TURN_SHARE`` of the range
        below their deepest this rep, for ``TURN_FRAMES`` frames in a row: the default
        hurdle step's knee dips 14° for one frame on its way up, and the ghost jumped to its
        way back there and stayed half a rep ahead), then on its way back. One window over
        both ways let a ghost at the bottom of a squat walk back down its descent as the
        user rose (it matched the same angles there) or sit at the bottom, 80 cm off, while
        the user stood up."""
        k, ref = self._k, self._ref
        if not np.isfinite(angle):
            return k
        excursion = abs(angle - ref.curve[0])
        if k < ref.turn:
            self._deepest = max(self._deepest, excursion)
            back = self._deepest - excursion > TURN_SHARE * ref.range
            self._turned = self._turned + 1 if back else 0
            if self._turned < TURN_FRAMES:
                lo, hi = max(0, k - BEHIND), min(ref.turn + 1, k + AHEAD + 1)
                return lo + int(np.argmin(np.abs(ref.curve[lo:hi] - angle)))
            way_back = ref.curve[ref.turn : ref.back + 1]
            return ref.turn + int(np.argmin(np.abs(way_back - angle)))
        lo, hi = max(ref.turn, k - BEHIND), min(len(ref.curve), k + AHEAD + 1)
        match = lo + int(np.argmin(np.abs(ref.curve[lo:hi] - angle)))
        if match < ref.back:
            return match
        # the template's rep is over: hold it (shown at rest as it began or as it ended,
        # see step) until the user sets off again (moves away from the rest they came back to)
        self._settled = min(self._settled, excursion)
        if excursion <= self._settled + RESTART_SHARE * ref.range:
            return match
        self._settled, self._deepest, self._turned = np.inf, 0.0, 0
        return int(np.argmin(np.abs(ref.curve[: ref.turn + 1] - angle)))

    def step(self, exercise: str | None, positions: np.ndarray) -> GhostFrame | None:
        """The ghost for this frame, or None when the exercise has no correct template or
        no one is in view (the fused skeleton has no root): then the person is forgotten,
        so the next one gets a ghost at their own spot, compared with their own rest."""
        if exercise is None or not self._load(exercise):
            return None
        root = positions[ROOT]
        if not np.isfinite(root).all():
            self._forget_person()
            return None
        feet = positions[FEET, 1]
        if np.isfinite(feet).any():
            spot = np.array([root[0], np.nanmin(feet), root[2]])  # x, floor, z
            a = self._anchor
            self._anchor = spot if a is None else a + ANCHOR_SMOOTHING * (spot - a)
        angles = joint_angles(positions)
        self._follow_side(angles)
        ref = self._ref
        angle = float(angles[ref.index])
        self._k = self._match(angle)
        yaw = (_heading(positions) or ref.heading) - ref.heading
        c, s = np.cos(yaw), np.sin(yaw)
        turn = np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])
        scale = _scale(bone_lengths(positions), ref.bones)
        local = (positions - root) @ turn / scale  # the user in the template's frame and size
        at_rest = abs(angle - ref.curve[0]) < REST_SHARE * ref.range
        shown = self._k
        if at_rest and self._k >= ref.back:  # it rests as it began or as it ended
            shown = min((self._k, 0), key=lambda frame: _mean(self._deviation(local, frame)))
        if at_rest and shown <= ref.set_off:
            self._learn_posture(self._difference(local, shown))
        deviation = self._deviation(local, shown) * scale
        pose = ref.positions[shown]
        centred = (pose - pose[ROOT]) @ turn.T * scale
        placed = centred + (pose[ROOT] - ref.positions[0][ROOT]) @ turn.T * scale
        if self._anchor is not None:  # over the user's spot, its feet on their floor
            placed[:, [0, 2]] += self._anchor[[0, 2]]
            placed[:, 1] += self._anchor[1] - np.nanmin(placed[FEET, 1])
        return GhostFrame(
            placed,
            deviation,
            angle_name(ref.index),
            angle,
            float(ref.curve[shown]),
            shown / max(len(ref.curve) - 1, 1),
            self._template,
        )

    def _restart(self) -> None:
        """From the template's first frame, the user's rest not yet learnt."""
        self._k = 0
        self._settled = np.inf  # the user's closest approach to rest since the ghost's rep ended
        self._deepest = 0.0  # the user's largest main-angle excursion on this rep's way out
        self._turned = 0  # frames in a row the user has been back from their deepest
        self._posture: np.ndarray | None = None  # (15, 3) user − ghost at rest

    def _forget_person(self) -> None:
        self._anchor = None
        self._restart()

    def _difference(self, local: np.ndarray, frame: int) -> np.ndarray:
        """(15, 3) per joint, where it would be with the user's segment above it (parent →
        joint) turned as the template's at ``frame``, the segment as long as the
        template's; the root's, the user's root less the template's (0 in ``local``).
        Segment by segment, not root-centred: a user who sits back further than the
        template person in a good squat had knees and feet 10-15 cm "off" because the root
        moved, not the legs (a correct simulated squat by another person: frames with a
        joint over 15 cm 15.5 → 3.0 %)."""
        template = self._ref.positions[frame]
        mine = local[CHILDREN] - local[PARENT_OF]
        theirs = template[CHILDREN] - template[PARENT_OF]
        length = np.linalg.norm(theirs, axis=-1, keepdims=True)
        with np.errstate(all="ignore"):
            turned = mine / np.linalg.norm(mine, axis=-1, keepdims=True) * length - theirs
        difference = np.empty_like(local)
        difference[ROOT] = local[ROOT]  # 0, or NaN when the root is not seen
        difference[CHILDREN] = turned
        return difference

    def _learn_posture(self, difference: np.ndarray) -> None:
        """Follow how the user's rest pose differs from the template's start pose, each
        frame's step held to ``POSTURE_STEP_M`` per joint: a sensor glitch in the template or
        the user (the default lateral raise's right ankle sits 28 cm off for six frames
        near its start) would otherwise be learnt as posture and colour the joint all rep
        (7-12 cm, amber); a real change of how the user stands is learnt within seconds."""
        seen = np.isfinite(difference).all(axis=1)
        if not seen.any():
            return
        if self._posture is None:
            self._posture = np.full_like(difference, np.nan)
        known = np.isfinite(self._posture).all(axis=1)
        self._posture[seen & ~known] = difference[seen & ~known]
        both = seen & known
        step = difference[both] - self._posture[both]
        size = np.linalg.norm(step, axis=-1, keepdims=True)
        step *= np.minimum(1.0, POSTURE_STEP_M / np.maximum(size, 1e-12))
        self._posture[both] += REST_SMOOTHING * step

    def _deviation(self, local: np.ndarray, frame: int) -> np.ndarray:
        """(15,) metres in the template's size: how far the user's pose is from the
        template's at ``frame`` less how far it was while both were at rest (the user's
        held posture); pose against pose for a joint not yet seen at rest."""
        difference = self._difference(local, frame)
        if self._posture is None:
            return np.linalg.norm(difference, axis=-1)
        held = np.isfinite(self._posture).all(axis=1)
        moved = np.where(held[:, None], difference - self._posture, difference)
        return np.linalg.norm(moved, axis=-1)
