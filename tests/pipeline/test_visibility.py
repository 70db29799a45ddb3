"""Visibility from the fitted pose: poses where the answer is known."""

import numpy as np

from pipeline.kinematics import BodyModel, Kinematics
from pipeline.skeleton import JOINTS, joint_index
from pipeline.visibility import occlusion_depth, visibility
from tests.pipeline import numpy_geometry

EYE = np.zeros(3)


def _standing(yaw_deg: float, distance: float = 3.0, **angles) -> np.ndarray:
    """A standing average adult ``distance`` m in front of the camera, turned by ``yaw_deg``
    (0: facing it), with extra bone angles {joint name: (α, β, γ)}."""
    kinematics = Kinematics()
    all_angles = np.zeros((len(JOINTS), 3))
    all_angles[0] = (0.0, np.pi + np.radians(yaw_deg), 0.0)
    for name, value in angles.items():
        all_angles[joint_index(name)] = value
    theta = kinematics.theta_from_angles(np.array([0.0, 0.0, distance]), all_angles)
    return kinematics.forward(theta, BodyModel.average()).positions


def test_facing_the_camera_every_joint_is_seen():
    pose = _standing(0.0)
    assert (occlusion_depth(pose, EYE) == 0).all()
    assert (visibility(pose, EYE) == 1).all()


def test_side_on_the_far_shoulder_and_hip_are_hidden_the_near_ones_seen():
    pose = _standing(90.0)
    seen = visibility(pose, EYE)
    for joint in ("shoulder", "hip"):
        left, right = joint_index(f"left_{joint}"), joint_index(f"right_{joint}")
        far, near = (left, right) if pose[left, 2] > pose[right, 2] else (right, left)
        assert seen[far] == 0, joint
        # the near hip is partly behind the near arm hanging beside it
        assert seen[near] == 1 if joint == "shoulder" else seen[near] > 0.3, joint
    assert seen[joint_index("head")] == 1


def test_the_answer_follows_the_camera():
    """Seen from behind, the side that was far is the near one."""
    pose = _standing(90.0)
    behind = np.array([0.0, 0.0, 6.0])
    front, back = visibility(pose, EYE), visibility(pose, behind)
    for name in ("left_shoulder", "right_shoulder"):
        j = joint_index(name)
        assert front[j] + back[j] == 1


def test_missing_joints_are_nan_and_count_as_seen():
    pose = _standing(90.0)
    pose[joint_index("left_hand")] = np.nan
    depth = occlusion_depth(pose, EYE)
    assert np.isnan(depth[joint_index("left_hand")])
    assert visibility(pose, EYE)[joint_index("left_hand")] == 1


def test_the_compiled_depths_are_numpys_bit_for_bit():
    """Turned poses with noise and missing joints, two eyes: the same depths as NumPy's
    broadcast formulation gave (the fuser's figures depend on them)."""
    rng = np.random.default_rng(3)
    eyes = np.array([[0.0, 0.0, 0.0], [0.052, 0.0, 0.0]])
    hidden = 0
    for yaw in (0.0, 30.0, 60.0, 90.0):
        for _ in range(10):
            pose = _standing(yaw) + rng.normal(0.0, 0.03, (len(JOINTS), 3))
            pose[rng.uniform(size=len(JOINTS)) < 0.1] = np.nan
            depth = occlusion_depth(pose, eyes)
            assert depth.tobytes() == numpy_geometry.occlusion_depth(pose, eyes).tobytes()
            hidden += int((depth > 0).sum())
    assert hidden > 50
