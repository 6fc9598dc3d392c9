"""Rest masks and stationary runs: from the detector's trailing-window decisions to the mask
(offline: centred, short runs removed; causal: the onset rule), and the (start, stop) bounds of a
mask's runs with the gravity direction of each.

The runs serve the offline pipeline (tilt measured against each run's mean specific force), the
bias trend (one knot per run), the preset choice (stance lengths) and the plots (shading).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import BoolArray, FloatArray
from imunav.frames import level_roll_pitch

__all__ = [
    "centre_mask_kernel",
    "longest_run_s",
    "onset_chunk_kernel",
    "onset_mask_kernel",
    "onset_step",
    "run_bounds",
    "run_tilts",
    "stationary_runs",
]


@kernel(inline="always")
def onset_step(run: float, in_static: bool, raw: bool, min_len: float) -> tuple[float, bool]:
    """Causal onset rule: (samples at rest in a row, at rest) after one sample.

    A sample is at rest when the last ``min_len`` samples all were (static-period samples count,
    and are at rest themselves).
    """
    run = run + 1.0 if (in_static or raw) else 0.0
    return run, in_static or (raw and run >= min_len)


@kernel
def centre_mask_kernel(
    raw: NDArray[np.bool_], w: int, min_len: int, cal_hi: int, out: NDArray[np.bool_]
) -> None:
    """Offline mask from the trailing one: moved back by w // 2, short runs removed, [0, cal_hi) at rest.

    The first short windows take the first full window's value; the end repeats the last value;
    at-rest runs shorter than ``min_len`` samples become motion.
    """
    n = raw.shape[0]
    shift = w // 2
    first = raw[w - 1] if n >= w else False
    for k in range(n):
        j = min(k + shift, n - 1)
        out[k] = first if j < w - 1 else raw[j]
    k = 0
    while k < n:
        if out[k]:
            a = k
            while k < n and out[k]:
                k += 1
            if k - a < min_len:
                out[a:k] = False
        else:
            k += 1
    out[: min(cal_hi, n)] = True


@kernel
def onset_chunk_kernel(
    raw: NDArray[np.bool_],
    min_len: int,
    k0: int,
    cal_hi: int,
    run_state: NDArray[np.float64],
    out: NDArray[np.bool_],
) -> None:
    """Causal mask of a chunk whose first sample has global index ``k0`` (:func:`onset_step` per
    sample; the run length is carried in ``run_state[0]``, so chunks give the whole log's mask)."""
    run = run_state[0]
    for k in range(raw.shape[0]):
        run, out[k] = onset_step(run, k0 + k < cal_hi, raw[k], float(min_len))
    run_state[0] = run


@kernel
def onset_mask_kernel(raw: NDArray[np.bool_], min_len: int, cal_hi: int, out: NDArray[np.bool_]) -> None:
    """Causal mask of a whole log from the trailing one."""
    onset_chunk_kernel(raw, min_len, 0, cal_hi, np.zeros(1), out)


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


def longest_run_s(t_s: FloatArray, mask: BoolArray) -> tuple[float, float]:
    """(span, start time) of the longest True run of ``mask`` over times ``t_s``, s; (0, nan) if none.

    The span is from the run's first sample to its last (a one-sample run spans 0 s)."""
    bounds = run_bounds(np.ascontiguousarray(mask, dtype=np.bool_))
    if bounds.shape[0] == 0:
        return 0.0, math.nan
    spans = t_s[bounds[:, 1] - 1] - t_s[bounds[:, 0]]
    i = int(np.argmax(spans))
    return float(spans[i]), float(t_s[bounds[i, 0]])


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
