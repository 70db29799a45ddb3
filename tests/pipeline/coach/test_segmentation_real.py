"""Rep segmentation on real Kinect streams: UI-PRMD subjects' ten reps joined end to end,
counted by a coach of the other subjects' reps (leave-one-subject-out), as they come, with
frames missed, at 10 Hz and with every other rep on the other side.

Its own module, apart from ``test_segmentation.py``: most of its time is building the five
held-out coaches, and the suite's workers take a module each."""

import numpy as np
import pytest

from pipeline.coach.coach import Coach
from pipeline.coach.evaluation import _coach, load_uiprmd
from pipeline.coach.features import Features
from pipeline.coach.live import LiveCoach
from pipeline.coach.reps import score_file
from pipeline.io import read_sequence
from pipeline.sequence import SkeletonSequence
from tests.pipeline.coach.test_segmentation import _live


@pytest.fixture(scope="module")
def uiprmd_reps(uiprmd_dir):
    return load_uiprmd(str(uiprmd_dir))


@pytest.fixture(scope="module")
def coach_without(uiprmd_reps):
    """The coach of the other subjects' correct reps (leave-one-subject-out), built once per
    held-out subject: most of each real-stream test's time is building it."""
    coaches: dict[int, Coach] = {}

    def build(subject: int) -> Coach:
        if subject not in coaches:
            train = [r for r in uiprmd_reps if r.subject != subject]
            coaches[subject] = _coach(train, with_errors=False)
        return coaches[subject]

    return build


def _stream(reps: list, exercise: str, subject: int, correct: bool) -> list:
    """One subject's ten reps of one movement (correct or not), in recording order."""
    key = (exercise, subject, correct)
    return sorted(
        (r for r in reps if (r.exercise, r.subject, r.correct) == key), key=lambda r: r.path
    )


@pytest.mark.parametrize(
    ("exercise", "subject", "correct"),
    [
        ("inline_lunge", 2, True),
        ("side_lunge", 5, True),
        ("standing_shoulder_extension", 3, True),
        ("hurdle_step", 5, True),
        ("side_lunge", 5, False),
        ("sit_to_stand", 5, False),
        ("side_lunge", 2, False),
        ("inline_lunge", 3, False),
        ("inline_lunge", 4, False),
    ],
)
def test_joined_real_reps_of_a_new_subject_are_counted(
    uiprmd_reps, coach_without, exercise, subject, correct
):
    """Ten real Kinect reps end to end, templates from the other subjects (the first three
    streams were miscounted by 10, 2 and 2 before the template-driven segmenter; the others
    by +5 (each rep lifted twice), -3 (shallow side lunges, the focus lost to the inline
    lunge) and -1 (a rep lost while the focus moved to the mirrored sit-to-stand) before the
    templates' phase, recognition-confirmed focus moves and symmetric twins; the last three
    by +1 (the remainder of a rep ended at a dip), +1 (a rep resting at the bottom half-way)
    and -1 (the first lunge recognised on the other side, a rep lost as the focus moved)
    before the set's tempo and the side named by recognition; subject 3's lunges were +1
    again with the stance feature until the other side's detector knew the set's tempo: a
    34-frame part of a rep that detector cut counted as a rep)."""
    test = _stream(uiprmd_reps, exercise, subject, correct)
    live = _live(coach_without(subject), np.concatenate([r.values for r in test]))
    assert len(live.results) == len(test) == 10


@pytest.mark.parametrize(
    ("exercise", "subject", "correct"),
    [
        ("sit_to_stand", 2, True),
        ("side_lunge", 2, False),
        ("standing_active_straight_leg_raise", 5, False),
    ],
)
def test_joined_real_reps_with_frames_missed_are_counted_on_the_grid(
    uiprmd_reps, coach_without, exercise, subject, correct
):
    """The ten reps as a worker keeping up with about 12 frames a second would take them
    from a 30 Hz camera, pushed with their times. Pushed as they came, as if 30 Hz, these
    streams were counted 0, 8 and 8 (too fast for every template); over all 100 streams
    the exact count was 0.77 so, 0.87 at their mean rate and 0.98 on the grid."""
    test = _stream(uiprmd_reps, exercise, subject, correct)
    values = np.concatenate([r.values for r in test])
    rng = np.random.default_rng(0)
    taken = np.unique((np.cumsum(rng.uniform(0.8, 1.2, len(values)) / 12) * 30).astype(int))
    live = LiveCoach(coach_without(subject))
    for i in taken[taken < len(values)]:
        live.push_features_at(i / 30, values[i])
    live.flush()
    assert len(live.results) == len(test) == 10


def test_a_real_set_recorded_at_10_hz_is_counted_in_its_own_frames(uiprmd_reps, coach_without):
    """``kinefit score`` on a file at a third of the templates' rate: its frames go on the
    coach's 30 Hz grid (counted at 10 Hz as they are, this set gave 8 reps), and the reps
    are named by the file's own frames."""
    test = _stream(uiprmd_reps, "standing_active_straight_leg_raise", 5, True)
    seqs = [read_sequence(r.path).to_kinefit15() for r in test]
    positions = np.concatenate([s.positions for s in seqs])[::3]
    confidence = np.concatenate([s.confidence for s in seqs])[::3]
    reps = score_file(coach_without(5), SkeletonSequence(10.0, "kinefit15", positions, confidence))
    assert len(reps) == 10
    ends = np.cumsum([len(s.positions) for s in seqs]) / 3  # where each true rep ends, 10 Hz
    assert all(abs(r.end_frame - end) <= 10 for r, end in zip(reps, ends, strict=True))


@pytest.mark.parametrize(
    ("exercise", "subject", "correct"),
    [
        ("standing_shoulder_scaption", 1, True),
        ("hurdle_step", 3, False),
        ("standing_shoulder_abduction", 1, False),
        ("standing_shoulder_abduction", 3, False),
    ],
)
def test_real_reps_alternating_sides_are_all_counted(
    uiprmd_reps, coach_without, exercise, subject, correct
):
    """Ten real reps of a new subject, every other one mirrored (the other arm or leg).
    The incorrect abductions were counted 6 and 7: recognition calls the other arm's
    reps scaptions, so they did not count, although only the other arm's axis saw them
    move (12-20 times further than the focus's)."""
    test = _stream(uiprmd_reps, exercise, subject, correct)
    values = [
        Features(r.values).mirrored().values if i % 2 else r.values for i, r in enumerate(test)
    ]
    live = _live(coach_without(subject), np.concatenate(values))
    assert len(live.results) == len(test) == 10
    if correct:  # incorrect abductions: some are still named scaptions
        assert [r.exercise for r in live.results] == [exercise] * 10


@pytest.mark.parametrize("correct", [True, False])
def test_the_focus_moves_only_for_a_rep_of_the_new_exercise(uiprmd_reps, coach_without, correct):
    """Subject 3's abductions joined, templates from the others. The internal-external
    rotation's axis rests where an abduction peaks (the arm held out), so its detector
    cuts a span from one rep's top to the next one's; the focus moved there, and six reps
    (the last four of the incorrect set) were counted half a rep out of phase, the count
    still 10. Such a span is like no exercise but nearest the rotation (now the focus
    moves only for a rep recognised strictly), or, in the incorrect set, close enough to
    it, but begun inside the rep counted last (now no focus move either)."""
    test = _stream(uiprmd_reps, "standing_shoulder_abduction", 3, correct)
    live = _live(coach_without(3), np.concatenate([r.values for r in test]))
    edges = np.cumsum([0] + [len(r.values) for r in test])
    truth = list(zip(edges[:-1], edges[1:] - 1, strict=True))
    spans = [(r.start_frame, r.end_frame) for r in live.results]
    assert len(spans) == 10
    for (a, b), (ta, tb) in zip(spans, truth, strict=True):
        assert (min(b, tb) - max(a, ta) + 1) / (max(b, tb) - min(a, ta) + 1) > 0.5
