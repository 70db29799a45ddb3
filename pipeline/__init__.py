"""Kinefit's computation: skeletons, files, simulation, fusion and coaching; no web imports.

The names below load on first use (PEP 562), so a process that needs one part — the
simulator's own process, a CLI command — does not import the coach and the fuser too
(1.7 s of the simulator process's 1.8 s of imports).
"""

from importlib import import_module
from typing import TYPE_CHECKING

_HOMES = {
    "Coach": "pipeline.coach.coach",
    "LiveCoach": "pipeline.coach.live",
    "KinefitError": "pipeline.errors",
    "SequenceFormatError": "pipeline.errors",
    "Frame": "pipeline.frame",
    "FusedSkeleton": "pipeline.fusion",
    "Fuser": "pipeline.fusion",
    "FusionConfig": "pipeline.fusion",
    "SkeletonSequence": "pipeline.sequence",
}
__all__ = sorted(_HOMES)


def __getattr__(name: str) -> object:
    if name not in _HOMES:
        raise AttributeError(f"module 'pipeline' has no attribute {name!r}")
    value = getattr(import_module(_HOMES[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES})


if TYPE_CHECKING:  # what static tools see
    from pipeline.coach.coach import Coach as Coach
    from pipeline.coach.live import LiveCoach as LiveCoach
    from pipeline.errors import KinefitError as KinefitError
    from pipeline.errors import SequenceFormatError as SequenceFormatError
    from pipeline.frame import Frame as Frame
    from pipeline.fusion import FusedSkeleton as FusedSkeleton
    from pipeline.fusion import Fuser as Fuser
    from pipeline.fusion import FusionConfig as FusionConfig
    from pipeline.sequence import SkeletonSequence as SkeletonSequence
