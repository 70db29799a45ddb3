"""The ``kinefit`` command line.

Each subcommand is one module in this package with a ``register(subparsers)`` function that
adds its parser and sets ``run``; the modules are found by name, so adding a command is
adding one file. Modules import heavy dependencies inside ``run``, so ``kinefit --help``
stays fast. Any :class:`~pipeline.errors.KinefitError` (bad input) becomes one line on stderr
and exit code 1; argparse's own usage errors exit with 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from pathlib import Path

from pipeline.errors import KinefitError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="kinefit",
        description="Kinefit: a real-time fitness coach on RGB-D skeletons.",
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module_info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not module_info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{module_info.name}").register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except KinefitError as exc:
        print(f"kinefit {args.command}: error: {exc}", file=sys.stderr)
    except FileNotFoundError as exc:
        folder = Path(str(exc.filename)).parent  # an output's folder, often: say which
        missing = "no such file" if folder.is_dir() else f"no such folder {str(folder)!r}"
        print(f"kinefit {args.command}: error: {exc.filename}: {missing}", file=sys.stderr)
    except PermissionError as exc:
        print(f"kinefit {args.command}: error: {exc.filename}: permission denied", file=sys.stderr)
    except BrokenPipeError:
        # the reader (e.g. `| head`) went away: stop quietly, as Unix tools do
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 1
