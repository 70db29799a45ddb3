"""``kinefit eval uiprmd DIR [--json]``: measure the coach (leave-one-subject-out)."""

from __future__ import annotations

import argparse
import json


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
    uiprmd.set_defaults(run=run_uiprmd)


def run_uiprmd(args: argparse.Namespace) -> int:
    from pipeline.coach.evaluation import evaluate_uiprmd

    result = evaluate_uiprmd(args.folder, baseline=not args.no_baseline)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:<40} {value:.3f}" if isinstance(value, float) else f"{key:<40} {value}")
    return 0
