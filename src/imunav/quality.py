"""Sample quality: values beyond any sensor's range, spikes, clipped and frozen channels (issue 11.5).

Checks over the SI arrays of a log, numpy only, run by every reader (``readers.common.build_imu_log``):

=====================  ==============================================  ===========================
Problem                Test, per channel                               What happens
=====================  ==============================================  ===========================
beyond range           ``|x| >`` 70 rad/s (4000 deg/s) or 2000 m/s^2   refused (not a measurement)
                       (~200 g, high-g MEMS)
spike                  one sample ``> floor`` away from the mean of    repaired (mean of the two
                       its neighbours, ``ratio`` times more than the   neighbours), warned; more
                       neighbours differ from each other               than 0.1 % of samples: refused
clipped (saturated)    ``>= 3`` consecutive samples exactly at the     refused (the motion left the
                       channel's max or min, ``|x| >=`` 250 deg/s or   sensor's range; nothing
                       2 g (the smallest common MEMS ranges)           integrates through it)
frozen                 a non-zero value repeated exactly for           refused (the sensor stopped
                       ``>= 0.5 s`` and 50 samples while another       updating)
                       channel of the same sensor keeps changing
=====================  ==============================================  ===========================

Each message names the sample (``line 12`` / ``message 12`` through ``name_row``), the column and
the time. The limits are :class:`QualitySettings`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from imunav.errors import DataQualityError
from imunav.records import FloatArray

__all__ = ["QualitySettings", "check_quality"]

RowName = Callable[[int], str]


@dataclass(frozen=True)
class QualitySettings:
    """Limits of :func:`check_quality` (SI units)."""

    max_gyro_radps: float = math.radians(4000.0)
    max_accel_mps2: float = 2000.0
    spike_floor_gyro_radps: float = 10.0
    spike_floor_accel_mps2: float = 100.0
    spike_ratio: float = 10.0
    max_spike_share: float = 0.001
    clip_min_run: int = 3
    clip_floor_gyro_radps: float = math.radians(250.0)
    clip_floor_accel_mps2: float = 2.0 * 9.80665
    frozen_min_s: float = 0.5
    frozen_min_samples: int = 50


def _runs(mask: NDArray[np.bool_]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Starts and lengths of the runs of True in ``mask``."""
    edges = np.diff(np.concatenate(([0], mask.view(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    return starts, np.flatnonzero(edges == -1) - starts


def _unit(c: int) -> str:
    return "rad/s" if c < 3 else "m/s^2"


def check_quality(
    source: object,
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    *,
    names: Sequence[str],
    name_row: RowName,
    settings: QualitySettings = QualitySettings(),
    range_hints: Sequence[str] = ("", ""),
) -> tuple[FloatArray, FloatArray, list[str]]:
    """Refuse what cannot be trusted, repair isolated spikes; return the arrays and what was repaired.

    Parameters
    ----------
    source : path-like
        Named in every message.
    t_s : (n,) float64
        Strictly increasing times, s.
    gyro_b_radps, accel_b_mps2 : (n, 3) float64
        Body-frame rate (rad/s) and specific force (m/s^2), finite. Not modified.
    names : 7 str
        Names of t, gyro x/y/z, accel x/y/z for messages.
    name_row : callable
        Row index -> ``"line 12"``.
    settings : QualitySettings
        The limits.
    range_hints : (str, str)
        Added to a beyond-range message for the gyro / the accelerometer (e.g. which units flag).

    Returns
    -------
    gyro_b_radps, accel_b_mps2 : (n, 3) float64
        The inputs, or repaired copies where spikes were replaced.
    notes : list of str
        One message per kind of repair (empty when nothing was changed).

    Raises
    ------
    DataQualityError
        A value beyond any sensor's range, too many spikes, a clipped or a frozen channel.
    """
    s = settings
    table = (gyro_b_radps, accel_b_mps2)
    limits = (s.max_gyro_radps, s.max_accel_mps2)

    def where(k: int, c: int) -> str:
        return f"{source}: {name_row(k)} (t={t_s[k]:.6f} s), column {names[1 + c]!r}"

    for j, arr in enumerate(table):
        if arr.size == 0 or (float(arr.max()) <= limits[j] and float(arr.min()) >= -limits[j]):
            continue  # two reductions, no temporary: the common case
        over = np.abs(arr) > limits[j]
        if over.any():
            k, c = (int(i) for i in np.argwhere(over)[0])
            raise DataQualityError(
                f"{where(k, 3 * j + c)}: {float(arr[k, c]):.6g} {_unit(3 * j)} is beyond any IMU's range "
                f"(|x| <= {limits[j]:.4g} {_unit(3 * j)}): "
                f"a wrong unit ({range_hints[j] or 'check the file'}) "
                "or a corrupt value (fix or cut the file there)"
            )
    notes: list[str] = []
    out = [gyro_b_radps, accel_b_mps2]
    floors = (s.spike_floor_gyro_radps, s.spike_floor_accel_mps2)
    for j, arr in enumerate(table):
        fixed = _repair_spikes(arr, floors[j], s)
        if fixed is None:
            continue
        new, rows, cols = fixed
        if rows.size > max(1, int(s.max_spike_share * t_s.size)):
            raise DataQualityError(
                f"{where(int(rows[0]), 3 * j + int(cols[0]))}: {rows.size} spikes in the "
                f"{'gyro' if j == 0 else 'accelerometer'} (more than {100 * s.max_spike_share:g} % of "
                "the samples): too many to repair, the sensor or its link is faulty"
            )
        shown = ", ".join(
            f"{name_row(int(k))} {names[1 + 3 * j + int(c)]!r} "
            f"{float(arr[k, c]):.4g} -> {float(new[k, c]):.4g}"
            for k, c in zip(rows[:5], cols[:5], strict=True)
        )
        notes.append(
            f"{source}: repaired {rows.size} spike(s) in the {'gyro' if j == 0 else 'accelerometer'} "
            f"(one sample far from both neighbours, replaced by their mean): {shown}"
            + (", ..." if rows.size > 5 else "")
        )
        out[j] = new
    for j, arr in enumerate(out):
        _check_clipped(arr, j, s, where)
        _check_frozen(t_s, arr, j, s, where)
    return out[0], out[1], notes


def _repair_spikes(
    arr: FloatArray, floor: float, s: QualitySettings
) -> tuple[FloatArray, NDArray[np.intp], NDArray[np.intp]] | None:
    if arr.shape[0] < 3:
        return None
    # a spike jumps by more than floor / 2 from one of its neighbours: look only there
    step = np.abs(np.diff(arr, axis=0)) > 0.5 * floor
    if not step.any():
        return None
    near = np.unique(np.clip(np.flatnonzero(step.any(axis=1)), 1, arr.shape[0] - 2))
    cand = np.unique(np.concatenate([near, np.clip(near + 1, 1, arr.shape[0] - 2)]))
    mid = 0.5 * (arr[cand - 1] + arr[cand + 1])
    jump = np.abs(arr[cand] - mid)
    spread = np.abs(arr[cand + 1] - arr[cand - 1])
    spike = (jump > floor) & (jump > s.spike_ratio * spread)
    if not spike.any():
        return None
    rows, cols = np.nonzero(spike)
    new = arr.copy()
    new[cand[rows], cols] = mid[rows, cols]
    return new, cand[rows], cols


def _repair_spikes_dense(
    arr: FloatArray, floor: float, s: QualitySettings
) -> tuple[FloatArray, NDArray[np.intp], NDArray[np.intp]] | None:
    """The same test on every sample (the reference the sparse version is tested against)."""
    if arr.shape[0] < 3:
        return None
    mid = 0.5 * (arr[:-2] + arr[2:])
    jump = np.abs(arr[1:-1] - mid)
    spread = np.abs(arr[2:] - arr[:-2])
    spike = (jump > floor) & (jump > s.spike_ratio * spread)
    if not spike.any():
        return None
    rows, cols = np.nonzero(spike)
    new = arr.copy()
    new[rows + 1, cols] = mid[rows, cols]
    return new, rows + 1, cols


def _check_clipped(arr: FloatArray, j: int, s: QualitySettings, where: Callable[[int, int], str]) -> None:
    floor = s.clip_floor_gyro_radps if j == 0 else s.clip_floor_accel_mps2
    for c in range(3):
        x = arr[:, c]
        hi, lo = float(x.max()), float(x.min())
        if hi == lo:
            continue  # a constant channel is not clipped (a frozen one is checked next)
        for v in (hi, lo):
            if abs(v) < floor:
                continue
            at = x == v
            if np.count_nonzero(at) > x.size // 2:
                continue  # most of the log at one value: a resting level, not a range limit
            starts, lengths = _runs(at)
            long = np.flatnonzero(lengths >= s.clip_min_run)
            if long.size:
                k = int(starts[long[0]])
                raise DataQualityError(
                    f"{where(k, 3 * j + c)}: clipped at {v:.6g} {_unit(3 * j)} for {int(lengths[long[0]])} "
                    f"samples ({int(lengths[long].sum())} in {long.size} run(s) in all): the motion went "
                    "beyond the sensor's range and cannot be integrated; cut the log before that point"
                )


def _check_frozen(
    t_s: FloatArray, arr: FloatArray, j: int, s: QualitySettings, where: Callable[[int, int], str]
) -> None:
    n = t_s.size
    if n < s.frozen_min_samples + 1:
        return
    step = np.diff(arr, axis=0) != 0  # (n-1, 3): changed at this step
    h = s.frozen_min_samples - 2
    for c in range(3):
        still = ~step[:, c]
        if h > 0 and not np.any(still[:-h] & still[h:]):
            continue  # no two unchanged steps h apart: no run of frozen_min_samples - 1 unchanged steps
        starts, lengths = _runs(still)
        long = np.flatnonzero(lengths >= s.frozen_min_samples - 1)
        for r in long.tolist():
            a, m = int(starts[r]), int(lengths[r])
            if t_s[a + m] - t_s[a] < s.frozen_min_s or arr[a, c] == 0.0:
                continue
            others = np.delete(step[a : a + m], c, axis=1)
            if np.mean(others.any(axis=1)) < 0.9:
                continue  # the whole sensor is still (a clean simulation at rest), not one channel frozen
            raise DataQualityError(
                f"{where(a, 3 * j + c)}: frozen at {float(arr[a, c]):.6g} {_unit(3 * j)} for "
                f"{m + 1} samples ({t_s[a + m] - t_s[a]:.3f} s) while the other axes kept changing: "
                "the sensor stopped updating; cut the log before that point"
            )
