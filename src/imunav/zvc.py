"""Zero-velocity compensation (paper Alg. 2) and linear detrending (paper §2.3, last sentence).

Alg. 2 as printed: a moving mean M of the last n samples (n = 30); where M < 0 add |mu_0|, where
M > 0 subtract |mu_0|; then samples below the threshold become zero. Line 7 reads
``omega_k < th``; we read it as ``|omega_k| < th`` (the signed test would zero every negative
sample). Applied after calibration has already removed mu_0, lines 2-5 remove it a second time;
that literal version is kept as ``mode="literal"`` and measurably hurts (docs/paper.md). The
default ``mode="zupt"`` applies ZVC where Alg. 1 says the body is at rest: the filters measure
zero velocity and a held position/attitude there, and the output velocity is exactly zero.

Detrending (offline only): at the end of every moving segment that is followed by a stationary
one the velocity must be zero, so the residual is removed as a linear drift over the segment
and position is re-integrated; the gyro bias follows a linear trend between the stationary
periods where it was measured (temperature drift).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from imunav.errors import SettingsError
from imunav.records import BoolArray, FloatArray
from imunav.stationary import rolling_mean_var, stationary_runs


@dataclass(frozen=True)
class ZvcSettings:
    """Zero-velocity compensation settings (paper Alg. 2) and detrending.

    Attributes
    ----------
    mode : {"zupt", "literal"}
        ``"zupt"``: ZVC where the body is at rest (default). ``"literal"``: Alg. 2 as printed on
        the filters' inputs (moving mean sign, +-|mu_0|, dead band) and the dead band on velocity.
    window_s : float
        Moving-mean window of Alg. 2 line 1, s (paper: n = 30 samples at 100 Hz).
    threshold_factor : float
        Alg. 2 line 7 threshold = factor x the static noise std (literal mode).
    velocity_threshold_mps : float
        Dead band on velocity in literal mode.
    detrend : bool
        Offline linear detrending of velocity per moving segment, and the gyro bias trend.
    min_period_s : float
        Shortest stationary period that anchors the gyro bias trend or a pose.
    pose_accel_bias : bool
        Offline, beyond the paper: estimate the accelerometer bias from stationary periods in
        different attitudes (:func:`imunav.calibrate.estimate_accel_bias_from_poses`).
    """

    mode: Literal["zupt", "literal"] = "zupt"
    window_s: float = 0.3
    threshold_factor: float = 3.0
    velocity_threshold_mps: float = 0.01
    detrend: bool = True
    min_period_s: float = 0.5
    pose_accel_bias: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("zupt", "literal"):
            raise SettingsError(f"ZVC mode must be 'zupt' or 'literal', got {self.mode!r}")
        if not self.window_s > 0:
            raise SettingsError(f"window_s must be > 0, got {self.window_s}")


def alg2_literal(x: FloatArray, mu0: FloatArray, threshold: FloatArray, window: int) -> FloatArray:
    """Paper Alg. 2 as printed, column by column.

    Parameters
    ----------
    x : (n, m) signal (e.g. calibrated gyro rates)
    mu0 : (m,) mean of the static data
    threshold : (m,) dead band of line 7
    window : n of line 1, samples
    """
    padded = np.vstack((np.zeros((1, x.shape[1])), x[:-1]))
    mean, _var = rolling_mean_var(np.ascontiguousarray(padded), window)  # line 1: mean of omega_{k-1}...
    out = x.copy()
    out -= np.sign(mean) * np.abs(mu0)  # lines 2-5: M < 0 -> + |mu0|; M > 0 -> - |mu0|
    out[np.abs(out) < threshold] = 0.0  # lines 7-8, read as |omega_k| < th
    return out


def detrend_velocity(t_s: FloatArray, vel_w: FloatArray, stationary: BoolArray) -> FloatArray:
    """Remove, per moving segment that ends at rest, the residual velocity as a linear drift.

    The ramp is zero at the last stationary sample before the segment and equals the residual at
    the segment's last sample; velocity is then zero wherever stationary. A segment still moving
    at the end of the log is left as it is (nothing tells its drift).
    """
    out = np.array(vel_w, dtype=np.float64, copy=True)
    n = t_s.size
    moving = stationary_runs(~stationary)
    for a, b in moving:
        if b >= n:
            continue
        t0 = t_s[a - 1] if a > 0 else t_s[0]
        t1 = t_s[b - 1]
        if t1 <= t0:
            continue
        ramp = (t_s[a:b] - t0) / (t1 - t0)
        out[a:b] -= ramp[:, None] * out[b - 1]
    out[stationary] = 0.0
    return out


def integrate_velocity(t_s: FloatArray, vel_w: FloatArray) -> FloatArray:
    """Position (n, 3) from velocity by the trapezoid rule, starting at the origin.

    The same discretisation as the accelerometer filter's D matrix (p += v T + a T^2 / 2).
    """
    dt = np.diff(t_s)[:, None]
    pos = np.zeros_like(vel_w)
    np.cumsum(0.5 * dt * (vel_w[1:] + vel_w[:-1]), axis=0, out=pos[1:])
    return pos


def bias_knots(
    t_s: FloatArray, gyro_b_radps: FloatArray, stationary: BoolArray, min_samples: int, margin: int = 0
) -> tuple[FloatArray, FloatArray]:
    """Knots of the gyro bias trend: each stationary run's mean gyro at the run's two ends.

    Each run is used without ``margin`` samples at either end (a centred detector window may
    still hold a motion's end or start there); runs then shorter than ``min_samples`` are
    ignored. Returns times (2k,) and biases (2k, 3).
    """
    runs = [
        (a + margin, b - margin) for a, b in stationary_runs(stationary) if b - a - 2 * margin >= min_samples
    ]
    knot_t = np.empty(2 * len(runs))
    knot_b = np.empty((2 * len(runs), 3))
    for i, (a, b) in enumerate(runs):
        knot_t[2 * i] = t_s[a]
        knot_t[2 * i + 1] = t_s[b - 1]
        knot_b[2 * i] = knot_b[2 * i + 1] = gyro_b_radps[a:b].mean(axis=0)
    return knot_t, knot_b


def gyro_bias_trend(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    stationary: BoolArray,
    mu0: FloatArray,
    min_samples: int,
    margin: int = 0,
) -> FloatArray:
    """Gyro bias (n, 3) that is each stationary period's mean there and linear in between.

    Periods shorter than ``min_samples`` (after ``margin`` samples off each end, see
    :func:`bias_knots`) are ignored; before the first and after the last period the bias is
    held. Without any usable period this is ``mu0`` everywhere.
    """
    knot_t, knot_b = bias_knots(t_s, gyro_b_radps, stationary, min_samples, margin)
    return trend_from_knots(t_s, knot_t, knot_b, mu0)


def trend_from_knots(t_s: FloatArray, knot_t: FloatArray, knot_b: FloatArray, mu0: FloatArray) -> FloatArray:
    """The bias (n, 3) at ``t_s`` from :func:`bias_knots` (linear, held outside); ``mu0`` without knots."""
    if knot_t.size == 0:
        return np.broadcast_to(mu0, (t_s.size, 3)).copy()
    return np.stack([np.interp(t_s, knot_t, knot_b[:, i]) for i in range(3)], axis=1)


def literal_velocity_deadband(vel_w: FloatArray, threshold_mps: float) -> FloatArray:
    """Alg. 2 lines 7-8 on velocity: components below the threshold become zero."""
    out = np.array(vel_w, dtype=np.float64, copy=True)
    out[np.abs(out) < threshold_mps] = 0.0
    return out
