"""Kinefit's computation: skeletons, files, simulation, fusion and coaching; no web imports."""

from pipeline.errors import KinefitError as KinefitError
from pipeline.errors import SequenceFormatError as SequenceFormatError
from pipeline.sequence import SkeletonSequence as SkeletonSequence
