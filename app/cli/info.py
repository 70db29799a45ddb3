"""``kinefit info FILE...``: what a skeleton file holds (layout, length, gaps, bone lengths),
or a RealSense recording (streams, length)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
from pathlib import Path

from pipeline.io import read_sequence_and_format
from pipeline.summary import SequenceSummary, summarize


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "info",
        help="describe skeleton files",
        description="Layout, frames, fps, duration, missing joints and kinefit15 bone lengths"
        " (mean ± std) of any file Kinefit reads.",
    )
    parser.add_argument("files", nargs="+", metavar="FILE")
    parser.add_argument("--json", action="store_true", help="one JSON object per file")
    parser.set_defaults(run=run)


def _number(value: float) -> float | None:
    return None if math.isnan(value) else round(value, 3)


def _as_json(path: str, fmt: str, summary: SequenceSummary) -> str:
    data = dataclasses.asdict(summary)
    for bone in data["bones"]:
        bone["mean_mm"], bone["std_mm"] = _number(bone["mean_mm"]), _number(bone["std_mm"])
    return json.dumps({"file": path, "format": fmt, **data})


def _fact(key: str, value: object) -> str:
    """One metadata entry, short: nested values are summarised, not dumped."""
    if isinstance(value, dict):
        return f"{key}={{{len(value)} fields}}"
    if isinstance(value, list):
        return f"{key}=[{len(value)}]"
    return f"{key}={value}"


def _as_text(path: str, fmt: str, s: SequenceSummary) -> str:
    lines = [
        f"file       {path}",
        f"format     {fmt}",
        f"layout     {s.layout} ({s.n_joints} joints)",
        f"frames     {s.n_frames} at {s.fps:g} fps = {s.duration_s:.2f} s",
        f"missing    {100 * s.missing_rate:.1f} % of joint-frames",
    ]
    worst = sorted(s.missing_by_joint.items(), key=lambda kv: -kv[1])[:3]
    if worst and worst[0][1] > 0:
        lines.append(
            "           most missing: " + ", ".join(f"{j} {100 * v:.1f} %" for j, v in worst if v)
        )
    if s.metadata:
        lines.append("metadata   " + " ".join(_fact(k, v) for k, v in s.metadata.items()))
    reps = s.metadata.get("reps")
    if isinstance(reps, list):
        spans = ", ".join(f"{a}-{b}" for a, b in reps[:6]) + (", …" if len(reps) > 6 else "")
        lines.append(f"reps       {len(reps)} (frames {spans})" if reps else "reps       none")
    lines.append("bones (kinefit15)                    mean mm    std mm   frames")
    for b in s.bones:
        lines.append(f"  {b.name:<34} {b.mean_mm:8.1f}  {b.std_mm:8.1f}   {b.frames:6d}")
    return "\n".join(lines)


def _realsense(path: str, as_json: bool) -> str:
    """A RealSense recording: its streams and length (a skeleton comes of `kinefit fuse`)."""
    from app.realsense import RealSenseStream

    facts = RealSenseStream(path).describe()
    if as_json:
        return json.dumps({"file": path, **facts})
    depth = facts["depth"]
    return "\n".join([
        f"file       {path}",
        "format     realsense recording",
        f"frames     {facts['frames']} at {facts['fps']:g} fps = {facts['duration_s']:.2f} s",
        "colour     " + ("×".join(map(str, facts["color"])) if facts["color"] else "none"),
        "depth      " + (f"{depth[0]}×{depth[1]}, unit {facts['depth_unit_mm']:g} mm"
                         if depth else "none"),
        f"skeleton   none yet: kinefit fuse {path} OUT.json",
    ])  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from app.realsense import RECORDING_SUFFIXES

    for i, path in enumerate(args.files):
        if Path(path).suffix.lower() in RECORDING_SUFFIXES:
            print(("\n" if i and not args.json else "") + _realsense(path, args.json))
            continue
        seq, fmt = read_sequence_and_format(path)
        summary = summarize(seq)
        if args.json:
            print(_as_json(path, fmt, summary))
        else:
            print(("\n" if i else "") + _as_text(path, fmt, summary))
    return 0
