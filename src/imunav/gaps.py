"""Gaps in the sample times: where an IMU log must not be integrated across (issue 11.6).

IMU-only navigation integrates rate and specific force twice; across a missing stretch nothing
is known of the motion, so an integration across it invents a trajectory (a 10 s gap mid-motion
gave "gravity 0.67 m/s^2" and a pitch of -366 deg). A step longer than ``max_gap_periods``
median sample periods is a gap; the log is split there and each segment is navigated on its own,
or not at all. Pure numpy over ``t_s`` and :class:`~imunav.records.ImuLog`, no pipeline import.
"""

from __future__ import annotations

import warnings
from itertools import pairwise
from typing import Final

import numpy as np

from imunav.errors import ImuNavWarning, SettingsError
from imunav.records import FloatArray, ImuLog

__all__ = ["MAX_GAP_PERIODS", "Gap", "end_at_gap", "find_gaps", "segment_bounds", "split_at_gaps"]

#: A step longer than this many median sample periods is a gap: jitter of a USB/serial logger
#: stays under ~2 periods, a dropped sample or two under 3; five is "a few periods" missing.
MAX_GAP_PERIODS: Final = 5.0

Gap = tuple[int, float]


def find_gaps(t_s: FloatArray, max_gap_periods: float = MAX_GAP_PERIODS) -> list[Gap]:
    """Gaps in ``t_s``: ``(index, dt_s)`` per step longer than ``max_gap_periods`` median steps.

    Parameters
    ----------
    t_s : (n,) float64
        Strictly increasing sample times, s.
    max_gap_periods : float
        Longest step, in median sample periods, that is not a gap (> 1).

    Returns
    -------
    list of (int, float)
        ``index`` is the first sample after the gap (``t_s[index] - t_s[index - 1] == dt_s``),
        so ``index`` is where the next segment starts; in time order.
    """
    if not max_gap_periods > 1.0:
        raise SettingsError(f"max_gap_periods must be > 1 (median periods), got {max_gap_periods!r}")
    t = np.asarray(t_s, dtype=np.float64)
    if t.ndim != 1:
        raise SettingsError(f"t_s must be 1-d, got shape {t.shape}")
    if t.size < 3:
        return []
    steps = np.diff(t)
    if float(steps.max()) <= max_gap_periods * float(steps.min()):
        return []  # no step can exceed the limit (the median is >= the shortest step): no median needed
    limit = max_gap_periods * float(np.median(steps))
    idx = np.flatnonzero(steps > limit)
    return [(int(k) + 1, float(steps[k])) for k in idx]


def segment_bounds(n: int, gaps: list[Gap]) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` of the segments between ``gaps`` in a log of ``n`` samples."""
    cuts = [0, *(k for k, _ in gaps), n]
    return [(a, b) for a, b in pairwise(cuts) if b > a]


def split_at_gaps(log: ImuLog, max_gap_periods: float = MAX_GAP_PERIODS) -> list[ImuLog]:
    """The log cut at every gap: one :class:`ImuLog` per segment (a segment of one sample is dropped).

    Each segment's meta gets ``segment`` (1-based number), ``segments`` (their count) and
    ``segment_span_s`` ``(t_first, t_last)``; a log without gaps comes back as ``[log]``.
    """
    gaps = find_gaps(log.t_s, max_gap_periods)
    if not gaps:
        return [log]
    bounds = [(a, b) for a, b in segment_bounds(len(log), gaps) if b - a >= 2]
    return [
        log.slice(a, b).with_meta(
            segment=i + 1, segments=len(bounds), segment_span_s=(float(log.t_s[a]), float(log.t_s[b - 1]))
        )
        for i, (a, b) in enumerate(bounds)
    ]


def end_at_gap(log: ImuLog, cal_hi: int, max_gap_periods: float) -> ImuLog:
    """The log up to its first gap after the static period (:func:`imunav.gaps.find_gaps`), announced.

    A gap inside the static period is harmless (the body was checked at rest on both sides of it);
    after it, nothing is known of the motion across a gap, so the trajectory ends there.
    """
    gaps = [(k, dt) for k, dt in find_gaps(log.t_s, max_gap_periods) if k >= cal_hi]
    if not gaps:
        return log
    k, dt = gaps[0]
    t_gap = float(log.t_s[k - 1])
    message = (
        f"{log.meta.get('source', 'the log')}: gap of {dt:.4g} s after t={t_gap:.6f} s "
        f"({len(gaps)} gap(s) longer than {max_gap_periods:g} sample periods): the trajectory ends there, "
        "IMU-only navigation does not integrate across a gap (imunav.gaps.split_at_gaps gives the segments)"
    )
    warnings.warn(message, ImuNavWarning, stacklevel=3)
    return log.slice(0, k).with_meta(
        warnings=[*log.meta.get("warnings", []), message], ended_at_gap_s=t_gap, gaps_after=len(gaps)
    )
