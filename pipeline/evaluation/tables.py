"""The paper's tables (and ours beyond them) from the evaluation's records.

A table is ``{"title", "note", "columns": [{"key", "label", "format"}], "rows": [{key:
value}]}``: numbers stay numbers (fractions, mm, ms, s) so the JSON can be compared run to
run; :mod:`pipeline.evaluation.report` formats them. Recognition counts a rep as recognised
when the coach names the exercise done (``unknown`` counts as wrong); sweeps use the
correct reps, the per-exercise table every rep in the working range (correct and with form
errors: a badly done squat is still a squat).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import asdict

import numpy as np

from pipeline.evaluation import paper
from pipeline.evaluation.ablation import __doc__ as ABLATION_READING
from pipeline.evaluation.cue_joints import names_error_joint, names_moved_joint
from pipeline.evaluation.design import Plan, placements
from pipeline.evaluation.recognition import LiveRecord, RepRecord
from pipeline.evaluation.sessions import SessionResult
from pipeline.sim.exercises import get_exercise

LABELS = {
    "truth": "ground truth",
    "kinect": "Kinect only",
    "lift": "2D + depth only",
    "paper": "paper fusion",
    "kinefit": "Kinefit fusion",
    "kinefit_batch": "Kinefit fusion, whole recording",
}
MEASURED = ("kinect", "lift", "paper", "kinefit")  # the sources the coach scores
# the skeleton-accuracy sources: also Kinefit's whole-recording path (fusion_batch), which
# only a recording allows (the live coach runs on the causal fuser)
SKELETONS = (*MEASURED, "kinefit_batch")
CAVEAT = (
    "Every number here is measured on the simulator, whose sensor models (SDK skeleton "
    "errors, 2D detector errors, depth noise; README, 'Simulator') decide the absolute "
    "figures: a source is as good as its model says, and the paper measured real people "
    "with a real Kinect. The comparison that carries over is between our own rows, "
    "measured on the same frames; the paper's numbers stand beside them for orientation."
)


def _col(key: str, label: str, fmt: str = "pct") -> dict[str, str]:
    return {"key": key, "label": label, "format": fmt}


def _table(title: str, note: str, columns: list[dict], rows: list[dict]) -> dict:
    return {"title": title, "note": note, "columns": columns, "rows": rows}


def _share(flags: Iterable[bool]) -> float | None:
    flags = list(flags)
    return float(np.mean(flags)) if flags else None


class Records:
    """Rep and live records indexed by the sessions they came from."""

    def __init__(
        self,
        plan: Plan,
        results: list[SessionResult],
        reps: list[RepRecord],
        live: list[LiveRecord],
    ) -> None:
        self.plan, self.results, self.reps, self.live = plan, results, reps, live

    def job(self, record: RepRecord | LiveRecord):
        return self.results[record.session].job

    def working(self, record: RepRecord | LiveRecord) -> bool:
        spec = self.job(record).spec
        return self.plan.in_working_range(spec.distance, spec.yaw)

    def correct_grid(self, record, distance: float, yaw: float) -> bool:
        job = self.job(record)
        return job.role == "grid" and job.spec.distance == distance and job.spec.yaw == yaw

    def accuracy(self, source: str, keep: Callable[[RepRecord], bool]) -> float | None:
        return _share(
            r.predicted == r.exercise for r in self.reps if r.source == source and keep(r)
        )

    def count(self, source: str, keep: Callable[[RepRecord], bool]) -> int:
        return sum(1 for r in self.reps if r.source == source and keep(r))


def _recognition_columns(reported: str) -> list[dict]:
    return [
        _col("n", "reps", "int"),
        *(_col(s, LABELS[s]) for s in MEASURED),
        _col("truth", "ground truth (ceiling)"),
        *([_col("paper_kinect", "paper: Kinect")] if reported == "both" else []),
        _col("paper_fused", "paper: fused"),
    ]


def recognition_by_exercise(rec: Records) -> dict:
    rows = []
    for exercise in rec.plan.exercises:
        keep = lambda r, e=exercise: r.exercise == e and rec.working(r)  # noqa: E731
        row = {"exercise": exercise, "n": rec.count("kinefit", keep)}
        row |= {s: rec.accuracy(s, keep) for s in (*MEASURED, "truth")}
        row |= {
            "paper_kinect": paper.RECOGNITION_KINECT[exercise],
            "paper_fused": paper.RECOGNITION_FUSED[exercise],
        }
        rows.append(row)
    mean = {"exercise": "mean", "n": sum(r["n"] for r in rows)}
    for key in (*MEASURED, "truth", "paper_kinect", "paper_fused"):
        values = [r[key] for r in rows if r[key] is not None]
        mean[key] = float(np.mean(values)) if values else None
    lo, hi = rec.plan.working_range
    return _table(
        "Recognition per exercise",
        f"Every rep (correct and with form errors) at {lo:g}-{hi:g} m facing the sensor, "
        "recognised by the coach on its true frames; templates from other people through the "
        "same source. Paper: 30 people × 20 reps per exercise, real Kinect.",
        [_col("exercise", "exercise", "text"), *_recognition_columns("both")],
        [*rows, mean],
    )


def _sweep(
    rec: Records,
    title: str,
    cells: list[tuple[float, float]],
    key: str,
    reported: dict[float, float],
    note: str,
) -> dict:
    rows = []
    for distance, yaw in cells:
        keep = lambda r, d=distance, y=yaw: rec.correct_grid(r, d, y)  # noqa: E731
        x = distance if key == "distance" else yaw
        row = {key: x, "n": rec.count("kinefit", keep)}
        row |= {s: rec.accuracy(s, keep) for s in (*MEASURED, "truth")}
        row["paper_fused"] = reported.get(x)
        rows.append(row)
    unit = "m" if key == "distance" else "°"
    return _table(
        title, note, [_col(key, f"{key} ({unit})", "num"), *_recognition_columns("fused")], rows
    )


def recognition_by_distance(rec: Records) -> dict:
    cells = [(d, 0.0) for d in rec.plan.distances]
    return _sweep(
        rec,
        "Recognition vs distance",
        cells,
        "distance",
        paper.FUSED_BY_DISTANCE,
        "Correct reps, facing the sensor.",
    )


def recognition_by_yaw(rec: Records) -> dict:
    d = rec.plan.sweep_distance
    cells = [(d, y) for y in rec.plan.yaws]
    return _sweep(
        rec,
        "Recognition vs body angle",
        cells,
        "yaw",
        paper.FUSED_BY_YAW,
        f"Correct reps at {d:g} m; yaw 0 = facing the sensor, 90 = side on.",
    )


def _mean_errors(results: list[SessionResult], source: str, keep=lambda job: True) -> dict:
    chosen = [
        r.errors[source]
        for r in results
        if r.job.role != "template" and source in r.errors and keep(r.job)
    ]
    if not chosen:
        return {"mpjpe_mm": None, "abnormal": None, "sessions": 0}
    return {
        "mpjpe_mm": float(np.nanmean([e["mpjpe_mm"] for e in chosen])),
        "abnormal": float(np.mean([e["abnormal"] for e in chosen])),
        "sessions": len(chosen),
    }


def skeleton_accuracy(rec: Records) -> dict:
    rows = []
    for source in SKELETONS:
        # against the Kinect on the same sessions (the whole-recording path may run on a
        # subset of them, Plan.whole_recording)
        measured = {id(r.job) for r in rec.results if source in r.errors}
        kinect = _mean_errors(rec.results, "kinect", lambda j, m=measured: id(j) in m)
        kinect = kinect["mpjpe_mm"]
        all_ = _mean_errors(rec.results, source)
        working = _mean_errors(
            rec.results, source, lambda j: rec.plan.in_working_range(j.spec.distance, j.spec.yaw)
        )
        rows.append(
            {
                "source": LABELS[source],
                "mpjpe_mm": all_["mpjpe_mm"],
                "abnormal": all_["abnormal"],
                "working_mpjpe_mm": working["mpjpe_mm"],
                "working_abnormal": working["abnormal"],
                "over_kinect": all_["mpjpe_mm"] / kinect if kinect else None,
                "sessions": all_["sessions"],
            }
        )
    lo, hi = rec.plan.working_range
    return _table(
        "Skeleton accuracy against the simulator's truth",
        "MPJPE (mm) and abnormal frames (any joint > 100 mm off, a bone > 20 % off its "
        "length, or a joint missing; bench/fusion.py's definitions) over every test session. "
        "Kinefit fusion is the live (causal) fuser the coach runs on; 'whole recording' is "
        "the same fusion given the whole session at once (kinefit fuse --batch)"
        + (
            ", measured on the ablation's sessions only (its sessions column; MPJPE / Kinect "
            "against the Kinect on those sessions)."
            if rec.plan.whole_recording == "ablation"
            else "."
        ),
        [
            _col("source", "skeleton", "text"),
            _col("mpjpe_mm", "MPJPE, all", "mm"),
            _col("abnormal", "abnormal, all"),
            _col("working_mpjpe_mm", f"MPJPE, {lo:g}-{hi:g} m", "mm"),
            _col("working_abnormal", f"abnormal, {lo:g}-{hi:g} m"),
            _col("over_kinect", "MPJPE / Kinect", "ratio"),
            _col("sessions", "sessions", "int"),
        ],
        rows,
    )


ABLATION_ROWS = {
    "lm_dtw": ("LM + DTW", "paper fusion (ES, ED on)", "paper DTW", "paper"),
    "lm_only": ("LM only", "paper LM, ωS = ωD = 0", "paper DTW", "paper_lm_only"),
    "dtw_only": ("DTW only", "SDK skeleton, no LM", "paper DTW", "kinect"),
    "lm_euclidean": ("LM + Euclidean", "paper fusion (ES, ED on)", "lock-step", "paper"),
    "kinefit": ("Kinefit", "Kinefit fusion (live, causal)", "paper DTW", "kinefit"),
    "kinefit_batch": (
        "Kinefit, whole recording",
        "Kinefit fusion of the whole recording (fuse_batch)",
        "paper DTW",
        "kinefit_batch",
    ),
}


def ablation_table(rec: Records, ablation: dict[str, dict]) -> dict:
    rows = []
    for key, (name, skeleton, compare, source) in ABLATION_ROWS.items():
        errors = _mean_errors(rec.results, source, lambda j: j.ablation)
        reported = paper.ABLATION.get(key, {})
        rows.append(
            {
                "variant": name,
                "skeleton": skeleton,
                "comparison": compare,
                "mpjpe_mm": errors["mpjpe_mm"],
                "abnormal": errors["abnormal"],
                "deviation": ablation[key]["deviation_deg"],
                "recognition": ablation[key]["recognition"],
                "paper_mpjpe_mm": reported.get("mpjpe_mm"),
                "paper_deviation": reported.get("deviation"),
                "paper_abnormal": reported.get("abnormal"),
            }
        )
    lo, hi = rec.plan.working_range
    return _table(
        "Ablation",
        f"Correct-rep sessions at {lo:g}-{hi:g} m facing the sensor; recognition by the paper's "
        "recogniser (joint angles, 1-nearest-neighbour), deviation in degrees of joint angle "
        "to the nearest correct template of the exercise. Paper: Human3.6M. Our reading of "
        "each variant is under the table.",
        [
            _col("variant", "variant", "text"),
            _col("skeleton", "skeleton", "text"),
            _col("comparison", "comparison", "text"),
            _col("mpjpe_mm", "MPJPE", "mm"),
            _col("abnormal", "abnormal"),
            _col("deviation", "deviation (°)", "num"),
            _col("recognition", "1-NN recognition"),
            _col("paper_mpjpe_mm", "paper: MPJPE", "mm"),
            _col("paper_deviation", "paper: deviation", "num"),
            _col("paper_abnormal", "paper: abnormal"),
        ],
        rows,
    )


def speed_table(rec: Records) -> dict:
    """Compute per frame (median over sessions) and per recognition (after a rep ends)."""
    stage = {
        k: float(np.median([r.ms_per_frame[k] for r in rec.results if k in r.ms_per_frame]))
        for k in ("kinect", "lift", "paper", "kinefit", "features")
    }
    stages = {
        "kinect": ("kinect",),
        "lift": ("lift",),
        "paper": ("kinect", "lift", "paper"),
        "kinefit": ("kinect", "lift", "kinefit"),
    }
    reported = {
        "kinect": paper.SECONDS_PER_RECOGNITION["kinect"],
        "lift": paper.SECONDS_PER_RECOGNITION["openpose"],
        "paper": paper.SECONDS_PER_RECOGNITION["fused"],
        "kinefit": paper.SECONDS_PER_RECOGNITION["fused"],
    }
    rep_frames = float(
        np.mean([e - s + 1 for r in rec.results if r.job.role != "template" for s, e in r.reps])
    )
    rows = []
    for source in MEASURED:
        seconds = [r.seconds for r in rec.reps if r.source == source]
        live = [r.ms_per_frame for r in rec.live if r.source == source]
        per_frame = sum(stage[k] for k in stages[source]) + stage["features"]
        live_ms = float(np.median(live)) if live else None  # streamed sources only
        median = float(np.median(seconds)) if seconds else None
        rows.append(
            {
                "source": LABELS[source],
                "recognition_s": median,
                "recognition_p95_s": float(np.percentile(seconds, 95)) if seconds else None,
                "skeleton_ms": per_frame,
                "coach_ms": live_ms,
                "rep_total_s": (per_frame + (live_ms or 0.0)) * rep_frames / 1000 + (median or 0.0),
                "paper_s": reported[source],
            }
        )
    return _table(
        "Speed",
        "Wall-clock per worker process (the run's worker count, BLAS on one thread "
        "each). Recognition: the coach's result "
        "once a rep has ended (features → DTW → recognition, form, cues); per frame: building "
        "the skeleton (SDK map, depth lift, LM fusion) and features, and the live coach "
        "(segmenter + scoring spread over the stream; streamed sources only); per rep: all "
        f"of it over a mean rep of {rep_frames:.0f} frames. Not included: the 2D pose model "
        "(the simulator hands over keypoints; bench/pose2d.py: about 15 ms a frame) and the "
        "sensor itself. Paper: "
        f"{paper.HARDWARE}, seconds per recognition (its OpenPose row beside our lift).",
        [
            _col("source", "pipeline", "text"),
            _col("recognition_s", "s per recognition", "s"),
            _col("recognition_p95_s", "p95", "s"),
            _col("skeleton_ms", "skeleton ms/frame", "ms"),
            _col("coach_ms", "live coach ms/frame", "ms"),
            _col("rep_total_s", "s per rep, all", "s"),
            _col("paper_s", "paper: s per recognition", "s"),
        ],
        rows,
    )


def form_error_table(rec: Records) -> dict:
    rows = []
    for exercise in rec.plan.exercises:
        references = [
            r
            for r in rec.reps
            if r.exercise == exercise
            and rec.job(r).role == "grid"
            and rec.working(r)
            and r.predicted == r.exercise
        ]
        for error in get_exercise(exercise).form_errors:
            done = [
                r
                for r in rec.reps
                if r.exercise == exercise and rec.job(r).spec.form_error == error.name
            ]
            n = sum(r.source == "kinefit" for r in done)
            if not n:
                continue
            row = {"exercise": exercise, "error": error.name, "joint": error.joint, "n": n}
            for source in ("truth", *MEASURED):
                flagged = [r for r in done if r.source == source]
                row[f"recall_{source}"] = _share(
                    r.predicted == r.exercise and not r.standard for r in flagged
                )
                row[f"false_{source}"] = _share(
                    not r.standard for r in references if r.source == source
                )
                detected = [r for r in flagged if r.predicted == r.exercise and not r.standard]
                row[f"cue_{source}"] = _share(names_error_joint(r.cues, error) for r in detected)
                row[f"moved_{source}"] = _share(names_moved_joint(r.cues, error) for r in detected)
            rows.append(row)
    columns = [
        _col("exercise", "exercise", "text"),
        _col("error", "form error", "text"),
        _col("joint", "cue should name", "text"),
        _col("n", "reps", "int"),
    ]
    columns += [_col(f"recall_{s}", f"recall, {LABELS[s]}") for s in ("truth", "kinect", "kinefit")]
    columns += [_col(f"false_{s}", f"false alarms, {LABELS[s]}") for s in ("kinect", "kinefit")]
    columns += [_col(f"cue_{s}", f"cue names the joint, {LABELS[s]}") for s in ("truth", "kinefit")]
    columns += [_col("moved_kinefit", f"cue names a joint it moves, {LABELS['kinefit']}")]
    return _table(
        "Form-error detection",
        f"Each error at severity {rec.plan.severity:g}, {rec.plan.error_distance:g} m facing the "
        "sensor; correct references only (one-class: nothing is enrolled as a mistake). "
        "Recall: the error's reps recognised as the exercise and judged 'needs correction'. "
        "False alarms: the exercise's correct reps in the working range judged so (the same "
        "for every error of an exercise). Cue: of the detected reps, the first cue naming a "
        "joint names the error's joint, or (last column) any joint the error moves "
        "(pipeline/evaluation/cue_joints.py says how cues are read).",
        columns,
        rows,
    )


def live_table(rec: Records) -> dict:
    rows = []
    for source in MEASURED:
        for label, keep in (("working range", rec.working), ("all test sessions", lambda r: True)):
            chosen = [r for r in rec.live if r.source == source and keep(r)]
            if not chosen:
                continue
            done = sum(r.reps for r in chosen)
            rows.append(
                {
                    "source": LABELS[source],
                    "where": label,
                    "sessions": len(chosen),
                    "reps": done,
                    "exact": _share(r.counted == r.reps for r in chosen),
                    "off": float(np.mean([abs(r.counted - r.reps) for r in chosen])),
                    "counted": sum(min(r.counted, r.reps) for r in chosen) / done,
                    "segmented": sum(r.segmented for r in chosen),
                }
            )
    return _table(
        "End to end: live segmentation + recognition",
        "Each test session streamed frame by frame through LiveCoach (as the worker runs it); "
        "a rep counts when the live coach cuts it and names the exercise done.",
        [
            _col("source", "skeleton", "text"),
            _col("where", "sessions", "text"),
            _col("sessions", "n", "int"),
            _col("reps", "reps done", "int"),
            _col("segmented", "reps listed (any exercise)", "int"),
            _col("counted", "reps counted"),
            _col("exact", "sessions counted exactly"),
            _col("off", "mean |count − reps|", "num"),
        ],
        rows,
    )


def _goal(name: str, target: float, measured: float | None, higher: bool, fmt: str) -> dict:
    met = None if measured is None else (measured >= target if higher else measured <= target)
    return {
        "goal": name,
        "target": target,
        "measured": measured,
        "met": met,
        "format": fmt,
        "direction": "≥" if higher else "≤",
    }


def goals_table(tables: dict) -> dict:
    by_exercise = tables["recognition_by_exercise"]["rows"][-1]["kinefit"]
    far = next(
        (r["kinefit"] for r in tables["recognition_by_distance"]["rows"] if r["distance"] == 4.5),
        None,
    )
    yaw60 = next(
        (r["kinefit"] for r in tables["recognition_by_yaw"]["rows"] if r["yaw"] == 60), None
    )
    accuracy = {r["source"]: r for r in tables["skeleton_accuracy"]["rows"]}
    speed = next(r for r in tables["speed"]["rows"] if r["source"] == LABELS["kinefit"])
    g = paper.GOALS
    rows = [
        _goal(
            "fused recognition, 2-3.5 m (mean over exercises)",
            g["fused_recognition_2_to_3_5m"],
            by_exercise,
            True,
            "pct",
        ),
        _goal(
            "fused recognition at 4.5 m (paper 41.7 %)",
            g["fused_recognition_4_5m"],
            far,
            True,
            "pct",
        ),
        _goal(
            "fused recognition at 60° yaw (paper 88 %)",
            g["fused_recognition_yaw_60"],
            yaw60,
            True,
            "pct",
        ),
        _goal(
            "Kinefit fusion MPJPE / raw Kinect (live, causal)",
            g["kinefit_mpjpe_over_kinect"],
            accuracy[LABELS["kinefit"]]["over_kinect"],
            False,
            "ratio",
        ),
        _goal(
            "Kinefit fusion MPJPE / raw Kinect (whole recording)",
            g["kinefit_mpjpe_over_kinect"],
            accuracy[LABELS["kinefit_batch"]]["over_kinect"],
            False,
            "ratio",
        ),
        _goal(
            "seconds per recognition (paper 1.07)",
            g["seconds_per_recognition"],
            speed["recognition_s"],
            False,
            "s",
        ),
    ]
    cols = [
        _col("goal", "goal", "text"),
        _col("direction", "", "text"),
        _col("target", "target", "row"),
        _col("measured", "measured", "row"),
        _col("met", "met", "bool"),
    ]
    note = (
        "Kinefit's live (causal) fusion throughout; the MPJPE goal also for the same fusion "
        "of whole recordings (kinefit fuse --batch), which the live coach cannot use."
    )
    return _table("Goals (issue 9)", note, cols, rows)


def sweeps(tables: dict, results: list[SessionResult], plan: Plan) -> dict:
    """Series for the plots: recognition and MPJPE against distance and yaw."""
    out = {}
    for key, name in (("distance", "recognition_by_distance"), ("yaw", "recognition_by_yaw")):
        rows = tables[name]["rows"]
        out[f"recognition_{key}"] = {
            "x": [r[key] for r in rows],
            "series": {LABELS[s]: [r[s] for r in rows] for s in (*MEASURED, "truth")}
            | {"paper (reported, fused)": [r["paper_fused"] for r in rows]},
        }
    cells = {
        "distance": [(d, 0.0) for d in plan.distances],
        "yaw": [(plan.sweep_distance, y) for y in plan.yaws],
    }
    for key, grid in cells.items():
        series = {}
        for source in SKELETONS:
            series[LABELS[source]] = [
                _mean_errors(
                    results,
                    source,
                    lambda j, d=d, y=y: (
                        j.role == "grid" and j.spec.distance == d and j.spec.yaw == y
                    ),
                )["mpjpe_mm"]
                for d, y in grid
            ]
        out[f"mpjpe_{key}"] = {
            "x": [d if key == "distance" else y for d, y in grid],
            "series": series,
        }
    return out


def build(
    plan: Plan,
    results: list[SessionResult],
    reps: list[RepRecord],
    live: list[LiveRecord],
    ablation: dict[str, dict],
) -> dict:
    """Every table, the plot series, the plan and the caveat, as one JSON-able dict."""
    rec = Records(plan, results, reps, live)
    tables = {
        "recognition_by_exercise": recognition_by_exercise(rec),
        "recognition_by_distance": recognition_by_distance(rec),
        "recognition_by_yaw": recognition_by_yaw(rec),
        "skeleton_accuracy": skeleton_accuracy(rec),
        "ablation": ablation_table(rec, ablation),
        "speed": speed_table(rec),
        "form_errors": form_error_table(rec),
        "live": live_table(rec),
    }
    tables = {"goals": goals_table(tables), **tables}
    tests = [r for r in results if r.job.role != "template"]
    return {
        "kind": "kinefit-eval-sim",
        "plan": asdict(plan)
        | {
            "sessions": len(results),
            "test_sessions": len(tests),
            "placements": placements(plan),
            "test_reps": sum(len(r.reps) for r in tests),
        },
        "caveat": CAVEAT,
        "ablation_reading": ABLATION_READING,
        "tables": tables,
        "sweeps": sweeps(tables, results, plan),
    }
