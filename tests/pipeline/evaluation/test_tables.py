"""The tables' rows for the live and the whole-recording fusion, and the goal's verdicts."""

import numpy as np

from pipeline.evaluation import tables
from pipeline.evaluation.design import SessionJob, full_plan, jobs, quick_plan
from pipeline.evaluation.sessions import BATCH, SessionResult
from pipeline.sim.motion import SessionSpec

MPJPE = {"kinect": 50.0, "lift": 55.0, "paper": 48.0, "kinefit": 38.0, BATCH: 29.0}


def _results() -> list[SessionResult]:
    out = []
    for role, ablation in (("template", True), ("grid", True), ("grid", False)):
        spec = SessionSpec(distance=3.0, yaw=0.0, seed=len(out) + 1)
        errors = {k: {"mpjpe_mm": v, "abnormal": 0.1} for k, v in MPJPE.items()}
        if not ablation:  # a session the whole-recording path skipped (Plan.whole_recording)
            errors.pop(BATCH)
            errors["kinect"] = {"mpjpe_mm": 70.0, "abnormal": 0.1}
        features = {k: np.zeros((4, 2), np.float32) for k in ("truth", *MPJPE)}
        job = SessionJob(role, 1, spec, ablation)
        out.append(SessionResult(job, np.zeros((0, 2)), features, errors, {}))
    return out


def test_whole_recording_rows_and_verdicts():
    rec = tables.Records(quick_plan(), _results(), [], [])
    accuracy = tables.skeleton_accuracy(rec)
    rows = {r["source"]: r for r in accuracy["rows"]}
    live, whole = rows["Kinefit fusion"], rows["Kinefit fusion, whole recording"]
    # each against the Kinect on its own sessions: the test sessions, never the templates'
    assert live["sessions"] == 2 and live["over_kinect"] == 38.0 / 60.0
    assert whole["sessions"] == 1 and whole["over_kinect"] == 29.0 / 50.0

    value = {"deviation_deg": 1.0, "recognition": 1.0}
    ablation = tables.ablation_table(rec, {key: value for key in tables.ABLATION_ROWS})
    variants = {r["variant"]: r for r in ablation["rows"]}
    assert variants["Kinefit, whole recording"]["mpjpe_mm"] == 29.0
    assert variants["Kinefit"]["mpjpe_mm"] == 38.0

    recognition = {"rows": [{"kinefit": 1.0, "distance": 4.5, "yaw": 60}]}
    goals = tables.goals_table(
        {
            "recognition_by_exercise": recognition,
            "recognition_by_distance": recognition,
            "recognition_by_yaw": recognition,
            "skeleton_accuracy": accuracy,
            "speed": {"rows": [{"source": "Kinefit fusion", "recognition_s": 0.01}]},
        }
    )
    verdicts = {r["goal"]: r["met"] for r in goals["rows"] if "MPJPE" in r["goal"]}
    assert verdicts == {  # 0.63 × Kinect misses the 0.6 goal, 0.58 × meets it
        "Kinefit fusion MPJPE / raw Kinect (live, causal)": False,
        "Kinefit fusion MPJPE / raw Kinect (whole recording)": True,
    }


def test_quick_plan_fuses_whole_recordings_of_the_ablation_sessions_only():
    quick, full = jobs(quick_plan()), jobs(full_plan())
    assert all(j.whole_recording == j.ablation for j in quick)
    assert any(not j.whole_recording for j in quick) and all(j.whole_recording for j in full)
