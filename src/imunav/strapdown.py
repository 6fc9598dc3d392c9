"""Strapdown: body-to-world rotation with gravity removed (paper eq. 1-3), plain integration (``raw``)
and the paper's low-pass baseline (``lpf``), as scalar numba steps.

- :func:`midpoint_force` and :func:`world_accel_euler`: an IMU sample is the average over its
  interval (t_{k-1}, t_k], so its specific force is rotated with the attitude half a step back
  from the interval's end: rot_wb(k-1) exp(omega_k dt_k / 2) f_k, then gravity is removed
  (a_w = rot_wb f_b - [0, 0, g], paper eq. 1, 3). The paper's filters and ``raw`` share them.
- :func:`strapdown_step` (``raw``): the calibrated rate integrated as exact rotation increments
  on a quaternion, velocity v_k = v_{k-1} + a_k dt_k, position by the trapezoid rule.
- :func:`lowpass_step` (``lpf``, paper §3.3's baseline): a causal Butterworth filter of gyro and
  accelerometer as second-order sections (direct form II transposed, as ``scipy.signal.sosfilt``),
  started in steady state on the first sample. The paper gives no filter parameters; the
  defaults are typical for a quadrotor's motion band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import FloatArray
from imunav.errors import SettingsError
from imunav.frames import (
    euler_to_quat,
    quat_mul_rotvec,
    quat_rotate,
    quat_to_euler,
    rotate_euler,
    rotate_rotvec,
)


@dataclass(frozen=True)
class LpfSettings:
    """Low-pass baseline: Butterworth, causal, started in steady state.

    Attributes
    ----------
    cutoff_hz : float
        Cut-off frequency, Hz (limited to 0.45 x the sample rate).
    order : int
        Filter order (1..8).
    """

    cutoff_hz: float = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        if not self.cutoff_hz > 0:
            raise SettingsError(f"cutoff_hz must be > 0, got {self.cutoff_hz}")
        if not 1 <= self.order <= 8:
            raise SettingsError(f"order must be 1..8, got {self.order}")


# ---- rotation to the world frame (paper eq. 1-3) --------------------------------------------------


@kernel(inline="always")
def midpoint_force(
    h: float, w0: float, w1: float, w2: float, f0: float, f1: float, f2: float
) -> tuple[float, float, float]:
    """The specific force rotated by half the sample's rotation: exp(h omega) f, h = dt / 2."""
    return rotate_rotvec(h * w0, h * w1, h * w2, f0, f1, f2)


@kernel(inline="always")
def world_accel_euler(
    sr: float,
    cr: float,
    sp: float,
    cp: float,
    sy: float,
    cy: float,
    f0: float,
    f1: float,
    f2: float,
    gravity_mps2: float,
) -> tuple[float, float, float]:
    """a_w = rot_wb(roll, pitch, yaw) f - [0, 0, g] from the angles' sines and cosines (eq. 1, 3)."""
    u0, u1, u2 = rotate_euler(sr, cr, sp, cp, sy, cy, f0, f1, f2)
    return u0, u1, u2 - gravity_mps2


# ---- raw strapdown integration ---------------------------------------------------------------------

#: State layout of :func:`strapdown_step`: t_prev, started, quaternion (w, x, y, z), velocity, position.
SD_T, SD_STARTED, SD_Q, SD_VEL, SD_POS = 0, 1, 2, 6, 9
STRAPDOWN_STATE_SIZE = 12


def strapdown_state(euler0_rad: FloatArray) -> FloatArray:
    """Integrator state before the first sample: attitude ``euler0_rad``, at rest at the origin."""
    sd = np.zeros(STRAPDOWN_STATE_SIZE)
    sd[SD_Q : SD_Q + 4] = euler_to_quat(float(euler0_rad[0]), float(euler0_rad[1]), float(euler0_rad[2]))
    return sd


@kernel(inline="always")
def strapdown_step(
    sd: NDArray[np.float64],
    o: int,
    t: float,
    w0: float,
    w1: float,
    w2: float,
    f0: float,
    f1: float,
    f2: float,
    gravity_mps2: float,
) -> tuple[float, float, float]:
    """One sample of plain strapdown integration, in place on ``sd``; returns a_w (gravity removed).

    ``(w0, w1, w2)``: calibrated body rate, rad/s; ``(f0, f1, f2)``: specific force, m/s^2. The
    first sample only initialises (its own attitude, zero velocity).
    """
    qw = sd[o + SD_Q]
    qx = sd[o + SD_Q + 1]
    qy = sd[o + SD_Q + 2]
    qz = sd[o + SD_Q + 3]
    v0 = sd[o + SD_VEL]
    v1 = sd[o + SD_VEL + 1]
    v2 = sd[o + SD_VEL + 2]
    p0 = sd[o + SD_POS]
    p1 = sd[o + SD_POS + 1]
    p2 = sd[o + SD_POS + 2]
    started = sd[o + SD_STARTED] > 0.0
    t_prev = sd[o + SD_T]
    dt = t - t_prev if started else 0.0
    if started:
        f0, f1, f2 = midpoint_force(0.5 * dt, w0, w1, w2, f0, f1, f2)
    u0, u1, u2 = quat_rotate(qw, qx, qy, qz, f0, f1, f2)
    u2 -= gravity_mps2
    if started:
        qw, qx, qy, qz = quat_mul_rotvec(qw, qx, qy, qz, w0 * dt, w1 * dt, w2 * dt)
        n0 = v0 + u0 * dt
        n1 = v1 + u1 * dt
        n2 = v2 + u2 * dt
        h = 0.5 * dt
        p0 += h * (v0 + n0)
        p1 += h * (v1 + n1)
        p2 += h * (v2 + n2)
        v0, v1, v2 = n0, n1, n2
    sd[o + SD_T] = t
    sd[o + SD_STARTED] = 1.0
    sd[o + SD_Q], sd[o + SD_Q + 1], sd[o + SD_Q + 2], sd[o + SD_Q + 3] = qw, qx, qy, qz
    sd[o + SD_VEL], sd[o + SD_VEL + 1], sd[o + SD_VEL + 2] = v0, v1, v2
    sd[o + SD_POS], sd[o + SD_POS + 1], sd[o + SD_POS + 2] = p0, p1, p2
    return u0, u1, u2


@kernel(inline="always")
def strapdown_euler(sd: NDArray[np.float64], o: int) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of the integrator's attitude."""
    return quat_to_euler(sd[o + SD_Q], sd[o + SD_Q + 1], sd[o + SD_Q + 2], sd[o + SD_Q + 3])


# ---- low-pass baseline ----------------------------------------------------------------------------

#: Parameter layout of :func:`lowpass_step`: number of sections m, then the sections (m x 6:
#: b0 b1 b2 a0 a1 a2), then each section's steady-state initial condition for a unit input (m x 2).
LP_M, LP_SOS = 0, 1
#: State layout: started, then per channel (6: gyro x y z, accel x y z) and section, (z0, z1).
LS_STARTED, LS_Z = 0, 1
LPF_CHANNELS = 6


def lowpass_params(rate_hz: float, settings: LpfSettings) -> FloatArray:
    """Butterworth sections for a log sampled at ``rate_hz`` (cut-off at most 0.45 x the rate)."""
    from scipy import signal  # heavy: only when the low-pass baseline runs

    cutoff = min(settings.cutoff_hz, 0.45 * rate_hz)
    sos = np.asarray(signal.butter(settings.order, cutoff, fs=rate_hz, output="sos"), dtype=np.float64)
    zi = np.asarray(signal.sosfilt_zi(sos), dtype=np.float64)
    m = sos.shape[0]
    return np.concatenate(([float(m)], sos.ravel(), zi.ravel()))


def lowpass_state(params: FloatArray) -> FloatArray:
    """State of :func:`lowpass_step` before the first sample."""
    return np.zeros(LS_Z + LPF_CHANNELS * 2 * int(params[LP_M]))


@kernel(inline="always")
def _section_cascade(
    lp: NDArray[np.float64], po: int, ls: NDArray[np.float64], so: int, c: int, x: float, first: bool
) -> float:
    """Channel ``c`` through every section (direct form II transposed), in place on ``ls``."""
    m = int(lp[po + LP_M])
    zi0 = LP_SOS + 6 * m
    x_in = x
    for i in range(m):
        b = LP_SOS + 6 * i
        z = LS_Z + 2 * (c * m + i)
        zi_a = lp[po + zi0 + 2 * i]
        zi_b = lp[po + zi0 + 2 * i + 1]
        if first:  # steady state for a constant input equal to the first sample
            ls[so + z] = zi_a * x_in
            ls[so + z + 1] = zi_b * x_in
        y = lp[po + b] * x + ls[so + z]
        ls[so + z] = lp[po + b + 1] * x - lp[po + b + 4] * y + ls[so + z + 1]
        ls[so + z + 1] = lp[po + b + 2] * x - lp[po + b + 5] * y
        x = y
    return x


@kernel(inline="always")
def lowpass_step(
    lp: NDArray[np.float64],
    po: int,
    ls: NDArray[np.float64],
    so: int,
    g0: float,
    g1: float,
    g2: float,
    f0: float,
    f1: float,
    f2: float,
) -> tuple[float, float, float, float, float, float]:
    """One sample of the low-pass filter of gyro (g) and accelerometer (f); returns the filtered sample.

    Every section's steady-state start is scaled by the channel's first sample (the unit-input
    conditions of ``scipy.signal.sosfilt_zi`` already account for the cascade's gains).
    """
    first = ls[so + LS_STARTED] == 0.0
    ls[so + LS_STARTED] = 1.0
    return (
        _section_cascade(lp, po, ls, so, 0, g0, first),
        _section_cascade(lp, po, ls, so, 1, g1, first),
        _section_cascade(lp, po, ls, so, 2, g2, first),
        _section_cascade(lp, po, ls, so, 3, f0, first),
        _section_cascade(lp, po, ls, so, 4, f1, first),
        _section_cascade(lp, po, ls, so, 5, f2, first),
    )
