"""The template ghost: its phase and the per-joint deviation the avatar is coloured by."""

import numpy as np

from app.ghost import Ghost
from pipeline.coach.templates import TemplateLibrary

ON_TEMPLATE = 0.05  # metres: the avatar's green band (app.avatar.deviation_colours)


def _squat_template(library: TemplateLibrary):
    template = next(t for t in library.templates("deep_squat") if t.correct)
    return library.sequence(template).to_kinefit15().positions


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


def test_missing_joints_and_empty_frames_give_unknown_deviations_not_errors(templates):
    library = TemplateLibrary(templates)
    rep = _squat_template(library).copy()
    rep[10:20] = np.nan  # nobody in view
    rep[30:40, 5] = np.nan  # a hand lost
    ghost = Ghost(library)
    frames = [ghost.step("deep_squat", frame) for frame in rep]
    assert all(np.isnan(f.deviation).all() for f in frames[10:20])
    assert all(np.isnan(f.deviation[5]) and np.isfinite(f.deviation[0]) for f in frames[30:40])
    assert np.nanmax([f.deviation for f in frames[40:]]) < ON_TEMPLATE  # back on it
