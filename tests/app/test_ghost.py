"""The template ghost: its phase and the per-joint deviation the avatar is coloured by."""

import numpy as np
from scipy.ndimage import median_filter

from app.angles import angle_name, joint_angles, main_angle
from app.ghost import Ghost
from pipeline.coach.templates import TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import mirror_positions

ON_TEMPLATE = 0.05  # metres: the avatar's green band (app.avatar.deviation_colours)


def _squat_template(library: TemplateLibrary):
    """The ghost's squat as the ghost plays it: each joint's 5-frame running median."""
    template = next(t for t in library.templates("deep_squat") if t.correct)
    positions = library.sequence(template).to_kinefit15().positions
    return median_filter(positions, size=(5, 1, 1), mode="nearest")


def test_a_user_doing_the_template_rep_is_on_the_template_throughout(templates):
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    ghost = Ghost(library)
    shifted = rep + np.array([0.4, 0.0, 0.8])  # elsewhere in the room, same movement
    deviations = [ghost.step("deep_squat", frame).deviation for frame in shifted]
    worst = np.nanmax(deviations, axis=1)
    assert np.nanmax(worst) < ON_TEMPLATE, f"{np.nanmax(worst):.3f} m at {np.nanargmax(worst)}"


def test_a_taller_user_is_compared_with_the_ghost_scaled_to_their_size(templates):
    """The ghost is scaled by bone lengths, which a squat does not change; the joints'
    spread about the root shrinks as the body folds and would shrink the ghost with it."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    ghost = Ghost(library)
    taller = (rep - rep[0, 0]) * 1.15 + rep[0, 0]
    deviations = np.array([ghost.step("deep_squat", frame).deviation for frame in taller])
    assert np.nanmax(deviations) < ON_TEMPLATE


def test_the_ghost_waits_at_the_end_of_its_rep_and_starts_again_with_the_users_next(templates):
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    ghost = Ghost(library)
    frames = [ghost.step("deep_squat", frame) for frame in np.concatenate([rep, rep])]
    phases = np.array([f.phase for f in frames])
    assert phases[len(rep) - 1] > 0.9  # still at its end while the user stands
    assert phases[len(rep) + len(rep) // 2] < 0.6  # the second rep followed from its start
    assert np.nanmax([f.deviation for f in frames]) < ON_TEMPLATE


def test_missing_joints_give_unknown_deviations_and_empty_frames_no_ghost(templates):
    library = TemplateLibrary(templates)
    rep = _squat_template(library).copy()
    rep[10:20] = np.nan  # nobody in view
    rep[30:40, 5] = np.nan  # a hand lost
    ghost = Ghost(library)
    frames = [ghost.step("deep_squat", frame) for frame in rep]
    assert all(f is None for f in frames[10:20])  # no one to show a ghost beside
    assert all(np.isnan(f.deviation[5]) and np.isfinite(f.deviation[0]) for f in frames[30:40])
    assert np.nanmax([f.deviation for f in frames[40:]]) < ON_TEMPLATE  # back on it


def test_how_a_user_holds_their_arms_at_rest_is_not_counted_as_off(templates):
    """Compared pose to pose, arms held 20° forward (hands ~20 cm) showed red while the
    user stood still, before and after the rep; compared as movements they are green."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    still = np.repeat(rep[:1], 30, axis=0)
    user = np.concatenate([still, rep, still]).copy()
    c, s = np.cos(np.radians(20)), np.sin(np.radians(20))
    forward = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])  # toward the camera
    for shoulder, arm in ((3, [4, 5]), (6, [7, 8])):
        user[:, arm] = (
            user[:, shoulder, None] + (user[:, arm] - user[:, shoulder, None]) @ forward.T
        )
    ghost = Ghost(library)
    deviations = np.array([ghost.step("deep_squat", frame).deviation for frame in user])
    at_rest = np.r_[5:30, len(user) - 20 : len(user)]
    assert np.nanmax(deviations[at_rest]) < ON_TEMPLATE


def test_knees_caving_in_the_squat_are_off_the_template(templates):
    """The ghost follows the user's knee angle, so a shallow squat meets it half-way;
    a fault in how the body moves there shows: knees 15 cm in at the bottom are red."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    travel = np.linalg.norm(rep[:, 10] - rep[0, 10], axis=-1)
    depth = travel / travel.max()
    caving = rep.copy()
    for knee in (10, 13):
        inward = np.sign(rep[0, 0, 0] - rep[0, knee, 0])
        caving[:, knee, 0] += inward * 0.15 * depth
    user = np.concatenate([np.repeat(rep[:1], 30, axis=0), caving])
    ghost = Ghost(library)
    deviations = np.array([ghost.step("deep_squat", frame).deviation for frame in user])
    assert np.nanmax(deviations[30:, [10, 13]]) > 0.12
    assert np.nanmax(deviations[:30]) < ON_TEMPLATE


def test_a_one_frame_glitch_in_the_template_is_not_played(templates, tmp_path):
    """A sensor's one-frame jump in a template is no pose to follow: the ghost plays each
    joint's running median, so a user moving smoothly stays on it."""
    rep = _squat_template(TemplateLibrary(templates))
    glitched = rep.copy()
    glitched[40, 14] += [0.0, 0.0, 0.3]  # the right ankle, 30 cm off for one frame
    library = TemplateLibrary(tmp_path / "glitched", create=True)
    library.add(SkeletonSequence(30.0, "kinefit15", glitched), "deep_squat")
    ghost = Ghost(library)
    deviations = [ghost.step("deep_squat", frame).deviation for frame in rep]
    assert np.nanmax(deviations) < ON_TEMPLATE


def test_a_user_who_turns_back_before_the_bottom_is_followed_on_the_way_back(templates):
    """Matched by angle in one window over both ways, a ghost walked back down its
    descent as a user rose from a shallower bottom than the template's (the same angles
    lie behind it there), or sat at the bottom, 80 cm off, while the user stood up. The
    user here goes down the template's way to 80 % of its depth and comes up its way."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    curve = joint_angles(rep)[:, main_angle(rep)]
    excursion = np.abs(curve - curve[0])
    bottom = int(np.argmax(excursion))
    down = int(np.argmax(excursion >= 0.8 * excursion[bottom]))
    up = bottom + int(np.argmax(excursion[bottom:] <= excursion[down]))
    user = np.concatenate([rep[: down + 1], rep[up:]])
    ghost = Ghost(library)
    frames = [ghost.step("deep_squat", frame) for frame in user]
    way_up = len(rep) - up
    rising = frames[down + 1 + way_up // 3 : down + 1 + 2 * way_up // 3]  # past TURN_SHARE
    assert min(f.phase for f in rising) > bottom / (len(rep) - 1)  # on the template's way back
    assert np.nanmax([f.deviation for f in frames]) < ON_TEMPLATE


def test_a_longer_glitch_near_the_templates_start_is_not_learnt_as_posture(templates, tmp_path):
    """A glitch the running median leaves (six frames, as the default lateral raise's
    ankle near its start) flashes while the ghost plays it, and is not taken for how the
    user stands: before, it coloured the ankle 7-12 cm for the rest of the rep."""
    rep = _squat_template(TemplateLibrary(templates))
    glitched = rep.copy()
    glitched[2:8, 14] += [0.0, 0.0, 0.28]
    library = TemplateLibrary(tmp_path / "glitched", create=True)
    library.add(SkeletonSequence(30.0, "kinefit15", glitched), "deep_squat")
    ghost = Ghost(library)
    deviations = [ghost.step("deep_squat", frame).deviation for frame in rep]
    assert np.nanmax(deviations[12:]) < ON_TEMPLATE


def test_no_ghost_while_no_one_is_in_view_and_the_next_person_gets_their_own_spot(templates):
    """The fused skeleton is all NaN while no one is in view: no ghost then (it stood at
    the last person's spot before), and the next person's ghost stands at their spot at
    once, not drifting over from where the last one stood."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    ghost = Ghost(library)
    for frame in rep + np.array([0.4, 0.0, 0.8]):
        ghost.step("deep_squat", frame)
    assert ghost.step("deep_squat", np.full((15, 3), np.nan)) is None
    elsewhere = rep[0] + np.array([-1.0, 0.0, 0.2])
    shown = ghost.step("deep_squat", elsewhere).positions
    assert abs(shown[0, 2] - elsewhere[0, 2]) < 0.05  # beside the new person, at their depth


def test_a_user_stepping_with_the_other_leg_is_followed_by_the_ghost_mirrored(templates):
    """The hurdle step's template steps with one leg; a user stepping with the other gets
    the ghost mirrored (its phase followed on that leg's angle) from the first rep, as close
    as a user stepping with the template's leg, and the plot names the user's leg. Before,
    the ghost kept stepping with the template's leg: its phase stuck under 0.12 and the
    user's moving leg up to 47 cm off."""
    library = TemplateLibrary(templates)
    template = next(t for t in library.templates("hurdle_step") if t.correct)
    rep = median_filter(
        library.sequence(template).to_kinefit15().positions, size=(5, 1, 1), mode="nearest"
    )
    worst = {}
    for side, user in (("recorded", rep), ("other", mirror_positions(rep))):
        ghost = Ghost(library)
        frames = [ghost.step("hurdle_step", f) for f in np.concatenate([user, user]) + 0.4]
        assert max(g.phase for g in frames[: len(rep)]) > 0.9  # through the rep with the user
        assert frames[-1].angle_name == angle_name(main_angle(user))
        worst[side] = np.nanmax([g.deviation for g in frames], axis=1)
    assert np.nanmax(worst["other"][: len(rep)]) < 0.15  # while it finds the side
    assert np.all(worst["other"][len(rep) :] <= worst["recorded"][len(rep) :] + 0.01)


def test_a_squats_ghost_never_switches_sides(templates):
    """Both knees move alike in a squat: mirrored, it is the same movement."""
    library = TemplateLibrary(templates)
    rep = _squat_template(library)
    ghost = Ghost(library)
    names = {ghost.step("deep_squat", frame).angle_name for frame in mirror_positions(rep)}
    assert len(names) == 1


def test_a_one_frame_dip_on_the_way_out_is_not_the_user_turning_back(templates):
    """The default hurdle step's knee dips 14° for one frame on its way up: taken for the
    user turning back, the ghost jumped to its way back and stayed half a rep ahead for
    41 % of the rep. A user doing that rep is followed frame for frame."""
    library = TemplateLibrary(templates)
    template = next(t for t in library.templates("hurdle_step") if t.correct)
    rep = median_filter(
        library.sequence(template).to_kinefit15().positions, size=(5, 1, 1), mode="nearest"
    )
    ghost = Ghost(library)
    last = len(rep) - 1  # where the template sets off again: the ghost starts over there
    phases = np.array([ghost.step("hurdle_step", frame).phase for frame in rep[:last]])
    assert np.abs(phases * last - np.arange(last)).max() <= 5
