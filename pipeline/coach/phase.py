"""How far through a template a candidate rep has got: open-end DTW on a motion-axis level.

INPUT: a candidate rep's level on one motion axis (n,) (0 at its start, as the detector sees
it) and the level curves of that axis's templates (each (m,), 0 at the templates' rest).
OUTPUT: the *phase* in [0, 1]: the share of a template the whole candidate aligns with, the
median over its nearest templates; the candidate is scaled to each template's peak first, so
a shallow rep compares by its shape.

Why: a level that falls part-way and rises again is either the end of a rep followed by the
next one, or the middle of one rep that moves twice (UI-PRMD hurdle steps lifted twice). The
level alone cannot tell them apart; the templates can. Open-end DTW (the template's end left
free: psi relaxation, Silva et al. 2016, dtaidistance's C kernel) aligns the whole candidate
with a template prefix; a candidate that matches the first half of a template best is half a
rep. Several nearest templates vote (median) so one odd recording cannot cut or merge reps.
"""

from __future__ import annotations

import numpy as np
from dtaidistance import dtw

NEAREST = 5


def phase(candidate: np.ndarray, curves: list[np.ndarray]) -> float:
    """Median share of its nearest ``NEAREST`` templates the candidate aligns with (1.0
    when there are no templates or the candidate is too short to say)."""
    candidate = np.ascontiguousarray(candidate, dtype=np.float64)
    if not curves or len(candidate) < 2 or not np.isfinite(candidate).all():
        return 1.0
    top = candidate.max()
    if top <= 0:
        return 1.0
    found = []
    for curve in curves:
        scaled = candidate * (curve.max() / top)  # shape, not size: a shallow rep is whole
        _, acc = dtw.warping_paths_fast(scaled, curve, psi=(0, 0, 0, len(curve)), psi_neg=False)
        last = acc[-1, 1:]  # the whole candidate against each template prefix
        j = int(np.argmin(last))
        found.append((float(last[j]), (j + 1) / len(curve)))
    found.sort()
    return float(np.median([share for _, share in found[:NEAREST]]))
