"""``kinefit eval uiprmd DIR [--json] [--no-baseline] [--unnamed]``: measure the coach
(leave-one-subject-out);
``kinefit eval sim [--quick] [--json] [--report DIR] [--exercises NAMES]``: the paper's
experiments on the simulator, with an HTML report."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("eval", help="measure the coach on real or simulated data")
    targets = parser.add_subparsers(dest="target", required=True, metavar="TARGET")
    uiprmd = targets.add_parser(
        "uiprmd",
        help="leave-one-subject-out on UI-PRMD",
        description="Leave-one-subject-out on a UI-PRMD folder: movement recognition,"
        " correct-vs-incorrect (correct references only, and with error examples), rep"
        " counts on joined 10-rep streams, and the paper-faithful baseline in the same run.",
    )
    uiprmd.add_argument("folder", metavar="DIR")
    uiprmd.add_argument("--json", action="store_true", help="one JSON object")
    uiprmd.add_argument("--no-baseline", action="store_true", help="skip the paper baseline")
    uiprmd.add_argument(
        "--unnamed",
        action="store_true",
        help="enrol every file as a group of its own, as files that name no subject are"
        " (the coach infers the persons)",
    )
    uiprmd.set_defaults(run=run_uiprmd)
    sim = targets.add_parser(
        "sim",
        help="the paper's experiments on the simulator, with a report",
        description="Simulator sessions of the paper's five exercises (template people and"
        " test people apart) through the whole pipeline: recognition per exercise and source,"
        " vs distance and body angle, the ablation, speed, form-error detection, live counts;"
        " the paper's numbers beside ours.",
    )
    sim.add_argument("--quick", action="store_true", help="a small plan (about 2 minutes)")
    sim.add_argument("--json", action="store_true", help="print the results as one JSON object")
    sim.add_argument("--report", metavar="DIR", type=Path, help="write the HTML report here")
    sim.add_argument(
        "--uiprmd-json",
        metavar="FILE",
        type=Path,
        help="output of `kinefit eval uiprmd --json`, for the report's real-data section",
    )
    sim.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    sim.add_argument(
        "--exercises",
        metavar="NAME[,NAME...]",
        help="only these of the paper's five exercises (a quicker look at one or two)",
    )
    sim.set_defaults(run=run_sim)


def run_uiprmd(args: argparse.Namespace) -> int:
    from pipeline.coach.evaluation import evaluate_uiprmd

    result = evaluate_uiprmd(args.folder, baseline=not args.no_baseline, named=not args.unnamed)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:<40} {value:.3f}" if isinstance(value, float) else f"{key:<40} {value}")
    return 0


def _read_uiprmd(path: Path) -> dict:
    from pipeline.errors import KinefitError

    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise KinefitError(f"{path}: not JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(data, dict) or "recognition_correct" not in data:
        raise KinefitError(f"{path}: not the output of `kinefit eval uiprmd --json`")
    return data


def _exercises(names: str) -> tuple[str, ...]:
    from pipeline.errors import KinefitError
    from pipeline.sim.exercises import PAPER_EXERCISES

    chosen = tuple(dict.fromkeys(n.strip() for n in names.split(",") if n.strip()))
    unknown = [n for n in chosen if n not in PAPER_EXERCISES]
    if unknown or not chosen:
        raise KinefitError(
            f"--exercises {names}: expected some of {', '.join(PAPER_EXERCISES)}"
            + (f" (not {', '.join(unknown)})" if unknown else "")
        )
    return chosen


def run_sim(args: argparse.Namespace) -> int:
    from pipeline.evaluation.design import full_plan, quick_plan
    from pipeline.evaluation.report import fmt, write_report
    from pipeline.evaluation.run import run_plan

    uiprmd = _read_uiprmd(args.uiprmd_json) if args.uiprmd_json else None  # fail before running
    plan = quick_plan() if args.quick else full_plan()
    if args.exercises:
        plan = replace(plan, exercises=_exercises(args.exercises))
    result = run_plan(
        plan, workers=max(1, args.workers), progress=lambda m: print(m, file=sys.stderr)
    )
    if args.report:
        page = write_report(args.report, result, uiprmd)
        print(f"report: {page}", file=sys.stderr)
    if args.json:
        print(json.dumps(result))
        return 0
    for row in result["tables"]["goals"]["rows"]:
        measured = fmt(row["measured"], row["format"])
        verdict = {True: "met", False: "NOT met", None: "not measured"}[row["met"]]
        target = fmt(row["target"], row["format"])
        print(f"{row['goal']:<52} {measured:>9}  {row['direction']} {target:<8} {verdict}")
    return 0
