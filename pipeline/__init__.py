"""Kinefit's computation: skeletons, files, simulation, fusion and coaching; no web imports."""

from pipeline.coach.coach import Coach as Coach
from pipeline.coach.live import LiveCoach as LiveCoach
from pipeline.errors import KinefitError as KinefitError
from pipeline.errors import SequenceFormatError as SequenceFormatError
from pipeline.frame import Frame as Frame
from pipeline.fusion import FusedSkeleton as FusedSkeleton
from pipeline.fusion import Fuser as Fuser
from pipeline.fusion import FusionConfig as FusionConfig
from pipeline.sequence import SkeletonSequence as SkeletonSequence
