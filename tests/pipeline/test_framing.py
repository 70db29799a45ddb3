"""Framing: parts out of the camera's view, hidden limbs and distance, and the advice given,
on a standing skeleton placed in front of the simulator's Kinect v2 rig."""

import numpy as np
import pytest

from pipeline.camera import CameraRig
from pipeline.framing import FramingTracker, hidden_limbs, joints_of, out_of_view
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import JOINTS

RIG = CameraRig()
FPS = 30.0


@pytest.fixture(scope="module")
def standing() -> np.ndarray:
    """A person standing 2.5 m from the camera, facing it (the simulator's truth)."""
    return SimulatedSession(SessionSpec(exercise="deep_squat", reps=1, seed=3)).truth[0]


def _placed(skeleton: np.ndarray, distance: float, sideways: float = 0.0) -> np.ndarray:
    moved = skeleton.copy()
    moved[:, 2] += distance - skeleton[JOINTS.index("spine_base"), 2]
    moved[:, 0] += sideways
    return moved


def _advice(frames: list[np.ndarray], depth: bool = True, confidence=None) -> FramingTracker:
    tracker = FramingTracker()
    for i, positions in enumerate(frames):
        seen = np.ones(len(JOINTS)) if confidence is None else confidence[i]
        tracker.push(positions, seen, RIG, depth, i / FPS)
    return tracker


def test_a_person_2_5_m_away_facing_the_camera_is_told_nothing(standing):
    framing = _advice([standing] * 90).framing
    assert framing.advice is None and framing.out_of_view == [] and framing.hidden == []
    assert framing.distance_m == pytest.approx(2.5, abs=0.1)


def test_hands_raised_out_of_the_top_of_the_view_ask_to_step_back(standing):
    """1.2 m away the colour image ends about 1.4 m above the floor: hands pressed
    overhead are out at the top in half the frames (a press's top), the head always."""
    near = _placed(standing, 1.2)
    pressed = near.copy()
    for side in ("left", "right"):
        shoulder = near[JOINTS.index(f"{side}_shoulder")]
        pressed[JOINTS.index(f"{side}_elbow")] = shoulder + np.array([0, 0.3, 0])
        pressed[JOINTS.index(f"{side}_hand")] = shoulder + np.array([0, 0.6, 0])
    edges = out_of_view(pressed, RIG, depth=True)
    assert edges[JOINTS.index("left_hand")] == edges[JOINTS.index("right_hand")] == "top"
    framing = _advice([pressed, near] * 45).framing
    assert framing.advice is not None and framing.advice.startswith("Step back: your ")
    assert "top of the view" in framing.advice
    assert {"hands", "head"} <= set(framing.out_of_view)


def test_a_person_beyond_4_m_is_asked_to_step_closer_unless_only_a_webcam_guesses_it(
    standing,
):
    far = _placed(standing, 4.4)
    assert _advice([far] * 90).framing.advice == "Step closer: you are 4.4 m away (best 2-4 m)"
    webcam = _advice([far] * 90, depth=False).framing
    assert webcam.advice is None and webcam.distance_m is None
    beyond = _placed(standing, 4.4)  # the feet beyond the depth camera's 4.5 m, the rest not
    beyond[[JOINTS.index("left_foot"), JOINTS.index("right_foot")], 2] = 4.6
    edges = out_of_view(beyond, RIG, depth=True)
    assert edges[JOINTS.index("left_foot")] == "far" and edges[JOINTS.index("spine_base")] is None
    assert _advice([beyond] * 90).framing.advice.startswith("Step closer: your feet are beyond")


def test_a_body_leaving_the_side_of_the_view_is_told_which_way_to_move(standing):
    """The camera's +X is the image's right and, facing it, the person's right: a person
    stepped 1.6 m to +X has their right hand out of the image and should move to their
    left; turned to face away, the same place is their left."""
    aside = _placed(standing, 2.5, sideways=1.6)
    assert out_of_view(aside, RIG, depth=True)[JOINTS.index("right_hand")] == "right"
    assert _advice([aside] * 90).framing.advice == (
        "Move to your left: your hands leave the view on your right"
    )
    turned = aside.copy()
    centre = aside[JOINTS.index("spine_base")]
    turned[:, [0, 2]] = 2 * centre[[0, 2]] - aside[:, [0, 2]]  # half a turn about the spine
    advice = _advice([turned] * 90).framing.advice
    assert advice == "Move to your right: your hands leave the view on your left"


def test_a_limb_no_source_sees_well_asks_to_turn_toward_the_camera(standing):
    confidence = np.ones((90, len(JOINTS)))
    confidence[:, JOINTS.index("right_elbow")] = 0.05  # the far elbow, turned away
    framing = _advice([standing] * 90, confidence=confidence).framing
    assert framing.hidden == ["right arm"]
    assert framing.advice == "Turn toward the camera: it cannot see your right arm well"
    assert hidden_limbs(np.ones(len(JOINTS)), [None] * len(JOINTS)) == frozenset()


def test_a_moment_out_of_view_says_nothing_and_advice_given_is_held_until_fixed(standing):
    """Five frames (a glitch, one reach) in three seconds say nothing; advice given stays
    while the condition holds in at least a twentieth of the window, not flickering off
    between a press's reps."""
    far = _placed(standing, 4.4)
    assert _advice([far] * 5 + [standing] * 85).framing.advice is None
    tracker = _advice([far] * 30 + [standing] * 30)  # far a half of the window: advised
    assert tracker.framing.advice.startswith("Step closer")
    for i in range(60, 110):  # 50 frames near: far now 10 of 90, a ninth of the window
        tracker.push(standing, np.ones(len(JOINTS)), RIG, True, i / FPS)
    assert tracker.framing.advice.startswith("Step closer")
    for i in range(110, 200):
        tracker.push(standing, np.ones(len(JOINTS)), RIG, True, i / FPS)
    assert tracker.framing.advice is None


def test_nobody_seen_or_nan_joints_neither_advise_nor_break_it(standing):
    assert _advice([np.full((len(JOINTS), 3), np.nan)] * 90).framing.advice is None
    holes = standing.copy()
    holes[[JOINTS.index("left_hand"), JOINTS.index("head")]] = np.nan
    assert _advice([holes] * 90).framing.advice is None
    assert _advice([]).framing.distance_m is None


def test_what_a_rep_was_judged_without_is_read_off_its_own_frames(standing):
    """Hands out of view and lost in half of a rep's frames, an arm hidden in all of the
    next's: each rep names its own, from the frames kept (12 s), not the last 3 s. Out of
    view but still trusted (another source sees it) is no part judged without, though the
    person is still told to step back."""
    near = _placed(standing, 1.2)
    pressed = near.copy()
    for side in ("left", "right"):
        pressed[JOINTS.index(f"{side}_hand")] = near[JOINTS.index(f"{side}_shoulder")] + np.array(
            [0, 0.6, 0]
        )
    seen = np.ones(len(JOINTS))
    lost = seen.copy()  # what no source sees, the fit barely trusts
    lost[[JOINTS.index(j) for j in ("head", "left_hand", "right_hand")]] = 0.05
    arm_hidden = seen.copy()
    arm_hidden[JOINTS.index("left_hand")] = 0.0
    tracker, tracked = FramingTracker(), FramingTracker()
    for i in range(150):  # 0-5 s: a press close to the camera
        tracker.push(pressed if i % 2 else near, lost, RIG, True, i / FPS)
        tracked.push(pressed if i % 2 else near, seen, RIG, True, i / FPS)
    for i in range(150, 300):  # 5-10 s: at 2.5 m, the left hand hidden
        tracker.push(standing, arm_hidden, RIG, True, i / FPS)
    assert {"hands", "head"} <= set(tracker.unseen_between(0.0, 5.0))
    assert tracker.unseen_between(5.0, 10.0) == ["left arm"]
    assert tracker.unseen_between(20.0, 25.0) == []
    assert tracked.unseen_between(0.0, 5.0) == []
    assert tracked.framing.advice.startswith("Step back: ")
    # ... and the joints a live rep's cues must not speak of (RepResult.judged_without)
    assert joints_of(["hands", "left arm"]) == {"left_hand", "right_hand", "left_elbow"}
    assert joints_of([]) == frozenset()
