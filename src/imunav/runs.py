"""Stationary runs: the (start, stop) bounds of a rest mask and the gravity direction of each run.

Used by the offline pipeline (tilt measured against each run's mean specific force), the bias
trend (one knot per run), the preset choice (stance lengths) and the plots (shading).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import BoolArray
from imunav.frames import level_roll_pitch

__all__ = ["run_bounds", "run_tilts", "stationary_runs"]


@kernel
def run_bounds(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """(start, stop) of the True runs of ``mask`` as an (m, 2) array (stop exclusive)."""
    n = mask.shape[0]
    m = 0
    for k in range(n):
        if mask[k] and (k == 0 or not mask[k - 1]):
            m += 1
    out = np.empty((m, 2), dtype=np.int64)
    i = 0
    for k in range(n):
        if mask[k] and (k == 0 or not mask[k - 1]):
            out[i, 0] = k
        if mask[k] and (k == n - 1 or not mask[k + 1]):
            out[i, 1] = k + 1
            i += 1
    return out


def stationary_runs(mask: BoolArray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of ``mask`` (stop exclusive)."""
    return [(int(a), int(b)) for a, b in run_bounds(np.ascontiguousarray(mask, dtype=np.bool_))]


@kernel
def run_tilts(accel_b: NDArray[np.float64], runs: NDArray[np.int64]) -> NDArray[np.float64]:
    """Roll, pitch (m, 2) of the mean specific force of each run (the gravity direction at rest).

    The whole run's mean: a window crossing the run's edge would take the start or end of a
    motion's acceleration for tilt.
    """
    out = np.empty((runs.shape[0], 2))
    for r in range(runs.shape[0]):
        a, b = runs[r, 0], runs[r, 1]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(a, b):
            s0 += accel_b[k, 0]
            s1 += accel_b[k, 1]
            s2 += accel_b[k, 2]
        cnt = float(b - a)
        out[r, 0], out[r, 1] = level_roll_pitch(s0 / cnt, s1 / cnt, s2 / cnt)
    return out
