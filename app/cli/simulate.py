"""``kinefit simulate``: a person training in front of a virtual Kinect v2, to a file."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "simulate",
        help="simulate a Kinect v2 training session",
        description="Simulate a session (2D keypoints, depth images, the Kinect skeleton and"
        " the ground truth). OUT.npz holds the whole recording; OUT.json/.csv only the"
        " Kinect skeleton as a skeleton sequence. --list shows exercises and form errors.",
    )
    parser.add_argument("--list", action="store_true", help="list exercises and form errors")
    parser.add_argument("--exercise", default="deep_squat")
    parser.add_argument("--reps", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--distance", type=float, default=2.5, help="metres (1.0-5.0)")
    parser.add_argument("--yaw", type=float, default=0.0, help="degrees turned away (0-90)")
    parser.add_argument("--height", type=float, help="metres (1.50-1.95; default from seed)")
    parser.add_argument("--build", type=float, help="0.85 slim … 1.25 heavy (default from seed)")
    parser.add_argument("--form-error", help="a form error of the exercise (see --list)")
    parser.add_argument("--severity", type=float, default=1.0, help="0-1")
    parser.add_argument("--side", choices=("right", "left"), default="right")
    parser.add_argument("--tempo", type=float, default=1.0, help=">1 is slower")
    parser.add_argument("--walk-in", action="store_true", help="walk into position first")
    parser.add_argument("--no-depth", action="store_true", help="leave depth images out")
    parser.add_argument("--out", type=Path, help="FILE.npz (recording) or FILE.json/.csv")
    parser.set_defaults(run=run)


def _list() -> None:
    from pipeline.sim.exercises import EXERCISES

    for exercise in EXERCISES.values():
        side = " (one-sided)" if exercise.one_sided else ""
        print(f"{exercise.name}{side}: {exercise.description}")
        for error in exercise.form_errors:
            print(f"    --form-error {error.name}: {error.description}")


RANGES = {  # option: (lowest, highest, unit); the body's are pipeline.sim.body's
    "reps": (1, 100, ""),  # as the API's; 100 000 filled the machine's 24 GB and was killed
    "seed": (0, 2**32 - 1, ""),
    "distance": (1.0, 5.0, " m"),
    "yaw": (0.0, 90.0, "°"),
}


def _check_ranges(args: argparse.Namespace) -> None:
    """Refuse a number out of range before anything runs: a traceback from deep in the
    simulator (a body of height 0), or memory filled, is no answer to a typo."""
    from pipeline.errors import KinefitError
    from pipeline.sim.body import BUILD, HEIGHT_M

    body = {"height": (*HEIGHT_M, " m"), "build": (*BUILD, "")}
    for name, (lowest, highest, unit) in (RANGES | body).items():
        value = getattr(args, name)
        if value is not None and not lowest <= value <= highest:
            raise KinefitError(f"--{name} must lie in {lowest}-{highest}{unit}, got {value}")


def run(args: argparse.Namespace) -> int:
    from pipeline.errors import KinefitError
    from pipeline.io import write_recording, write_sequence
    from pipeline.sim.motion import SessionSpec
    from pipeline.sim.session import simulate

    if args.list:
        _list()
        return 0
    if args.out is None:
        raise KinefitError("--out FILE.npz|.json|.csv is required")
    _check_ranges(args)
    try:
        spec = SessionSpec(
            exercise=args.exercise,
            reps=args.reps,
            seed=args.seed,
            distance=args.distance,
            yaw=args.yaw,
            height=args.height,
            build=args.build,
            form_error=args.form_error,
            severity=args.severity,
            side=args.side,
            tempo=args.tempo,
            walk_in=args.walk_in,
        )
    except (KeyError, ValueError) as exc:
        raise KinefitError(str(exc).strip("'\"")) from None
    npz = args.out.suffix.lower() == ".npz"
    recording = simulate(spec, with_depth=npz and not args.no_depth)
    if npz:
        write_recording(recording, args.out)
    else:
        write_sequence(recording.sensor_sequence(), args.out)
    meta = recording.metadata
    print(
        f"wrote {args.out}: {meta['exercise']}, {meta['n_reps']} reps, {recording.n_frames}"
        f" frames ({recording.n_frames / recording.fps:.1f} s), height {meta['height_m']:.2f} m,"
        f" {spec.distance:g} m, yaw {spec.yaw:g}°"
        + (f", form error {spec.form_error} ({spec.severity:g})" if spec.form_error else "")
    )
    return 0
