"""Stationary detection (paper Alg. 1) -> boolean mask.

The paper compares the standard deviation of the sensor data in an n-sample window (n = 30 at
100 Hz) with a threshold. Alg. 1 as printed is garbled (its line 1 ``omega_k = omega_{k-1}``
overwrites the sample before it is used); we implement what its text says: stationary where the
windowed standard deviation is below the threshold. Thresholds default to a multiple of the
static period's own noise (per axis), so they work for any sensor, and can be given explicitly.

Beyond the paper (default ``detector="std+mean"``): the standard deviation alone misses a
constant-rate rotation or a constant-acceleration segment, so the window mean of the
bias-corrected gyro and the window mean of |specific force| - g are tested too. ``"std"`` keeps
the paper's test alone.

Windows are in seconds (converted with the median sample step) so detection works at any rate.
``centered=False`` gives the causal (trailing-window) detector that streaming uses; the offline
detector is the same mask shifted back by half a window.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.errors import SettingsError
from imunav.records import BoolArray, Calibration, FloatArray


@dataclass(frozen=True)
class StationarySettings:
    """Settings of the stationary detector (paper Alg. 1).

    Attributes
    ----------
    window_s : float
        Window length, s (paper: n = 30 samples at 100 Hz = 0.3 s).
    detector : {"std+mean", "std"}
        ``"std"`` is the paper's test alone; ``"std+mean"`` also tests the window means.
    std_factor : float
        Threshold on each axis' windowed std = ``std_factor`` x that axis' static noise std.
    mean_factor : float
        Threshold on each gyro axis' window mean (bias removed) = ``mean_factor`` x its noise std.
    gyro_floor_radps, accel_floor_mps2 : float
        Lower bounds of the derived thresholds (so a very clean sensor or slow bias drift does not
        make every window "moving").
    gyro_threshold_radps, accel_threshold_mps2 : float or None
        Explicit thresholds (override the derived ones); the same value applies to std and mean tests.
    min_stationary_s : float
        Stationary runs shorter than this are treated as motion (a quadrotor passing through zero
        acceleration is not at rest).
    """

    window_s: float = 0.3
    detector: Literal["std+mean", "std"] = "std+mean"
    std_factor: float = 3.0
    mean_factor: float = 3.0
    gyro_floor_radps: float = 0.005
    accel_floor_mps2: float = 0.03
    gyro_threshold_radps: float | None = None
    accel_threshold_mps2: float | None = None
    min_stationary_s: float = 0.2

    def __post_init__(self) -> None:
        if not self.window_s > 0:
            raise SettingsError(f"window_s must be > 0, got {self.window_s}")
        if self.detector not in ("std+mean", "std"):
            raise SettingsError(f"detector must be 'std+mean' or 'std', got {self.detector!r}")
        for name in ("std_factor", "mean_factor"):
            if not getattr(self, name) > 0:
                raise SettingsError(f"{name} must be > 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class Thresholds:
    """Per-axis thresholds the detector uses (gyro rad/s, accel m/s^2)."""

    gyro_std_radps: FloatArray
    accel_std_mps2: FloatArray
    gyro_mean_radps: FloatArray
    accel_norm_mps2: float


@kernel
def _count_steps(t_s: NDArray[np.float64], lo: float, hi: float) -> tuple[int, int]:
    """Number of steps t[k+1] - t[k] below ``lo`` and at most ``hi``."""
    below = 0
    upto = 0
    for k in range(t_s.shape[0] - 1):
        d = t_s[k + 1] - t_s[k]
        below += d < lo
        upto += d <= hi
    return below, upto


def steps_from_median(t_s: FloatArray, steps: Callable[[float], int]) -> int:
    """``steps(median(diff(t_s)))`` for a ``steps`` that is monotone in the step, without a full sort.

    Speed only (same integer): the median of a subsample gives a narrow bracket; one counting pass
    proves the median inside it, and when ``steps`` agrees at both ends that is the answer.
    Otherwise (or for short logs) the exact median is computed.
    """
    m = t_s.size - 1
    if m >= 4096:
        idx = np.linspace(0, m - 1, 2049).astype(np.int64)
        est = float(np.median(t_s[idx + 1] - t_s[idx]))
        for rel in (1e-6, 1e-3, 3e-2):
            lo, hi = est * (1.0 - rel), est * (1.0 + rel)
            below, upto = _count_steps(t_s, lo, hi)
            if below <= (m - 1) // 2 and m // 2 < upto:  # both middle order statistics in [lo, hi]
                if steps(lo) == steps(hi):
                    return steps(lo)
                break
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 1.0
    return steps(dt)


def window_samples(t_s: FloatArray, window_s: float) -> int:
    """Window length in samples for a window of ``window_s`` seconds (at least 2)."""
    if t_s.size < 2:
        return max(2, round(window_s))
    return max(2, steps_from_median(t_s, lambda dt: round(window_s / dt)))


def thresholds(calib: Calibration, settings: StationarySettings) -> Thresholds:
    """Thresholds derived from the static period's noise, or the explicit ones of ``settings``."""
    g_std = np.sqrt(calib.gyro_var_b)
    a_std = np.sqrt(calib.accel_var_b)
    if settings.gyro_threshold_radps is not None:
        g_std_th = np.full(3, settings.gyro_threshold_radps)
        g_mean_th = g_std_th
    else:
        g_std_th = np.maximum(settings.std_factor * g_std, settings.gyro_floor_radps)
        g_mean_th = np.maximum(settings.mean_factor * g_std, settings.gyro_floor_radps)
    if settings.accel_threshold_mps2 is not None:
        a_std_th = np.full(3, settings.accel_threshold_mps2)
        a_norm_th = settings.accel_threshold_mps2
    else:
        a_std_th = np.maximum(settings.std_factor * a_std, settings.accel_floor_mps2)
        a_norm_th = float(max(settings.mean_factor * float(np.max(a_std)), settings.accel_floor_mps2))
    return Thresholds(g_std_th, a_std_th, g_mean_th, a_norm_th)


@kernel
def rolling_mean_var(x: NDArray[np.float64], window: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Trailing-window mean and (population) variance of each column of ``x`` (n, m).

    Sample k uses samples max(0, k - window + 1) .. k. Running sums are recomputed from scratch
    every ``window`` samples' worth of a block to keep round-off bounded on long logs.
    """
    n, m = x.shape
    mean = np.empty((n, m))
    var = np.empty((n, m))
    for j in range(m):
        s = 0.0
        s2 = 0.0
        for k in range(n):
            v = x[k, j]
            s += v
            s2 += v * v
            if k >= window:
                old = x[k - window, j]
                s -= old
                s2 -= old * old
            if k % 4096 == 4095:  # re-sum to bound accumulated round-off
                lo = max(0, k - window + 1)
                s = 0.0
                s2 = 0.0
                for i in range(lo, k + 1):
                    s += x[i, j]
                    s2 += x[i, j] * x[i, j]
            cnt = min(k + 1, window)
            mu = s / cnt
            mean[k, j] = mu
            var[k, j] = max(s2 / cnt - mu * mu, 0.0)
    return mean, var


def _remove_short_runs(mask: BoolArray, min_len: int) -> BoolArray:
    """Offline: set True runs shorter than ``min_len`` samples to False."""
    out = mask.copy()
    for start, stop in stationary_runs(mask):
        if stop - start < min_len:
            out[start:stop] = False
    return out


def _delay_onset(mask: BoolArray, min_len: int) -> BoolArray:
    """Causal: a sample is at rest only once the last ``min_len`` samples all were."""
    out = mask.copy()
    for start, stop in stationary_runs(mask):
        out[start : min(stop, start + min_len - 1)] = False
    return out


def detect_stationary(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    calib: Calibration,
    settings: StationarySettings = StationarySettings(),
    *,
    centered: bool = True,
) -> BoolArray:
    """Stationary mask of a log (paper Alg. 1, lines 3-8: ``sigma_s(k) < sigma_th``).

    Parameters
    ----------
    t_s : (n,) s
    gyro_b_radps : (n, 3) raw body rates, rad/s
    accel_b_mps2 : (n, 3) raw specific force, m/s^2
    calib : the static calibration (noise levels, bias, gravity)
    settings : detector settings
    centered : bool
        True (offline): window centred on each sample. False (causal): trailing window.

    Returns
    -------
    (n,) bool, True where at rest.
    """
    w = window_samples(t_s, settings.window_s)
    th = thresholds(calib, settings)
    centred_signals = np.empty((t_s.size, 7))
    centred_signals[:, 0:3] = gyro_b_radps - calib.gyro_bias_b_radps
    centred_signals[:, 3:6] = accel_b_mps2 - calib.accel_mean_b_mps2
    centred_signals[:, 6] = np.linalg.norm(accel_b_mps2, axis=1) - calib.gravity_mps2
    mean, var = rolling_mean_var(centred_signals, w)
    std = np.sqrt(var)
    still = np.all(std[:, 0:3] < th.gyro_std_radps, axis=1) & np.all(std[:, 3:6] < th.accel_std_mps2, axis=1)
    if settings.detector == "std+mean":
        still &= np.all(np.abs(mean[:, 0:3]) < th.gyro_mean_radps, axis=1)
        still &= np.abs(mean[:, 6]) < th.accel_norm_mps2
    still[: w - 1] = (
        still[w - 1] if t_s.size >= w else False
    )  # first windows are short: use the first full one
    if centered:
        shift = w // 2
        still = np.concatenate((still[shift:], np.repeat(still[-1:], shift)))
    min_len = max(1, round(settings.min_stationary_s / float(np.median(np.diff(t_s)))))
    return _remove_short_runs(still, min_len) if centered else _delay_onset(still, min_len)


def stationary_runs(mask: BoolArray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the True runs of ``mask`` (stop exclusive)."""
    padded = np.concatenate(([False], mask, [False]))
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def run_means(x: FloatArray, stationary: BoolArray, *, causal: bool) -> FloatArray:
    """Mean of ``x`` (n, m) over each stationary run: the whole run (offline) or the run so far (causal).

    Zero outside the runs. Used for the gravity direction measured while at rest: a window that
    crosses the run's edge would take the start or end of a motion's acceleration for tilt.
    """
    out = np.zeros_like(x)
    for a, b in stationary_runs(stationary):
        if causal:
            out[a:b] = np.cumsum(x[a:b], axis=0) / np.arange(1, b - a + 1)[:, None]
        else:
            out[a:b] = x[a:b].mean(axis=0)
    return out
