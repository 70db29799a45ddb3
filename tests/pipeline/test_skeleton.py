import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pipeline import skeleton
from pipeline.skeleton import (
    BLAZEPOSE33,
    BONES,
    COCO18,
    JOINTS,
    KINECT_V2_25,
    LAYOUTS,
    MIRROR,
    PARENTS,
    UIPRMD22,
    bone_lengths,
    get_layout,
    joint_index,
    mirror_positions,
)


def test_kinefit15_tree_is_rooted_and_ordered():
    assert len(JOINTS) == 15 and PARENTS[0] == -1
    assert all(0 <= p < c for c, p in enumerate(PARENTS) if c)
    assert len(BONES) == 14
    assert JOINTS[PARENTS[joint_index("left_hand")]] == "left_elbow"
    assert JOINTS[PARENTS[joint_index("right_foot")]] == "right_knee"


def test_mirror_swaps_sides_and_keeps_centre():
    assert (MIRROR[MIRROR] == np.arange(15)).all()
    assert JOINTS[MIRROR[joint_index("left_knee")]] == "right_knee"
    for centre in ("spine_base", "spine_shoulder", "head"):
        assert MIRROR[joint_index(centre)] == joint_index(centre)


@given(st.integers(0, 2**32 - 1))
def test_mirror_is_an_involution_that_keeps_bone_lengths(seed):
    pos = np.random.default_rng(seed).normal(size=(4, 15, 3))
    twice = mirror_positions(mirror_positions(pos))
    np.testing.assert_allclose(twice, pos)
    lengths = bone_lengths(pos)
    mirrored = bone_lengths(mirror_positions(pos))
    np.testing.assert_allclose(
        mirrored, lengths[..., skeleton.mirror_permutation(skeleton.BONE_NAMES)]
    )


def test_mirror_permutation_of_every_layout_is_an_involution():
    for layout in LAYOUTS.values():
        perm = skeleton.mirror_permutation(layout.joints)
        assert (perm[perm] == np.arange(layout.n_joints)).all(), layout.name


def test_unknown_names_are_clear_errors():
    with pytest.raises(KeyError, match="known: kinefit15"):
        get_layout("openpose_body25")
    with pytest.raises(KeyError, match="unknown kinefit15 joint"):
        joint_index("left_toe")


def _frame(layout, rng):
    return rng.normal(size=(3, layout.n_joints, 3)), rng.uniform(
        0.1, 1.0, size=(3, layout.n_joints)
    )


@pytest.mark.parametrize("layout", [KINECT_V2_25, UIPRMD22])
def test_direct_layouts_pick_the_named_joints(layout):
    rng = np.random.default_rng(0)
    pos, conf = _frame(layout, rng)
    out, out_conf = layout.to_kinefit15(pos, conf)
    names = {"kinect_v2_25": "wrist_left", "uiprmd22": "left_hand"}
    src = layout.joints.index(names[layout.name])
    np.testing.assert_array_equal(out[:, joint_index("left_hand")], pos[:, src])
    np.testing.assert_array_equal(out_conf[:, joint_index("left_hand")], conf[:, src])


@pytest.mark.parametrize("layout", [COCO18, BLAZEPOSE33])
def test_midpoint_layouts_derive_spine_base_from_the_hips(layout):
    rng = np.random.default_rng(1)
    pos, conf = _frame(layout, rng)
    out, out_conf = layout.to_kinefit15(pos, conf)
    lh, rh = layout.joints.index("left_hip"), layout.joints.index("right_hip")
    np.testing.assert_allclose(out[:, 0], (pos[:, lh] + pos[:, rh]) / 2)
    np.testing.assert_allclose(out_conf[:, 0], np.minimum(conf[:, lh], conf[:, rh]))


def test_missing_source_joint_gives_nan_and_zero_confidence():
    rng = np.random.default_rng(2)
    pos, conf = _frame(BLAZEPOSE33, rng)
    conf[1, BLAZEPOSE33.joints.index("left_hip")] = 0.0
    out, out_conf = BLAZEPOSE33.to_kinefit15(pos, conf)
    assert np.isnan(out[1, 0]).all() and out_conf[1, 0] == 0
    assert np.isnan(out[1, joint_index("left_hip")]).all()
    assert np.isfinite(out[0]).all()


def test_head_falls_back_to_the_nose_when_an_ear_is_hidden():
    rng = np.random.default_rng(3)
    pos, conf = _frame(COCO18, rng)
    conf[0, COCO18.joints.index("left_ear")] = 0.0
    out, _ = COCO18.to_kinefit15(pos, conf)
    np.testing.assert_array_equal(out[0, joint_index("head")], pos[0, COCO18.joints.index("nose")])
    ears = [COCO18.joints.index(e) for e in ("left_ear", "right_ear")]
    np.testing.assert_allclose(out[1, joint_index("head")], pos[1, ears].mean(axis=0))


@pytest.mark.parametrize("layout", list(LAYOUTS.values()), ids=list(LAYOUTS))
def test_the_mapping_is_its_per_joint_definition_to_the_bit(layout):
    """Per kinefit15 joint, the first group whose joints are all present, averaged, its
    confidence the group's lowest: sequences and single frames, 2D and 3D, float32 and
    float64, joints missing or unsure."""
    rng = np.random.default_rng(7)
    index = {name: i for i, name in enumerate(layout.joints)}
    for trial in range(40):
        frames, dims = (1, 25)[trial % 2], (2, 3)[trial % 3 > 0]
        dtype = (np.float32, np.float64)[trial % 4 > 1]
        positions = rng.normal(size=(frames, layout.n_joints, dims)).astype(dtype)
        positions[rng.random(positions.shape[:2]) < 0.05] = np.nan
        confidence = rng.choice([0.0, 0.3, 1.0], positions.shape[:2]).astype(dtype)
        expected_pos = np.full((frames, 15, dims), np.nan)
        expected_conf = np.zeros((frames, 15))
        for t in range(frames):
            for k, groups in enumerate(layout.sources):
                for group in groups:
                    cols = [index[name] for name in group]
                    if (confidence[t, cols] > 0).all():
                        expected_pos[t, k] = positions[t, cols].mean(axis=0)
                        expected_conf[t, k] = confidence[t, cols].min()
                        break
        got_pos, got_conf = layout.to_kinefit15(positions, confidence)
        np.testing.assert_array_equal(got_pos, expected_pos)
        np.testing.assert_array_equal(got_conf, expected_conf)
