"""A rep ends where it began: the floor travel of pelvis and feet, and the live coach not
counting a walk."""

import numpy as np

from pipeline.coach.travel import MAX_TRAVEL, floor_places, travel, walked
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import joint_index

PELVIS, NECK = joint_index("spine_base"), joint_index("spine_shoulder")
LEFT_FOOT, RIGHT_FOOT = joint_index("left_foot"), joint_index("right_foot")


def _standing(frames: int = 40) -> np.ndarray:
    """A still body at the origin of the floor, trunk 0.5 m, feet 0.3 m apart."""
    positions = np.zeros((frames, 15, 3))
    positions[:, PELVIS] = [0.0, 1.0, 3.0]
    positions[:, NECK] = [0.0, 1.5, 3.0]
    positions[:, LEFT_FOOT] = [0.15, 0.05, 3.0]
    positions[:, RIGHT_FOOT] = [-0.15, 0.05, 3.0]
    return positions


def test_a_body_that_walks_travels_in_trunk_lengths():
    positions = _standing()
    positions += np.linspace(0.0, 0.5, len(positions))[:, None, None] * [1.0, 0.0, 0.0]
    # 0.5 m over 40 frames with a 0.5 m trunk; the ends are the medians of frames 0-4 and
    # 35-39 (frames 2 and 37): 35/39 of a metre in trunk lengths
    assert abs(travel(floor_places(positions)) - 35 / 39) < 1e-9
    assert walked(floor_places(positions))


def test_a_lunge_or_rising_from_a_chair_is_no_walk():
    lunge = _standing()
    out = np.sin(np.linspace(0.0, np.pi, len(lunge))) * 0.6  # a foot out and back
    lunge[:, LEFT_FOOT, 0] += out
    lunge[:, PELVIS, 0] += out / 2
    assert travel(floor_places(lunge)) < 0.05
    rising = _standing()
    rising[:, PELVIS, 2] -= np.linspace(0.0, 0.4, len(rising))  # the pelvis over the feet
    assert travel(floor_places(rising)) < 0.05  # the feet stay: 0.8 trunk lengths by the pelvis


def test_travel_of_unseen_ends_is_none_and_never_nan():
    positions = _standing()
    positions += np.linspace(0.0, 2.0, len(positions))[:, None, None] * [1.0, 0.0, 0.0]
    confidence = np.ones((len(positions), 15))
    confidence[-10:] = 0.0  # the body lost before the span ends
    assert travel(floor_places(positions, confidence)) == 0.0
    assert travel(np.empty((0, 5))) == 0.0
    assert not walked(np.full((30, 5), np.nan))


def test_a_simulated_walk_in_travels_and_its_reps_do_not():
    session = SimulatedSession(SessionSpec(exercise="lateral_raise", reps=2, seed=8, walk_in=True))
    places = floor_places(session.truth)
    first = session.motion.reps[0][0]
    assert travel(places[:first]) > 2 * MAX_TRAVEL
    for start, end in session.motion.reps:
        assert travel(places[start : end + 1]) < MAX_TRAVEL / 4
