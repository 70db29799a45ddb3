"""The evaluation's pieces: plan, skeleton errors, cue reading, report without matplotlib,
the worker processes' threads."""

from concurrent.futures import ProcessPoolExecutor

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from pipeline.evaluation import plots, report
from pipeline.evaluation.accuracy import skeleton_errors
from pipeline.evaluation.cue_joints import cue_joint, names_error_joint, names_moved_joint
from pipeline.evaluation.design import full_plan, jobs, quick_plan
from pipeline.evaluation.run import one_thread
from pipeline.sim.exercises import get_exercise
from pipeline.sim.motion import SessionSpec
from pipeline.sim.session import SimulatedSession


def test_plans_leave_people_out():
    for plan in (quick_plan(), full_plan()):
        all_jobs = jobs(plan)
        templates = {j.person for j in all_jobs if j.role == "template"}
        tests = {j.person for j in all_jobs if j.role != "template"}
        assert templates and tests and not templates & tests
        assert len({j.spec.seed for j in all_jobs}) == len(all_jobs)
        assert all(j.ablation for j in all_jobs if j.role == "template")


def _blas_threads(_: int) -> list[int]:
    return [pool["num_threads"] for pool in threadpool_info()]


def test_eval_workers_run_blas_on_one_thread():
    """Each worker takes one core, as the speed table says (not only when the user sets
    OMP_NUM_THREADS=1). The suite runs BLAS on one thread (tests/conftest.py), so the
    parent is given two here, which its workers start with."""
    with threadpool_limits(2, user_api="blas"):
        assert {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"} == {2}
        with ProcessPoolExecutor(max_workers=2, initializer=one_thread) as pool:
            per_worker = list(pool.map(_blas_threads, range(4)))
    assert all(threads and set(threads) == {1} for threads in per_worker)


def test_skeleton_errors():
    truth = SimulatedSession(SessionSpec(reps=1, seed=3)).truth
    assert skeleton_errors(truth, truth) == {"mpjpe_mm": 0.0, "abnormal": 0.0}
    moved = truth.copy()
    moved[:, 5] += [0.15, 0.0, 0.0]  # a hand 15 cm off: every frame abnormal
    errors = skeleton_errors(moved, truth)
    assert np.isclose(errors["mpjpe_mm"], 150 / 15) and errors["abnormal"] == 1.0
    moved[0, 3] = np.nan  # a missing joint is abnormal, not an error of 0
    assert skeleton_errors(moved, truth)["abnormal"] == 1.0


def test_cue_joints():
    assert cue_joint("left knee: bend about 15° more") == "left_knee"
    assert cue_joint("right upper arm: about 40° higher") == "right_shoulder"
    assert cue_joint("right forearm: about 10° further back") == "right_elbow"
    assert cue_joint("keep the chest up, lean forward less") == "spine"
    assert cue_joint("looks like the mistake 'rounded back'") is None
    assert cue_joint("good rep") is None
    caving = get_exercise("deep_squat").form_error("knees_caving")  # both knees, names left
    assert names_error_joint(("right knee: keep it out, in line with the foot",), caving)
    lagging = get_exercise("lateral_raise").form_error("asymmetric_arms")  # right arm only
    assert names_error_joint(("good rep", "right arm: raise it about 30° higher"), lagging)
    assert not names_error_joint(("left arm: raise it about 30° higher",), lagging)
    assert cue_joint("arms: raise them about 30° higher") == "both_shoulder"
    assert names_error_joint(("arms: raise them about 30° higher",), lagging)  # the right too
    assert names_moved_joint(("arms: raise them about 30° higher",), lagging)
    assert not names_moved_joint(("knees: bend about 10° less",), lagging)
    shallow = get_exercise("deep_squat").form_error("shallow")  # names the knee, moves hips too
    cue = ("left hip: bend about 30° more",)
    assert not names_error_joint(cue, shallow) and names_moved_joint(cue, shallow)
    lean = get_exercise("deep_squat").form_error("forward_lean")
    assert names_error_joint(("keep the chest up, lean forward less",), lean)


def _sim_result() -> dict:
    table = {
        "title": "Goals (issue 9)",
        "note": "n",
        "columns": [
            {"key": "goal", "label": "goal", "format": "text"},
            {"key": "measured", "label": "measured", "format": "row"},
        ],
        "rows": [
            {"goal": "a", "measured": 0.5, "format": "pct"},
            {"goal": "b", "measured": None, "format": "s"},
        ],
    }
    sweep = {"x": [1.5, 2.0], "series": {"Kinefit fusion": [0.9, None]}}
    return {
        "plan": {
            "name": "t",
            "sessions": 1,
            "test_sessions": 1,
            "test_reps": 2,
            "template_people": [1],
            "test_people": [2],
            "reps": 2,
        },
        "caveat": "simulated",
        "ablation_reading": "reading",
        "tables": {"goals": table},
        "sweeps": {"recognition_distance": sweep},
    }


def test_report_without_matplotlib(tmp_path, monkeypatch):
    monkeypatch.setattr(plots, "matplotlib_available", lambda: False)
    page = report.write_report(tmp_path, _sim_result()).read_text()
    assert "matplotlib is not installed" in page and "<img" not in page
    assert "50.0 %" in page and "–" in page and "Goals (issue 9)" in page
    assert "kinefit eval uiprmd DIR --json" in page  # how to add the real-data section
    assert not (tmp_path / "plots").exists()


def test_fmt():
    assert report.fmt(None, "pct") == report.fmt(float("nan"), "mm") == "–"
    assert report.fmt(0.9634, "pct") == "96.3 %" and report.fmt(True, "bool") == "yes"


def test_uiprmd_table_says_when_the_subjects_were_not_named():
    figures = {"recognition_correct": 0.99, "folds": 5, "reps": 1000}
    assert "--unnamed" not in report.uiprmd_table(figures)["note"]
    unnamed = report.uiprmd_table({**figures, "subjects_named": False})
    assert "enrolled without their subjects (`--unnamed`)" in unnamed["note"]
    assert unnamed["rows"][0]["kinefit"] == 0.99
