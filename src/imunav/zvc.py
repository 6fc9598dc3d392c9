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
and position is re-integrated (:func:`detrend_kernel`); the gyro bias follows a linear trend
between the stationary periods where it was measured (:mod:`imunav.bias`). Beyond the paper, a
segment longer than ``max_detrend_s`` keeps the filtered (forward) velocity: a linear ramp is the
error of a constant accelerometer bias, but over a long segment the tilt error's g b_g t^2 / 2
dominates (past 2 b_a / (g b_g) ~ 7 s for the MEMS residuals of
:class:`~imunav.validity.ValiditySettings`), and one wrong rest call at the end of a long flight
would move the whole flight. :func:`detrend` says how many segments were and were not detrended.

The literal Alg. 2 is a scalar numba step over three channels (:func:`alg2_step`, its moving
mean on a ring buffer), called by the pipeline on the body rates and on the world acceleration;
the velocity dead band and the position that follows are :func:`deadband_step`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel, ring_index
from imunav._types import BoolArray, FloatArray
from imunav.errors import SettingsError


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
    max_detrend_s : float
        Longest moving segment that is detrended, s (longer ones keep the filtered velocity;
        ``math.inf``: every segment, as the paper). 20 s: three times the ~7 s past which the
        quadratic tilt term outgrows the linear one, and longer than any move between a
        quadrotor's or a walker's rests.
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
    max_detrend_s: float = 20.0
    min_period_s: float = 0.5
    pose_accel_bias: bool = True

    def __post_init__(self) -> None:
        if self.mode not in ("zupt", "literal"):
            raise SettingsError(f"ZVC mode must be 'zupt' or 'literal', got {self.mode!r}")
        if not self.window_s > 0:
            raise SettingsError(f"window_s must be > 0, got {self.window_s}")
        if not self.max_detrend_s > 0:  # (inf allowed: the paper's unbounded detrending)
            raise SettingsError(f"max_detrend_s must be > 0 (s), got {self.max_detrend_s}")


# ---- Alg. 2 as printed: parameters, state, step ------------------------------------------------

#: Parameter layout: |mu_0| (3), the dead band of line 7 (3), the window n of line 1 (samples).
ZP_MU0, ZP_TH, ZP_W = 0, 3, 6
ALG2_PARAMS_SIZE = 7
#: State layout: samples seen, the previous sample (3), running sums (3), ring of the window (w x 3).
ZS_K, ZS_PREV, ZS_S, ZS_RING = 0, 1, 4, 7


def alg2_params(mu0: FloatArray, threshold: FloatArray, window: int) -> FloatArray:
    """Parameters of :func:`alg2_step`: the static mean ``mu0`` (3,), dead band (3,), window."""
    zp = np.zeros(ALG2_PARAMS_SIZE)
    zp[ZP_MU0 : ZP_MU0 + 3] = np.abs(mu0)
    zp[ZP_TH : ZP_TH + 3] = threshold
    zp[ZP_W] = window
    return zp


def alg2_state(window: int) -> FloatArray:
    """State of :func:`alg2_step` before the first sample."""
    return np.zeros(ZS_RING + 3 * window)


@kernel(inline="always")
def alg2_step(
    zp: NDArray[np.float64], po: int, st: NDArray[np.float64], so: int, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """Paper Alg. 2 on one sample of three channels; returns the compensated sample.

    Line 1: M = mean of the previous n samples (omega_{k-1} ...; a zero stands before the first);
    lines 2-5: M < 0 -> + |mu_0|, M > 0 -> - |mu_0|; lines 7-8: |omega_k| < th -> 0 (the printed
    ``omega_k < th`` read as a magnitude: the signed test would zero every negative sample).
    """
    w = int(zp[po + ZP_W])
    k = int(st[so + ZS_K])
    st[so + ZS_K] = k + 1
    slot = ZS_RING + 3 * ring_index(k, w)
    cnt = float(min(k + 1, w))
    o0 = x0
    o1 = x1
    o2 = x2
    for j in range(3):
        v = st[so + ZS_PREV + j]  # omega_{k-1} (0 before the first sample)
        s = st[so + ZS_S + j] + v
        if k >= w:
            s -= st[so + slot + j]
        st[so + slot + j] = v
        st[so + ZS_S + j] = s
        mean = fdiv(s, cnt)
        x = x0 if j == 0 else (x1 if j == 1 else x2)
        mu0 = zp[po + ZP_MU0 + j]
        th = zp[po + ZP_TH + j]
        y = x
        if mean < 0.0:
            y = x + mu0
        elif mean > 0.0:
            y = x - mu0
        if abs(y) < th:
            y = 0.0
        if j == 0:
            o0 = y
        elif j == 1:
            o1 = y
        else:
            o2 = y
    st[so + ZS_PREV] = x0
    st[so + ZS_PREV + 1] = x1
    st[so + ZS_PREV + 2] = x2
    return o0, o1, o2


@kernel(inline="always")
def deadband(v: float, threshold: float) -> float:
    """Alg. 2 lines 7-8 on one velocity component: zero below the threshold."""
    return 0.0 if abs(v) < threshold else v


# ---- detrending (offline) ------------------------------------------------------------------------


@kernel
def detrend_kernel(
    t_s: NDArray[np.float64],
    still: NDArray[np.bool_],
    vel_w: NDArray[np.float64],
    pos_w: NDArray[np.float64],
    max_s: float,
) -> tuple[int, int, float]:
    """In place: linear detrending of velocity per moving segment, then position (paper §2.3).

    Per moving segment [a, b) that ends at rest and lasts at most ``max_s`` seconds, the residual
    velocity at b - 1 is removed as a ramp that is zero at the last stationary sample before the
    segment; a longer one, and one still moving at the end of the log, is left as it is (nothing
    tells its drift). Velocity is zero at rest; position follows by the trapezoid rule from the
    origin (the accelerometer filter's D matrix). Returns (segments detrended, segments longer
    than ``max_s`` left as they were, the longest of those, s).
    """
    n = t_s.shape[0]
    done = 0
    kept = 0
    longest = 0.0
    k = 0
    while k < n:
        if still[k]:
            vel_w[k, 0] = 0.0
            vel_w[k, 1] = 0.0
            vel_w[k, 2] = 0.0
            k += 1
            continue
        a = k
        b = a
        while b < n and not still[b]:
            b += 1
        if b < n:
            t0 = t_s[a - 1] if a > 0 else t_s[0]
            t1 = t_s[b - 1]
            if t1 - t0 > max_s:
                kept += 1
                longest = max(longest, t1 - t0)
            elif t1 > t0:
                done += 1
                r0 = vel_w[b - 1, 0]
                r1 = vel_w[b - 1, 1]
                r2 = vel_w[b - 1, 2]
                for i in range(a, b):
                    ramp = (t_s[i] - t0) / (t1 - t0)
                    vel_w[i, 0] -= ramp * r0
                    vel_w[i, 1] -= ramp * r1
                    vel_w[i, 2] -= ramp * r2
        k = b
    pos_w[0, 0] = 0.0
    pos_w[0, 1] = 0.0
    pos_w[0, 2] = 0.0
    for i in range(1, n):
        h = 0.5 * (t_s[i] - t_s[i - 1])
        pos_w[i, 0] = pos_w[i - 1, 0] + h * (vel_w[i, 0] + vel_w[i - 1, 0])
        pos_w[i, 1] = pos_w[i - 1, 1] + h * (vel_w[i, 1] + vel_w[i - 1, 1])
        pos_w[i, 2] = pos_w[i - 1, 2] + h * (vel_w[i, 2] + vel_w[i - 1, 2])
    return done, kept, longest


def detrend(
    t_s: FloatArray, still: BoolArray, vel_w: FloatArray, pos_w: FloatArray, settings: ZvcSettings
) -> dict[str, float]:
    """:func:`detrend_kernel` (in place) and what it did, for the trajectory's meta (an unbounded
    ``max_s`` is inf there; the JSON writers make it null)."""
    bound = float(settings.max_detrend_s)
    done, kept, longest = detrend_kernel(t_s, still, vel_w, pos_w, bound)
    return {"segments": done, "kept_filtered": kept, "longest_kept_s": longest, "max_s": bound}
