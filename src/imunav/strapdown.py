"""Plain strapdown integration (the ``raw`` and ``lpf`` baselines) and the paper's low-pass filter.

``raw``: calibrated rates integrated as exact rotation increments, specific force rotated to the
world at mid-interval, gravity removed (paper eq. 1-3), then velocity and position integrated.
``lpf``: the same after a low-pass filter of gyro and accelerometer (paper §3.3's baseline).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from imunav.errors import SettingsError
from imunav.frames import cumulative_rotation, euler_to_rotation, midpoint_rotation, rotation_to_euler
from imunav.records import FloatArray
from imunav.zvc import integrate_velocity


@dataclass(frozen=True)
class LpfSettings:
    """Low-pass baseline: Butterworth, causal, started in steady state.

    The paper gives no filter parameters; these are typical for a quadrotor's motion band.
    """

    cutoff_hz: float = 5.0
    order: int = 2

    def __post_init__(self) -> None:
        if not self.cutoff_hz > 0:
            raise SettingsError(f"cutoff_hz must be > 0, got {self.cutoff_hz}")
        if not 1 <= self.order <= 8:
            raise SettingsError(f"order must be 1..8, got {self.order}")


def lowpass(t_s: FloatArray, x: FloatArray, settings: LpfSettings) -> FloatArray:
    """Causal Butterworth low-pass of each column of ``x`` (n, m) at the log's median rate."""
    fs = 1.0 / float(np.median(np.diff(t_s)))
    cutoff = min(settings.cutoff_hz, 0.45 * fs)
    sos = signal.butter(settings.order, cutoff, fs=fs, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
    y, _zf = signal.sosfilt(sos, x, axis=0, zi=zi)
    return np.asarray(y, dtype=np.float64)


def integrate_attitude(t_s: FloatArray, rate_b: FloatArray, euler0_rad: FloatArray) -> FloatArray:
    """Euler angles (n, 3) from calibrated body rates by exact rotation-vector increments."""
    dt = np.concatenate(([0.0], np.diff(t_s)))
    rot = cumulative_rotation(euler_to_rotation(euler0_rad), rate_b * dt[:, None])
    return rotation_to_euler(rot)


def world_acceleration(
    t_s: FloatArray, euler_rad: FloatArray, rate_b: FloatArray, accel_b: FloatArray, gravity_mps2: float
) -> FloatArray:
    """Gravity-free world acceleration (n, 3): rot_wb (mid-interval) f_b - [0, 0, g] (paper eq. 1, 3)."""
    # scipy needs a writeable buffer; records hold read-only views
    acc_w = np.asarray(midpoint_rotation(euler_rad, rate_b, t_s).apply(np.array(accel_b)), dtype=np.float64)
    acc_w[:, 2] -= gravity_mps2
    return acc_w


def integrate_acceleration(t_s: FloatArray, accel_w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Velocity and position (each (n, 3)) from world acceleration, at rest at the origin at t_0.

    Each sample is the average acceleration over (t_{k-1}, t_k], so v_k = v_{k-1} + a_k dt_k and
    position follows by the trapezoid rule (the accelerometer filter's D matrix without bias).
    """
    dt = np.diff(t_s)[:, None]
    vel = np.zeros_like(accel_w)
    np.cumsum(accel_w[1:] * dt, axis=0, out=vel[1:])
    return vel, integrate_velocity(t_s, vel)
