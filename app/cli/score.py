"""``kinefit score FILE... --templates DIR [--whole] [--json]``: recognise and score reps."""

from __future__ import annotations

import argparse
import json
import sys


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "score",
        help="recognise, score and give cues for the reps in skeleton files",
        description="Cut each FILE into reps (or take it whole with --whole) and score each"
        " against the templates in DIR. With --json, one line per file:"
        ' {"file", "reps": [{"start_frame", "end_frame", "exercise", "template",'
        ' "distance", "score", "standard", "cues", ...}]}.',
    )
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument("--templates", required=True, metavar="DIR")
    parser.add_argument("--whole", action="store_true", help="score each file as one rep")
    parser.add_argument("--json", action="store_true", help="one JSON line per file")
    parser.set_defaults(run=run)


def _print_text(path: str, results) -> None:
    print(f"{path}: {len(results)} rep{'s' if len(results) != 1 else ''}")
    for r in results:
        verdict = "standard" if r.standard else "needs correction"
        print(
            f"  frames {r.start_frame}-{r.end_frame}  {r.exercise:<28} score {r.score:5.1f}"
            f"  {verdict:<16} {'; '.join(r.cues)}"
        )


def _library(folder: str):
    """The templates, leaving out (with a warning) any whose file cannot be read, as the
    server does: one deleted or damaged file stopped every file from being scored. An
    index that cannot be read, or no template left, is an error: nothing to score against."""
    from app.library import GuardedLibrary
    from pipeline.coach.templates import TemplateError

    library = GuardedLibrary(folder, warn=lambda problem: None)  # said below, once
    problems = library.problems  # the index, and each file once, read now: before any output
    if library.index_problem is not None:
        raise TemplateError(library.index_problem)
    for problem in problems:
        print(f"kinefit score: warning: {problem}; scoring without it", file=sys.stderr)
    if not library.templates():  # else every file's "0 reps" would read as no rep in it
        left = " that can be read" if library.problems else ""
        raise TemplateError(
            f"{folder}: no template{left} to score against (add some with kinefit enroll)"
        )
    return library


def run(args: argparse.Namespace) -> int:
    from pipeline.coach.coach import Coach
    from pipeline.coach.reps import NotScorable, score_file
    from pipeline.errors import KinefitError
    from pipeline.io import read_sequence

    coach = Coach(_library(args.templates))
    failed = 0
    for path in args.files:
        try:
            seq = read_sequence(path)
        except (KinefitError, OSError) as exc:
            reason = f"{path}: no such file" if isinstance(exc, FileNotFoundError) else exc
            print(f"kinefit score: error: {reason}", file=sys.stderr)
            failed += 1
            continue
        try:
            results = score_file(coach, seq, whole=args.whole)
        except NotScorable as exc:
            print(f"kinefit score: error: {path}: {exc}", file=sys.stderr)
            failed += 1
            continue
        if args.json:
            print(json.dumps({"file": path, "reps": [r.to_json() for r in results]}))
        else:
            _print_text(path, results)
    return 1 if failed else 0
