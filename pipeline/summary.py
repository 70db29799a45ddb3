"""What a skeleton recording holds, in numbers a person checks first: length, gaps, bones.

Bone-length spread is the quickest sign of sensor error (real bones do not change length),
so it is reported per kinefit15 bone whatever the file's own layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.sequence import SkeletonSequence
from pipeline.skeleton import BONE_NAMES, JOINTS, bone_lengths


@dataclass(frozen=True)
class BoneStats:
    name: str
    mean_mm: float
    std_mm: float
    frames: int  # frames where both ends are present


@dataclass(frozen=True)
class SequenceSummary:
    layout: str
    n_frames: int
    n_joints: int
    fps: float
    duration_s: float
    missing_rate: float  # fraction of (frame, joint) pairs with confidence 0
    missing_by_joint: dict[str, float]  # kinefit15 joint → missing fraction
    bones: tuple[BoneStats, ...]
    metadata: dict


def summarize(seq: SkeletonSequence) -> SequenceSummary:
    canonical = seq.to_kinefit15()
    lengths = bone_lengths(canonical.positions) * 1000.0
    bones = []
    for name, column in zip(BONE_NAMES, lengths.T, strict=True):
        ok = column[np.isfinite(column)]
        bones.append(
            BoneStats(
                name,
                float(ok.mean()) if ok.size else float("nan"),
                float(ok.std()) if ok.size else float("nan"),
                int(ok.size),
            )
        )
    missing15 = (canonical.confidence == 0).mean(axis=0)
    return SequenceSummary(
        layout=seq.layout,
        n_frames=seq.n_frames,
        n_joints=seq.n_joints,
        fps=seq.fps,
        duration_s=seq.duration,
        missing_rate=float((seq.confidence == 0).mean()),
        missing_by_joint={name: float(v) for name, v in zip(JOINTS, missing15, strict=True)},
        bones=tuple(bones),
        metadata=dict(seq.metadata),
    )
