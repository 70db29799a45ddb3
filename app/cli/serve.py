"""``kinefit serve [--source sim|replay FILE|video FILE|webcam N|realsense [FILE]]
[--pose-model TOML]``: the web app.

The token comes from the environment (``KINEFIT_TOKEN`` or ``KINEFIT_TOKEN_FILE``), never
from an argument, which any user of the machine could read in the process list.
"""

from __future__ import annotations

import argparse
import copy


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "serve",
        help="run the web app (dashboard, live stream, REST API, 3D avatar)",
        description="Serve the dashboard at http://HOST:PORT/ with the live source running in a"
        " worker process, the 3D avatar on its own (viser) port, the REST API under /api and"
        " its docs at /docs. Data (sessions, templates, recordings) lives in DIR. The"
        " simulator's exercises are enrolled from simulated people at the first start. Set"
        " KINEFIT_TOKEN to require 'Authorization: Bearer' on every change (and to listen"
        " beyond this machine); KINEFIT_PRIVATE=1 to require it for reads too.",
    )
    parser.add_argument(
        "--source",
        nargs="+",
        default=["sim"],
        metavar="KIND [ARG]",
        help="sim [EXERCISE] (default), replay FILE, video FILE, webcam N, or realsense [FILE]"
        " (a RealSense camera, or a recording of one; needs the realsense extra)",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to listen on; anything but loopback needs KINEFIT_TOKEN",
    )
    parser.add_argument("--port", type=int, default=8000, help="0: any free port")
    parser.add_argument("--viser-port", type=int, default=8081, help="taken: the next free one")
    parser.add_argument("--data", default="kinefit-data", metavar="DIR")
    parser.add_argument(
        "--pose-model",
        metavar="TOML",
        help="your own ONNX 2D model (pipeline/pose2d/plugin.py) for RGB-D sources;"
        " default BlazePose",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from app.schemas import plain_message
    from app.server import create_app, initial_source
    from app.settings import Settings
    from app.sources import check_playable
    from pipeline.errors import KinefitError

    kind, *rest = args.source
    if kind not in ("sim", "replay", "video", "webcam", "realsense") or len(rest) > 1:
        raise KinefitError(
            f"--source {' '.join(args.source)}: expected"
            " sim|replay FILE|video FILE|webcam N|realsense [FILE]"
        )
    options = (
        {"exercise": rest[0]}
        if kind == "sim" and rest
        else {"source_arg": rest[0] if rest else None}
    )
    try:
        settings = Settings(
            host=args.host, port=args.port, viser_port=args.viser_port, data_dir=args.data,
            source=kind, pose_model=args.pose_model, **options,
        )  # fmt: skip
        check_playable(initial_source(settings))  # a bad file or exercise fails here
        if settings.pose_model is not None:
            from pipeline.pose2d.topdown import load_topdown

            load_topdown(settings.pose_model)  # a bad model file fails here too
    except ValidationError as exc:
        raise KinefitError("; ".join(plain_message(e) for e in exc.errors())) from None
    config = uvicorn.Config(
        create_app(settings), host=settings.host, port=settings.port, log_config=_log_config()
    )
    server = uvicorn.Server(config)
    print(f"kinefit: dashboard at http://{settings.host}:{settings.port}/ (API docs at /docs)")
    print(f"kinefit: {security_line(settings)}", flush=True)
    server.run()
    return 0


def _log_config() -> dict:
    """uvicorn's logging, with the app's own ``kinefit`` log beside it from INFO on (the
    worker's changes of state, restarts, skipped templates), in uvicorn's format."""
    from uvicorn.config import LOGGING_CONFIG

    config = copy.deepcopy(LOGGING_CONFIG)
    config["loggers"]["kinefit"] = {"handlers": ["default"], "level": "INFO", "propagate": False}
    return config


def security_line(settings) -> str:
    """What the server lets whom do, said once at start."""
    if settings.bearer_token() is None:
        return (
            f"no KINEFIT_TOKEN: listening on {settings.host} only; anyone on this machine may"
            " change templates and sessions (set KINEFIT_TOKEN to listen further)"
        )
    reads = "reads and the live view need it too" if settings.private else "reads are open"
    return f"token set: changes need 'Authorization: Bearer'; {reads}"
