import numpy as np

from pipeline.coach.coach import Coach
from pipeline.coach.live import LiveCoach
from pipeline.coach.templates import TemplateLibrary
from pipeline.sequence import SkeletonSequence
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession
from pipeline.skeleton import KINECT_V2_25


def test_live_stream_counts_and_scores_reps_as_they_end(tmp_path):
    lib = TemplateLibrary(tmp_path / "lib", create=True)
    for seed in (1, 2):
        session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=2, seed=seed))
        seq = SkeletonSequence(30.0, "kinefit15", session.truth)
        for a, b in session.motion.reps:
            lib.add(seq.slice(a, b + 1), "deep_squat", group=f"p{seed}")
    live = LiveCoach(Coach(lib))
    session = SimulatedSession(SessionSpec(exercise="deep_squat", reps=4, seed=7))
    positions, confidence = KINECT_V2_25.to_kinefit15(
        session.skeleton.astype(float), (session.skeleton_state > 0) * 1.0
    )
    events = []
    for i, (p, c) in enumerate(zip(positions, confidence, strict=True)):
        result = live.push(p, c)
        if result is not None:
            events.append((i, result))
    assert live.count == 4
    for (i, result), (_, end) in zip(events, session.motion.reps, strict=True):
        assert result.exercise == "deep_squat" and i <= end + 15  # within 0.5 s of the end
    assert live.push(np.full((15, 3), np.nan), np.zeros(15)) is None
