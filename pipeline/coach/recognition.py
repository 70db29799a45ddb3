"""What recognition says of a movement: a type of its own, shared by the coach that
recognises and the live segmenter that weighs its answers (which the coach imports)."""

from __future__ import annotations

import math
from typing import NamedTuple


class Recognition(NamedTuple):
    """Which exercise a movement is (None: none), whether it was done mirrored, and how
    near that exercise's nearest template it is, as a share of the distance beyond which it
    would be ``unknown`` (above 1: named only as clearly nearer it than any other). The
    live segmenter weighs two readings of one stream by it: a deep squat joined at its
    bottom, cut from bottom to bottom, is nearest a sit to stand, at 1.6 of that distance,
    while the same stream cut from standing to standing is a squat at 0.07."""

    name: str | None
    mirrored: bool = False
    nearness: float = math.inf
