"""How far a trajectory can be trusted: time unaided, a position standard deviation, a valid flag.

IMU-only dead reckoning is bounded only by its aiding: here the rest updates (zero velocity, and
the tilt measured against gravity). Between two accepted rest updates the position error grows
with no bound, so a navigation system reports, per sample (issue 11, "validity"):

``unaided_s``
    Time since the last accepted rest update, s (the static period counts as one). Methods
    without rest updates (``raw``, ``lpf``, ``kf``) are unaided from the end of calibration.
``pos_std_m``
    A position standard deviation per world axis, m, from the standard strapdown error budget
    (Groves, *Principles of GNSS, Inertial, and Multisensor Integrated Navigation Systems*, 2nd
    ed., §5.7 and §14.2.4; the same terms as Titterton & Weston §12.3). Over an unaided interval
    of length tau, starting at rest with the velocity and tilt just measured::

        horizontal:  VRW^2 tau^3/3 + b_a^2 tau^4/4 + g^2 ARW^2 tau^5/20 + g^2 b_g^2 tau^6/36
        vertical:    VRW^2 tau^3/3 + b_a^2 tau^4/4

    VRW and ARW (white-noise densities) come from the static period's variances; ``b_a`` and
    ``b_g`` are the residual (in-run) bias errors of :class:`ValiditySettings`. A rest update
    resets the velocity and tilt errors but not the position error: the variance reached at the
    end of an interval is carried into the next one. This is the causal error budget: offline
    smoothing (the detrending, an RTS smoother) usually does better, and ``eskf`` reports its own
    covariance instead.
``valid``
    ``unaided_s <= max_unaided_s``. PX4 EKF2 stops trusting inertial dead reckoning after
    ``EKF2_NOAID_TOUT`` (5 s by default); the same default here.

One scalar step (:func:`validity_step`) serves every caller: :func:`validity_kernel` over a log
or a chunk (its state carried in the navigation buffer's ``validity`` block) and the streaming
:class:`~imunav.streaming.Navigator`, one sample at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import BoolArray, FloatArray
from imunav.errors import SettingsError
from imunav.records import Calibration

__all__ = [
    "VALIDITY_PARAMS_SIZE",
    "VALIDITY_STATE_SIZE",
    "ValiditySettings",
    "validity_kernel",
    "validity_params",
    "validity_state",
    "validity_step",
]

#: Parameters: the coefficients of tau^3..tau^6 in the budget (VRW^2/3, b_a^2/4, g^2 ARW^2/20,
#: g^2 b_g^2/36) and the end of the static period (s: samples up to it count as rest, whatever
#: the method).
VP_C3, VP_C4, VP_C5, VP_C6, VP_T_STATIC = 0, 1, 2, 3, 4
VALIDITY_PARAMS_SIZE = 5
#: State: started, start of the unaided interval (s), its length at the last sample (s), the
#: position variance carried from earlier intervals (horizontal, vertical; m^2).
VS_STARTED, VS_T0, VS_TAU, VS_VAR0_H, VS_VAR0_V = 0, 1, 2, 3, 4
VALIDITY_STATE_SIZE = 5


@dataclass(frozen=True)
class ValiditySettings:
    """The validity report's settings.

    Attributes
    ----------
    max_unaided_s : float
        A sample is ``valid`` while the last accepted rest update is at most this old, s
        (PX4 EKF2's ``EKF2_NOAID_TOUT``: 5 s).
    accel_bias_mps2 : float
        Residual accelerometer bias after calibration, m/s^2 (1 sigma). 0.01 m/s^2 (~1 mg) is the
        in-run bias stability of a consumer MEMS accelerometer; the static period cannot see
        an in-run change, nor separate a horizontal bias from a tilt.
    gyro_bias_radps : float
        Residual gyro bias after calibration, rad/s (1 sigma). 3e-4 rad/s (~60 deg/h) is a
        consumer MEMS gyro's in-run drift with temperature.
    """

    max_unaided_s: float = 5.0
    accel_bias_mps2: float = 0.01
    gyro_bias_radps: float = 3e-4

    def valid(self, unaided_s: FloatArray) -> BoolArray:
        """The ``valid`` flags of ``unaided_s``: at most ``max_unaided_s`` since a rest update."""
        return np.asarray(unaided_s <= self.max_unaided_s)

    def __post_init__(self) -> None:
        for name in ("max_unaided_s", "accel_bias_mps2", "gyro_bias_radps"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise SettingsError(f"ValiditySettings.{name} must be a finite number >= 0, got {value!r}")


def validity_params(calib: Calibration, s: ValiditySettings) -> FloatArray:
    """The error-budget parameters (``VP_*``) from the static period's noise and ``s``."""
    dt = (calib.stop_s - calib.start_s) / max(calib.n_samples - 1, 1)
    g2 = calib.gravity_mps2**2
    p = np.zeros(VALIDITY_PARAMS_SIZE)
    p[VP_C3] = float(np.mean(calib.accel_var_b)) * dt / 3.0  # VRW^2 = sigma_a^2 dt
    p[VP_C4] = s.accel_bias_mps2**2 / 4.0
    p[VP_C5] = g2 * float(np.mean(calib.gyro_var_b)) * dt / 20.0  # ARW^2 = sigma_g^2 dt
    p[VP_C6] = g2 * s.gyro_bias_radps**2 / 36.0
    p[VP_T_STATIC] = calib.stop_s
    return p


def validity_state() -> FloatArray:
    """The state before the first sample."""
    return np.zeros(VALIDITY_STATE_SIZE)


@kernel(inline="always")
def _growth(vp: NDArray[np.float64], ov: int, tau: float) -> tuple[float, float]:
    """(horizontal, vertical) position variance grown over an unaided interval of ``tau`` s."""
    t2 = tau * tau
    t3 = t2 * tau
    vertical = vp[ov + VP_C3] * t3 + vp[ov + VP_C4] * t2 * t2
    return vertical + (vp[ov + VP_C5] * t2 + vp[ov + VP_C6] * t3) * t3, vertical


@kernel(inline="always")
def validity_step(
    vp: NDArray[np.float64], ov: int, vs: NDArray[np.float64], os: int, t: float, rested: bool
) -> tuple[float, float, float]:
    """One sample: (unaided_s, horizontal and vertical pos_std_m) after a sample at ``t``.

    ``rested``: an accepted rest update at this sample (a sample of the static period counts as
    one). Parameters at ``vp[ov:]`` (``VP_*``), state at ``vs[os:]`` (``VS_*``), updated in place.
    Both horizontal axes grow alike: one value serves x and y.
    """
    rested = rested or t <= vp[ov + VP_T_STATIC]
    if vs[os + VS_STARTED] == 0.0:
        vs[os + VS_STARTED] = 1.0
        vs[os + VS_T0] = t
    if rested:  # the interval ends: its position variance stays, velocity and tilt are measured
        h, v = _growth(vp, ov, vs[os + VS_TAU])
        vs[os + VS_VAR0_H] += h
        vs[os + VS_VAR0_V] += v
        vs[os + VS_T0] = t
    tau = t - vs[os + VS_T0]
    vs[os + VS_TAU] = tau
    h, v = _growth(vp, ov, tau)
    return tau, math.sqrt(vs[os + VS_VAR0_H] + h), math.sqrt(vs[os + VS_VAR0_V] + v)


@kernel
def validity_kernel(
    vp: NDArray[np.float64],
    ov: int,
    vs: NDArray[np.float64],
    os: int,
    t_s: NDArray[np.float64],
    rested: NDArray[np.bool_],
    unaided_s: NDArray[np.float64],
    pos_std_m: NDArray[np.float64],
) -> None:
    """:func:`validity_step` over ``t_s`` (state carried in ``vs``), into ``unaided_s`` and ``pos_std_m``."""
    for k in range(t_s.shape[0]):
        tau, std_h, std_v = validity_step(vp, ov, vs, os, t_s[k], rested[k])
        unaided_s[k] = tau
        pos_std_m[k, 0] = std_h
        pos_std_m[k, 1] = std_h
        pos_std_m[k, 2] = std_v
