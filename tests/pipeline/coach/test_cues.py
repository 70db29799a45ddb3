"""Cue wording and choice: the biggest unusual deviation first, whatever the channel moves."""

from __future__ import annotations

import numpy as np

from pipeline.coach.coach import RepResult
from pipeline.coach.cues import Cue
from pipeline.coach.cues import describe as describe_cues
from pipeline.coach.features import CHANNEL_JOINTS, CHANNELS, compute_features
from pipeline.coach.templates import Template
from pipeline.skeleton import JOINTS, joint_index

NONE_USUAL = np.zeros(len(CHANNELS))


def describe(*args, **kwargs) -> list[str]:
    """The cues' words (the joints each speaks of: the test after the wording's)."""
    return [cue.text for cue in describe_cues(*args, **kwargs)]


def _diff(**values: float) -> np.ndarray:
    diff = np.zeros(len(CHANNELS))
    for name, value in values.items():
        diff[CHANNELS.index(name)] = value
    return diff


def test_a_trunk_lean_comes_before_a_smaller_knee_deviation():
    # in a squat the knees move and the trunk hardly does: still the lean is the fault
    diff = _diff(trunk_z=0.35, left_knee_angle=0.2)
    cues = describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == ["keep the chest up, lean forward less", "left knee: bend about 10° more"]


def _leaning_forward(extra_deg: float) -> np.ndarray:
    """A squat's bottom with the trunk leant ``extra_deg`` further forward (40° → 40 + extra),
    arms held level: the hips bend and the arms rise against the trunk by as much."""
    before, after = np.radians(40.0), np.radians(40.0 + extra_deg)
    turn = after - before
    return _diff(
        trunk_y=np.cos(after) - np.cos(before), trunk_z=np.sin(after) - np.sin(before),
        left_hip_angle=turn, right_hip_angle=turn,
        left_shoulder_angle=turn, right_shoulder_angle=turn,
    )  # fmt: skip


def test_a_trunk_lean_is_named_not_the_hips_and_arms_it_bends_against_the_trunk():
    cues = describe(_leaning_forward(30.0), NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == ["keep the chest up, lean forward less"]  # once: its height is the same fault


def test_what_the_hips_or_arms_do_beyond_the_trunks_lean_is_still_told():
    diff = _leaning_forward(30.0) + _diff(right_shoulder_angle=0.4)
    cues = describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False)
    # the arm's own 23°, not the 53° it is off against the leaning trunk, after the lean
    # (ranked by its 25° drop of the trunk's top, though said by its forward part)
    assert cues == ["keep the chest up, lean forward less", "right arm: raise it about 25° less"]


def _went(up: dict[str, float] | None = None, down: dict[str, float] | None = None) -> np.ndarray:
    """(2, C) how much further than the template each channel rose and fell from its start."""
    return np.stack([_diff(**(up or {})), _diff(**(down or {}))])


def test_a_trunk_swung_back_and_forth_is_told_to_keep_still_not_a_small_knee_bend():
    # on average where the template's trunk is, but swinging 20° further each way
    diff = _diff(trunk_z=0.02, left_knee_angle=0.09, right_knee_angle=0.11)
    swing = _went(up={"trunk_z": 0.35}, down={"trunk_z": 0.35, "trunk_y": 0.05})
    cues = describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False, excursion=swing)
    assert cues[0] == "keep the trunk still, do not swing it"
    assert describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False)[0] == (
        "right knee: bend about 5° more"
    )  # without the excursions the swing goes unsaid


def test_a_lean_that_comes_and_goes_with_the_rep_is_told_as_a_lean():
    # a rounded back: the trunk's top drops 25° further at the bottom, 8° on average
    diff = _diff(trunk_z=0.12, trunk_y=-0.01, left_hip_angle=0.15)
    went = _went(up={"trunk_z": 0.42}, down={"trunk_y": 0.09})
    cues = describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False, excursion=went)
    assert cues[0] == "keep the chest up, lean forward less"
    sideways = _went(up={"trunk_x": 0.3})  # an uneven squat, shifting to one side
    cues = describe(_diff(right_knee_angle=0.15), NONE_USUAL, mirrored=False, error=None,
                    standard=False, excursion=sideways)  # fmt: skip
    assert cues[0] == "keep the trunk upright, do not lean to the side"
    back = _went(down={"trunk_z": 0.3})  # a press heaved up leaning back
    cues = describe(_diff(trunk_z=-0.05), NONE_USUAL, mirrored=False, error=None,
                    standard=False, excursion=back)  # fmt: skip
    assert cues == ["keep the trunk upright, do not lean back"]
    cues = describe(_diff(trunk_z=-0.3), NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == ["lean the trunk forward more"]  # on average less forward than the template


def test_a_trunk_that_went_no_further_than_its_mean_says_is_told_by_its_mean():
    lean = _diff(trunk_z=0.35)
    cues = describe(lean, NONE_USUAL, mirrored=False, error=None, standard=False,
                    excursion=_went(up={"trunk_z": 0.2}))  # fmt: skip
    assert cues == ["keep the chest up, lean forward less"]
    cues = describe(_diff(left_knee_angle=0.2), NONE_USUAL, mirrored=False, error=None,
                    standard=False, excursion=_went(up={"trunk_z": -0.5}))  # fmt: skip
    assert cues == ["left knee: bend about 10° more"]  # it moved less: nothing to say


def test_a_trunk_swing_correct_people_also_show_is_no_cue():
    usual = NONE_USUAL.copy()
    usual[[CHANNELS.index(f"trunk_{a}") for a in "xyz"]] = 0.3
    swing = _went(up={"trunk_z": 0.35}, down={"trunk_z": 0.35})
    cues = describe(_diff(left_knee_angle=0.2), usual, mirrored=False, error=None,
                    standard=False, excursion=swing)  # fmt: skip
    assert cues == ["left knee: bend about 10° more"]


def test_a_deviation_correct_people_also_show_is_no_cue():
    diff = _diff(left_shoulder_angle=-0.3, left_knee_angle=0.2)
    usual = _diff(left_shoulder_angle=0.25)  # people hold their arms differently here
    cues = describe(diff, usual, mirrored=False, error=None, standard=False)
    assert cues == ["left knee: bend about 10° more"]
    quiet = describe(_diff(left_shoulder_angle=-0.3), usual, mirrored=False, error=None,
                     standard=True)  # fmt: skip
    assert quiet == ["good rep"]


def test_a_rep_judged_standard_is_only_told_of_a_far_larger_deviation():
    diff = _diff(left_knee_angle=0.5)
    usual = _diff(left_knee_angle=0.2)  # 2.5× the usual: a cue when wrong, not when standard
    assert describe(diff, usual, mirrored=False, error=None, standard=False) == [
        "left knee: bend about 30° more"
    ]
    assert describe(diff, usual, mirrored=False, error=None, standard=True) == ["good rep"]


def test_a_rep_judged_standard_is_not_told_of_a_few_degrees():
    diff = _diff(right_elbow_angle=-0.12)  # 7°: nobody usual to compare with
    assert describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False) == [
        "right elbow: bend about 5° less"
    ]
    assert describe(diff, NONE_USUAL, mirrored=False, error=None, standard=True) == ["good rep"]
    larger = _diff(right_elbow_angle=-0.25)
    assert describe(larger, NONE_USUAL, mirrored=False, error=None, standard=True) == [
        "right elbow: bend about 15° less"
    ]


def test_both_sides_told_the_same_make_one_cue_and_leave_room_for_another():
    diff = _diff(left_thigh_x=-0.3, right_thigh_x=0.3, trunk_z=0.2)  # both knees caving in
    cues = describe_cues(diff, NONE_USUAL, mirrored=False, error=None, standard=False)
    assert [cue.text for cue in cues] == [
        "knees: keep them out, in line with the feet",
        "keep the chest up, lean forward less",
    ]
    assert {"left_knee", "right_knee"} <= cues[0].joints
    unlike = _diff(left_knee_angle=0.3, right_knee_angle=0.2)  # 15° and 10°: said apart
    assert describe(unlike, NONE_USUAL, mirrored=False, error=None, standard=False) == [
        "left knee: bend about 15° more",
        "right knee: bend about 10° more",
    ]


def test_past_the_cue_limit_the_other_side_by_another_amount_joins_as_a_range():
    """Both elbows of a lateral raise done with bent arms (the simulator's, fused: 40° and
    35°): beside the mistake's cue there is room for one more, which named the left elbow
    alone; with room for both, the two amounts are said apart as before."""
    bent = _diff(left_elbow_angle=-0.7, right_elbow_angle=-0.6)  # 40° and 35°
    mistake = Template("t1", "lateral_raise", False, "bent_elbows", 60, 30.0, "f.json")
    cues = describe_cues(bent, NONE_USUAL, mirrored=False, error=mistake, standard=False)
    assert [cue.text for cue in cues] == [
        "looks like the mistake 'bent elbows'",
        "elbows: bend about 35-40° less",
    ]
    assert {"left_elbow", "right_elbow"} <= cues[1].joints
    assert describe(bent, NONE_USUAL, mirrored=False, error=None, standard=False) == [
        "left elbow: bend about 40° less",
        "right elbow: bend about 35° less",
    ]
    # the other side 7° off, within what a Kinect joint wanders: not said beside it
    slight = _diff(left_elbow_angle=-0.7, right_elbow_angle=-0.12)
    assert describe(slight, NONE_USUAL, mirrored=False, error=mistake, standard=False) == [
        "looks like the mistake 'bent elbows'",
        "left elbow: bend about 40° less",
    ]
    # past the limit, a fault of a part no cue names is still left out
    three = _diff(left_knee_angle=0.5, trunk_z=0.4, left_forearm_x=0.3)
    assert len(describe(three, NONE_USUAL, mirrored=False, error=None, standard=False)) == 2


def test_a_cue_for_both_sides_tells_the_seen_side_its_own_words_when_one_was_unseen():
    """A live rep drops the cues about joints its camera did not see
    (``RepResult.judged_without``): the cue for both elbows had been dropped whole when the
    far elbow was hidden (a person turned 60°), the near one's fault with it."""
    bent = _diff(left_elbow_angle=-0.8, right_elbow_angle=-0.6)  # 45° and 35°
    mistake = Template("t1", "lateral_raise", False, "bent_elbows", 60, 30.0, "f.json")
    said = describe_cues(bent, NONE_USUAL, mirrored=False, error=mistake, standard=False)
    rep = RepResult(
        0, 59, "lateral_raise", "t2", 0.1, 3.0, False, [cue.text for cue in said],
        cue_joints=tuple(cue.joints for cue in said),
        cue_sides=tuple(cue.sides for cue in said),
    )  # fmt: skip
    assert rep.cues[1] == "elbows: bend about 35-45° less"
    near_arm, far_arm = (
        CHANNEL_JOINTS[CHANNELS.index(f"{side}_elbow_angle")] for side in ("left", "right")
    )
    assert rep.judged_without(frozenset({"right_hand"})).cues == [
        "looks like the mistake 'bent elbows'",
        "left elbow: bend about 45° less",
    ]
    assert rep.judged_without(far_arm).cue_joints[1] == near_arm
    both_arms = far_arm | near_arm
    assert rep.judged_without(both_arms).cues == ["looks like the mistake 'bent elbows'"]
    knees = describe_cues(
        _diff(left_thigh_x=-0.3, right_thigh_x=0.3), NONE_USUAL, mirrored=False, error=None,
        standard=False,
    )  # fmt: skip
    assert knees[0].text == "knees: keep them out, in line with the feet"
    assert [side.text for side in knees[0].sides] == [
        "left knee: keep it out, in line with the foot",
        "right knee: keep it out, in line with the foot",
    ]


def test_past_the_first_cue_only_a_plain_fault_is_told_beside_it():
    # a rep that needs correction is told its main fault, not also a 5° one next to it
    slight = _diff(left_knee_angle=0.35, right_hip_angle=0.12)  # 20° and 7°
    assert describe(slight, NONE_USUAL, mirrored=False, error=None, standard=False) == [
        "left knee: bend about 20° more",
    ]
    # ... but the other side told the same still joins the first cue
    both = _diff(left_thigh_x=-0.4, right_thigh_x=0.12)
    assert describe(both, NONE_USUAL, mirrored=False, error=None, standard=False) == [
        "knees: keep them out, in line with the feet",
    ]


def test_sides_swap_back_for_a_mirrored_match():
    diff = _diff(right_shoulder_angle=-0.5)
    cues = describe(diff, NONE_USUAL, mirrored=True, error=None, standard=True)
    assert cues == ["left arm: raise it about 30° higher"]


def test_two_directions_of_one_part_make_one_cue_and_leave_room_for_another():
    diff = _diff(right_forearm_y=-0.3, right_forearm_z=0.25, left_knee_angle=0.2)
    cues = describe(diff, NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == [
        "right forearm: about 15° higher and 15° further back",
        "left knee: bend about 10° more",
    ]


def test_missing_channels_never_make_a_cue():
    diff = _diff(left_knee_angle=0.3)
    diff[CHANNELS.index("trunk_z")] = np.nan
    usual = NONE_USUAL.copy()
    usual[CHANNELS.index("left_knee_angle")] = np.nan  # unknown spread: the floor alone
    cues = describe(diff, usual, mirrored=False, error=None, standard=False)
    assert cues == ["left knee: bend about 15° more"]


def test_a_stance_too_narrow_is_told_but_no_foot_is_guessed():
    narrow = describe(_diff(stance_x=-0.4), NONE_USUAL, mirrored=False, error=None, standard=False)
    assert narrow == ["feet: further apart"]
    # left ankle − right ankle forward: the left foot too far forward or the right not enough
    step = describe(_diff(stance_z=0.5), NONE_USUAL, mirrored=True, error=None, standard=False)
    assert step == ["close to the template, but not quite: slow down"]


def _standing(knee_in: float = 0.0) -> np.ndarray:
    """A person facing the camera (their left at −x), knees moved ``knee_in`` m inward."""
    points = {
        "spine_base": (0, 1.0), "spine_shoulder": (0, 1.5), "head": (0, 1.7),
        "left_shoulder": (-0.2, 1.45), "left_elbow": (-0.25, 1.2), "left_hand": (-0.25, 0.95),
        "left_hip": (-0.1, 0.95), "left_knee": (-0.1 + knee_in, 0.5), "left_foot": (-0.1, 0.05),
    }  # fmt: skip
    positions = np.zeros((1, len(JOINTS), 3))
    for name, (x, y) in points.items():
        positions[0, joint_index(name)] = (x, y, 3.0)
        if name.startswith("left_"):
            positions[0, joint_index(name.replace("left_", "right_"))] = (-x, y, 3.0)
    return positions


def _features(positions: np.ndarray, mirrored: bool) -> np.ndarray:
    features = compute_features(positions)
    return (features.mirrored() if mirrored else features).values[0]


def _only(diff: np.ndarray, *segments: str, axis: str = "x") -> np.ndarray:
    keep = [any(name.endswith(f"{segment}_{axis}") for segment in segments) for name in CHANNELS]
    return np.where(keep, diff, 0.0)


def test_knees_caving_in_are_told_to_go_out_by_thigh_and_shank_alike():
    # the shank points from the knee down to the foot: a knee that caves in turns it out
    # (a mirrored match compares the mirror images, whose x signs are turned with the sides)
    for mirrored in (False, True):
        template = _features(_standing(), mirrored)
        for knee_in, told in ((0.07, "out, in line with the foot"), (-0.07, "in line, not out")):
            diff = _features(_standing(knee_in), mirrored) - template
            for segments in (("thigh",), ("shank",), ("thigh", "shank")):
                cues = describe(
                    _only(diff, *segments), NONE_USUAL, mirrored=mirrored, error=None,
                    standard=False,
                )  # fmt: skip
                both = told.replace("the foot", "the feet")
                assert cues == [f"knees: keep them {both}"], cues  # one cue for both knees


def test_an_arm_out_to_the_side_is_told_closer_whichever_limb_matched():
    out = _standing()
    out[0, joint_index("left_elbow"), 0] -= 0.1  # the left arm further out (their left: −x)
    out[0, joint_index("left_hand"), 0] -= 0.2
    for mirrored in (False, True):
        diff = _features(out, mirrored) - _features(_standing(), mirrored)
        cues = describe(diff, NONE_USUAL, mirrored=mirrored, error=None, standard=False)
        assert all(cue.startswith("left ") for cue in cues), cues
        assert any("closer to the body" in cue for cue in cues), cues
        assert not any("further out" in cue for cue in cues), cues


def test_a_knee_too_far_forward_is_told_back_by_thigh_and_shin_alike():
    ahead = _standing()
    for side in ("left", "right"):
        ahead[0, joint_index(f"{side}_knee"), 2] -= 0.1  # toward the camera: forward
    diff = _features(ahead, False) - _features(_standing(), False)
    thigh = describe(_only(diff, "thigh", axis="z"), NONE_USUAL, mirrored=False, error=None,
                     standard=False)  # fmt: skip
    shank = describe(_only(diff, "shank", axis="z"), NONE_USUAL, mirrored=False, error=None,
                     standard=False)  # fmt: skip
    assert thigh == ["thighs: about 15° further back"], thigh
    assert shank == ["knees: about 15° further back"], shank
    far = _standing()
    far[0, joint_index("left_knee"), 2] -= 0.3  # the shin tilted a third of a metre
    diff = _features(far, False) - _features(_standing(), False)
    tilted = describe(_only(diff, "shank", axis="y"), NONE_USUAL, mirrored=False, error=None,
                      standard=False)  # fmt: skip
    assert tilted == ["left shin: about 10° more upright"], tilted


def test_a_trunk_more_upright_than_the_template_is_told_to_lean_further():
    # a deadlift's template hinges forward: a rep that stays upright is not told "upright"
    cues = describe(_diff(trunk_y=0.3), NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == ["lean the trunk further"]
    cues = describe(_diff(trunk_y=-0.3), NONE_USUAL, mirrored=False, error=None, standard=False)
    assert cues == ["keep the trunk upright"]


def test_each_cue_names_the_joints_it_speaks_of_on_the_side_used():
    # what a live rep drops when the camera did not see those joints (RepResult.judged_without)
    diff = _diff(right_forearm_y=-0.3, right_forearm_z=0.25, trunk_z=0.2)
    said = describe_cues(diff, NONE_USUAL, mirrored=False, error=None, standard=False)
    assert said == [
        Cue("right forearm: about 15° higher and 15° further back",
            frozenset({"right_elbow", "right_hand"})),
        Cue("keep the chest up, lean forward less", frozenset({"spine_base", "spine_shoulder"})),
    ]  # fmt: skip
    mirrored = describe_cues(diff, NONE_USUAL, mirrored=True, error=None, standard=False)
    assert mirrored[0] == Cue(
        "left forearm: about 15° higher and 15° further back",
        frozenset({"left_elbow", "left_hand"}),
    )
    elbow = describe_cues(_diff(left_elbow_angle=0.3), NONE_USUAL, mirrored=False, error=None,
                          standard=False)  # fmt: skip
    assert elbow[0].joints == {"left_shoulder", "left_elbow", "left_hand"}
    assert describe_cues(_diff(), NONE_USUAL, mirrored=False, error=None, standard=True) == [
        Cue("good rep")
    ]
