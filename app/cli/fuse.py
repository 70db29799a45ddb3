"""``kinefit fuse IN OUT``: fuse a recording's sensors into one kinefit15 skeleton sequence."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pipeline.frame import Frame


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "fuse",
        help="fuse a recording (or filter a skeleton file) into a kinefit15 sequence",
        description="A session recording (kinefit simulate's NPZ) is fused from its SDK"
        " skeleton and its 2D keypoints lifted through the depth images; a RealSense"
        " recording (.bag, .db3; the realsense extra) from its colour images through"
        " BlazePose (or --pose-model), lifted through its depth; a video through BlazePose"
        " (webcam-only 3D), as the live worker fuses them; any other skeleton"
        " file is run through the same kinematic fit as a single source (a filter: rigid"
        " bones, no glitches). OUT is JSON, CSV or NPZ by extension. With ground truth in the"
        " recording, MPJPE of the raw sources and of the result is printed.",
    )
    parser.add_argument("input", metavar="IN")
    parser.add_argument("output", metavar="OUT", nargs="?")
    parser.add_argument(
        "--sources",
        choices=("both", "kinect", "camera"),
        default="both",
        help="which of a recording's sources to fuse (default both)",
    )
    parser.add_argument("--paper", action="store_true", help="Li et al.'s fusion as published")
    parser.add_argument(
        "--batch",
        action="store_true",
        help="use the whole file: the body from the whole session, fitted forward and"
        " backward and smoothed (better offline, about 3.6x the time); default: as the live"
        " worker fuses",
    )
    parser.add_argument(
        "--pose-model",
        metavar="TOML",
        help="a RealSense recording: your own ONNX 2D model (pipeline/pose2d/plugin.py)"
        " instead of BlazePose",
    )
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="run the paper's coefficient calibration on IN's ground truth (or IN itself,"
        " taken as accurate) and print ωIK, ωS, ωD as JSON",
    )
    parser.set_defaults(run=run)


def _camera_frames(path: str) -> tuple[Iterator[Frame], float, bool]:
    """(frames, fps, has depth) of a RealSense recording or a video file, as the live
    sources give them."""
    from app.realsense import RECORDING_SUFFIXES, RealSenseStream
    from app.sources import color_frames
    from pipeline.pose2d.media import read_video

    if Path(path).suffix.lower() in RECORDING_SUFFIXES:
        stream = RealSenseStream(path)
        return stream.frames(), stream.fps, stream.has_depth
    fps, images = read_video(path)
    return color_frames(images, fps), fps, False


def _fuse_camera_file(args: argparse.Namespace) -> int:
    """Every frame of a RealSense recording or a video through the 2D model and the fuser,
    as the live worker would take them (but every frame, however long the model takes),
    levelled by the floor its depth images show, as the worker levels them."""
    import numpy as np

    from pipeline.errors import KinefitError
    from pipeline.floor import FloorTracker
    from pipeline.fusion import FusionConfig, fuse_observed
    from pipeline.io import write_sequence
    from pipeline.pose2d.frames import observations_of
    from pipeline.sequence import SkeletonSequence

    if args.calibrate:
        raise KinefitError(f"{args.input}: --calibrate needs ground truth, which it has not")
    if args.output is None:
        raise KinefitError("OUT is required (unless --calibrate)")
    if args.sources == "kinect":
        raise KinefitError(f"{args.input}: a camera's file has no sensor skeleton")
    frames, fps, has_depth = _camera_frames(args.input)
    if args.pose_model and not has_depth:
        raise KinefitError(f"{args.input}: no depth to lift a plug-in model's keypoints")
    if args.pose_model:
        from pipeline.pose2d.topdown import load_topdown

        model = load_topdown(args.pose_model)
    else:
        from pipeline.pose2d import BlazePose

        model = BlazePose()
    observed, timestamps, rotations = [], [], []
    floor = FloorTracker()  # a pitched camera's skeleton levelled, as the worker does
    for frame in frames:
        observed.append(observations_of(frame, model.estimate) if frame.color is not None else [])
        timestamps.append(frame.timestamp)
        floor.look(frame.depth, frame.camera.depth, frame.timestamp)
        rotations.append(floor.rotation)
    if not observed:
        raise KinefitError(f"{args.input}: no frames")
    config = FusionConfig.paper() if args.paper else FusionConfig()
    metadata = {"source": str(args.input), "sensor": "depth camera" if has_depth else "camera"}
    if floor.floor is not None:
        metadata.update(floor.floor.angles())
    fused = fuse_observed(observed, timestamps, fps, config, batch=args.batch,
                          metadata=metadata)  # fmt: skip
    if floor.floor is not None:
        levelled = np.einsum("tij,tkj->tki", np.array(rotations), fused.positions)
        fused = SkeletonSequence(
            fused.fps, fused.layout, levelled, fused.confidence, fused.metadata
        )
    write_sequence(fused, Path(args.output))
    seen = sum(bool(o) for o in observed)
    print(f"wrote {args.output}: {fused.n_frames} frames, kinefit15; a person in {seen}")
    return 0


def _mpjpe(estimate, truth) -> float:
    import numpy as np

    return float(np.nanmean(np.linalg.norm(estimate - truth, axis=-1)) * 1000)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from app.realsense import RECORDING_SUFFIXES
    from pipeline.errors import KinefitError
    from pipeline.fusion import FusionConfig, fuse_recording, fuse_sequence
    from pipeline.io import read_recording, write_sequence
    from pipeline.io.formats import read_sequence_and_format
    from pipeline.pose2d.media import is_video

    if Path(args.input).suffix.lower() in RECORDING_SUFFIXES or is_video(args.input):
        return _fuse_camera_file(args)
    seq, fmt = read_sequence_and_format(args.input)
    if args.pose_model:  # it was ignored without a word
        kind = "a skeleton file holds no images"
        if fmt == "recording":
            kind = "a simulator recording holds its keypoints"
        raise KinefitError(
            f"{args.input}: --pose-model runs on a RealSense recording's colour images, and {kind}"
        )
    recording = read_recording(args.input) if fmt == "recording" else None
    if args.calibrate:
        from pipeline.fusion_calibration import calibrate_coefficients

        accurate = (
            recording.truth
            if recording is not None and recording.truth is not None
            else seq.to_kinefit15().positions
        )
        coefficients = calibrate_coefficients([accurate])
        print(json.dumps(vars(coefficients)))
        return 0
    if args.output is None:
        raise KinefitError("OUT is required (unless --calibrate)")
    config = FusionConfig.paper() if args.paper else FusionConfig()
    if recording is not None:
        if args.sources != "kinect" and recording.depth is None:
            raise KinefitError(
                f"{args.input}: no depth images in this recording (made with --no-depth), so"
                " the camera source cannot be lifted; use --sources kinect"
            )
        fused = fuse_recording(recording, config, sources=args.sources, batch=args.batch)
    else:
        if args.sources == "camera":
            raise KinefitError(f"{args.input}: a skeleton file has no camera images to lift")
        fused = fuse_sequence(seq, config, batch=args.batch)
    write_sequence(fused, Path(args.output))
    message = f"wrote {args.output}: {fused.n_frames} frames, kinefit15"
    if recording is not None and recording.truth is not None:
        from pipeline.observation import kinect_observation, lift_observation

        frames = list(recording.frames())
        kinect = np.stack([kinect_observation(f).positions for f in frames])
        message += f"; MPJPE to truth: Kinect {_mpjpe(kinect, recording.truth):.1f} mm"
        if recording.depth is not None:
            lifted = np.stack([lift_observation(f).positions for f in frames])
            message += f", lift {_mpjpe(lifted, recording.truth):.1f} mm"
        message += f", fused {_mpjpe(fused.positions, recording.truth):.1f} mm"
    print(message)
    return 0
