"""``kinefit convert IN OUT``: any readable skeleton file → JSON, CSV or NPZ (by extension)."""

from __future__ import annotations

import argparse

from pipeline.io import read_sequence, write_sequence


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "convert",
        help="convert a skeleton file to JSON, CSV or NPZ",
        description="Read any supported file (Kinefit JSON/CSV/NPZ, UI-PRMD, Kinect v2 export)"
        " and write it in the format of OUT's extension (.json, .csv, .npz). The layout is"
        " kept unless --kinefit15 asks for the canonical 15 joints.",
    )
    parser.add_argument("input", metavar="IN")
    parser.add_argument("output", metavar="OUT")
    parser.add_argument(
        "--kinefit15", action="store_true", help="map the joints to the kinefit15 layout"
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    seq = read_sequence(args.input)
    if args.kinefit15:
        seq = seq.to_kinefit15()
    write_sequence(seq, args.output)
    print(f"wrote {args.output}: {seq.n_frames} frames, layout {seq.layout}, {seq.fps:g} fps")
    return 0
