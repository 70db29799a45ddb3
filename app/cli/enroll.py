"""``kinefit enroll FILE... --exercise NAME --templates DIR``: add reference moves."""

from __future__ import annotations

import argparse
import contextlib
import sys


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "enroll",
        help="add skeleton files as templates of an exercise",
        description="Add each FILE (any format Kinefit reads) as a reference of the exercise"
        " in the template folder DIR (created if new). A file holding several reps is cut"
        " into reps first. With --incorrect the files are examples of the exercise done"
        " wrongly (optionally a named error, e.g. --error knees_caving). The coach calibrates"
        " its thresholds across persons: name whose move it is with --person, else a file's"
        " subject (UI-PRMD's sNN) or the file itself is taken as one, and when no file says,"
        " the coach infers the persons from the reps.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument(
        "--exercise", required=True, help="the exercise's name (letters, digits, spaces, _ - .)"
    )
    parser.add_argument("--templates", required=True, metavar="DIR")
    parser.add_argument("--incorrect", action="store_true", help="examples of mistakes")
    parser.add_argument("--error", metavar="LABEL", help="the mistake's name (with --incorrect)")
    parser.add_argument("--person", metavar="NAME", help="whose move the files are (all of them)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pipeline.coach.reps import split_reps
    from pipeline.coach.templates import DuplicateTemplate, TemplateLibrary, check_name, group_of
    from pipeline.errors import KinefitError
    from pipeline.io import read_sequence

    if args.error is not None and not args.incorrect:
        raise KinefitError("--error needs --incorrect")
    check_name("exercise", args.exercise)
    for kind, name in (("error", args.error), ("person", args.person)):
        if name is not None:  # given empty, it is a mistake too, not "no name"
            check_name(kind, name)
    sequences = [(path, read_sequence(path)) for path in args.files]  # all readable first
    library = TemplateLibrary(args.templates, create=True)
    reps = [
        (seq.slice(start, end + 1) if (start, end) != (0, seq.n_frames - 1) else seq,
         f"{path}:{start}-{end}", group_of(str(path), seq.metadata.get("subject"), args.person))
        for path, seq in sequences
        for start, end in split_reps(seq)
    ]  # fmt: skip
    added, again = [], []
    try:  # all of them or none: a rep refused takes back those of the files before it
        labels = {"correct": not args.incorrect, "error": args.error}
        for rep, source, group in reps:
            try:
                added.append(library.add(rep, args.exercise, **labels, source=source, group=group))
            except DuplicateTemplate as exc:  # enrolling a file again changes nothing
                print(f"kinefit enroll: {exc}; not enrolled again", file=sys.stderr)
                again.append(exc.template)
    except BaseException:
        for template in added:
            with contextlib.suppress(KinefitError, OSError):
                library.remove(template.id)
        raise
    kind = "error example" if args.incorrect else "reference"
    plural = "" if len(added) == 1 else "s"
    skipped = f" ({len(again)} already there)" if again else ""
    print(f"enrolled {len(added)} {kind}{plural} of {args.exercise} in {args.templates}{skipped}")
    return 0
