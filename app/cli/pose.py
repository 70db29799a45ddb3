"""``kinefit pose IMAGE_OR_VIDEO [--out FILE] [--draw OUT]``: the 2D pose model on a file.

Writes the webcam-3D skeleton sequence (BlazePose-33, camera space in metres; the 2D
pixels and the model in the metadata) and, with ``--draw``, the input with the skeleton
drawn on it (an image for an image, a video for a video).
"""

from __future__ import annotations

import argparse
import sys


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "pose",
        help="run the 2D pose model on an image or a video",
        description="Find the person in an image or video file with BlazePose (ONNX, built by"
        " `kinefit models build`) and write a skeleton sequence: BlazePose-33 joints in"
        " metres in camera space (webcam-only 3D, a typical webcam's 65° field of view"
        " unless --hfov says otherwise), with the pixels in the metadata.",
    )
    parser.add_argument("input", metavar="IMAGE_OR_VIDEO")
    parser.add_argument("--out", metavar="FILE", help="skeleton sequence (.json/.csv/.npz)")
    parser.add_argument("--draw", metavar="OUT", help="overlay the skeleton: .png/.jpg or .mp4")
    parser.add_argument("--hfov", type=float, default=65.0, help="horizontal field of view, °")
    parser.add_argument("--smooth", action="store_true", help="One-Euro filter (videos)")
    parser.add_argument("--threads", type=int, default=1, help="onnxruntime threads")
    parser.add_argument(
        "--model",
        metavar="TOML",
        help="your own ONNX 2D model (pipeline/pose2d/plugin.py) instead of BlazePose: 2D"
        " keypoints only, so with --draw, not --out",
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from pipeline.errors import KinefitError
    from pipeline.io import write_sequence
    from pipeline.pose2d import BlazePose, OneEuroConfig
    from pipeline.pose2d.draw import draw_pose
    from pipeline.pose2d.media import VideoWriter, is_video, read_image, read_video, write_image
    from pipeline.pose2d.webcam3d import camera_positions, webcam_intrinsics
    from pipeline.sequence import SkeletonSequence

    if args.model and args.out:
        raise KinefitError(
            f"{args.model}: a plug-in model gives 2D keypoints only, no 3D skeleton for --out"
            " (check it with --draw; `kinefit serve --pose-model` lifts them through depth)"
        )
    video = is_video(args.input)
    if video:
        fps, frames = read_video(args.input)
    else:
        fps, frames = 30.0, iter([read_image(args.input)])
    if args.model:
        from pipeline.pose2d.topdown import load_topdown

        model = load_topdown(args.model, threads=args.threads)
    else:
        model = BlazePose(threads=args.threads, smoothing=OneEuroConfig() if args.smooth else None)
    writer = VideoWriter(args.draw, fps) if (args.draw and video) else None
    positions, confidence, pixels, size = [], [], [], None
    n_frames = seen = 0
    try:
        for i, bgr in enumerate(frames):
            size = bgr.shape[1], bgr.shape[0]
            pose = model.estimate(bgr, i / fps)
            n_frames, seen = n_frames + 1, seen + (pose is not None)
            if args.out and pose is None:
                positions.append(np.full((33, 3), np.nan))
                confidence.append(np.zeros(33))
                pixels.append(np.full((33, 2), np.nan))
            elif args.out:
                camera = webcam_intrinsics(*size, args.hfov)  # centred: the same mirrored
                positions.append(camera_positions(pose.mirrored(size[0]), camera))
                confidence.append(pose.confidence)
                pixels.append(pose.pixels)
            if args.draw:
                drawn = draw_pose(bgr, pose)
                writer.write(drawn) if writer else write_image(args.draw, drawn)
    finally:
        if writer:
            writer.close()
    print(f"{args.input}: {n_frames} frame(s), a person in {seen}", file=sys.stderr)
    if args.out:
        metadata = {
            "source": str(args.input),
            "model": "BlazePose full (MediaPipe 0.10.14, Apache-2.0) via kinefit models build",
            "image_size": list(size),
            "hfov_deg": args.hfov,
            "pixels": [[[None if np.isnan(v) else round(float(v), 2) for v in p] for p in f]
                       for f in pixels],
        }  # fmt: skip
        seq = SkeletonSequence(fps, "blazepose33", np.array(positions), np.array(confidence),
                               metadata)  # fmt: skip
        write_sequence(seq, args.out)
        print(f"wrote {args.out}", file=sys.stderr)
    return 0
