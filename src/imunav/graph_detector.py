"""The graph-theoretic rest statistic (``detector="mbgtd"``): a change of specific force in the window.

MBGTD, the memory-based graph-theoretic detector of Bebek et al. 2010 ("Personal navigation via
high-resolution gait-corrected inertial measurement units", IEEE TIM 59(11)), as compared with
Skog's detectors by Wagstaff, Peretroukhin and Kelly 2017 (pyshoe): the window's accelerometer
samples are the nodes of a complete graph whose edges weigh the distance between two samples;
the window is at rest when no split of it into an earlier and a later part has parts far apart.
Here (our reading, written from that description; the splits and the normalisation are ours):

    T = max over s in [q, n - q] of  mean over i < s <= j of  | (f_i - f_j) / th |

over the window's ``n`` samples in time order, ``q = max(1, n // 4)`` (each part at least a
quarter of the window: a split next to the window's end weighs a single sample, whose noise would
decide), ``th`` the per-axis accel thresholds of Alg. 1 (``std_factor`` x the static noise std,
with its floor), so ``T`` is in threshold units. The window is at rest when ``T <``
:data:`GRAPH_THRESHOLD`. At rest each distance is ``sqrt(2) sigma chi_3`` per ``th = 3 sigma``, mean
0.75; the maximum over the splits is 0.78 on average, 1.0 at the 99.9th percentile, for windows of
20-60 samples of white noise. A step of the specific force by ``d`` inside the window's middle
half gives ``T = |d| / th`` without noise: rest below 1.5 thresholds. The rest value scales as
3 / ``std_factor``: at ``std_factor`` 2 its 99.9th percentile reaches 1.5 (about 0.1 % of windows
called motion), so this detector wants the default 3 or more.

Euclidean distances, not squared ones: a squared distance would make ``T`` the difference of the
parts' means plus their variances (a mean-change test that one large sample dominates). The cost is
O(n^2) per sample (n = 30 at 100 Hz: 0.5 k distances); the statistic is opt-in.

Blind spots (``tests/test_detectors.py``): the gyro is not used, so a turn in place is rest; a
constant specific force is rest whatever its magnitude (a steady tilted acceleration, as for
``mag``), since only a change inside the window counts.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel, ring_index

__all__ = ["GRAPH_THRESHOLD", "graph_statistic"]

#: Rest when the largest mean inter-part distance is below this many accel thresholds.
GRAPH_THRESHOLD = 1.5


@kernel(inline="always")
def _distance(
    ring: NDArray[np.float64], base: int, stride: int, a: int, b: int, i0: float, i1: float, i2: float
) -> float:
    """|(f_a - f_b) / th| of ring slots ``a`` and ``b`` (``i``: 1 / th per axis)."""
    pa, pb = base + stride * a, base + stride * b
    d0 = (ring[pa] - ring[pb]) * i0
    d1 = (ring[pa + 1] - ring[pb + 1]) * i1
    d2 = (ring[pa + 2] - ring[pb + 2]) * i2
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)


@kernel(inline="always")
def graph_statistic(
    ring: NDArray[np.float64],
    base: int,
    stride: int,
    k: int,
    w: int,
    th0: float,
    th1: float,
    th2: float,
) -> float:
    """``T`` of the window ending at sample ``k`` (module docstring).

    ``ring[base + stride * ring_index(i, w) + axis]`` is sample i's specific force (any fixed
    offset: only differences count), for the ``n = min(k + 1, w)`` samples up to ``k``. The split
    sums are carried from one split to the next: moving sample s from the later part to the earlier
    one takes its distances to the earlier part out and adds those to the rest of the later part.
    """
    n = min(k + 1, w)
    q = max(1, n // 4)
    if n < 2:
        return 0.0
    first = k - n + 1
    i0, i1, i2 = fdiv(1.0, th0), fdiv(1.0, th1), fdiv(1.0, th2)  # (a zero threshold: inf, motion)
    total = 0.0  # sum over i < q <= j
    for i in range(q):
        a = ring_index(first + i, w)
        for j in range(q, n):
            total += _distance(ring, base, stride, a, ring_index(first + j, w), i0, i1, i2)
    best = fdiv(total, float(q * (n - q)))
    for s in range(q, n - q):
        a = ring_index(first + s, w)
        for i in range(s):
            total -= _distance(ring, base, stride, ring_index(first + i, w), a, i0, i1, i2)
        for j in range(s + 1, n):
            total += _distance(ring, base, stride, a, ring_index(first + j, w), i0, i1, i2)
        best = max(best, fdiv(total, float((s + 1) * (n - s - 1))))
    return best
