"""The paper's per-axis Kalman filters (eq. 4-11): settings, parameters, initial states, batch loops.

The filter maths is the two scalar steps of :mod:`imunav.kalman.kernels` (``gyro_step``,
``accel_step``); the pipeline fuses them into its per-sample loop, and :func:`gyro_filter` /
:func:`accel_filter` are their thin batch loops (used on their own and by the benchmarks).
The plain matrix-form version is the test oracle (``tests/oracles/kalman.py``).
"""

from __future__ import annotations

import numpy as np

from imunav._types import BoolArray, FloatArray
from imunav.errors import SettingsError
from imunav.frames import euler_to_matrix
from imunav.kalman.kernels import (
    A_BIAS,
    A_P,
    ACCEL_PARAMS_SIZE,
    ACCEL_STATE_SIZE,
    AP_BETA,
    AP_RPOS,
    AP_RZUPT,
    G_ANGLE,
    G_COS,
    G_MOTION_ACCEPTED,
    G_MOTION_REJECTED,
    G_P,
    G_SIN,
    GP_FORCE,
    GP_GAMMA,
    GP_GATE,
    GP_HOVER_TAU_S,
    GP_HOVER_TILT_VAR,
    GP_MOTION_VAR,
    GP_R,
    GP_REJECT,
    GP_TILT,
    GYRO_PARAMS_SIZE,
    GYRO_STATE_SIZE,
    accel_kf_kernel,
    gyro_kf_kernel,
    gyro_token,
)
from imunav.kalman.models import PAPER_BETA, AccelKfSettings, GyroKfSettings, accel_model, gyro_model
from imunav.records import Calibration

__all__ = [
    "PAPER_BETA",
    "AccelKfSettings",
    "GyroKfSettings",
    "accel_filter",
    "accel_model",
    "accel_noise",
    "accel_params",
    "gyro_filter",
    "gyro_model",
    "gyro_noise",
    "gyro_params",
    "initial_accel_state",
    "initial_gyro_state",
    "motion_gravity_counts",
]


def gyro_noise(calib: Calibration, settings: GyroKfSettings) -> tuple[FloatArray, FloatArray]:
    """R of eq. (7) per axis and the initial covariance blocks (3, 2, 2)."""
    r_meas = settings.r_factor * calib.gyro_var_b
    P0 = np.zeros((3, 2, 2))
    P0[:, 0, 0] = float(np.max(calib.accel_var_b)) / calib.gravity_mps2**2 / calib.n_samples
    P0[:, 1, 1] = calib.gyro_var_b / calib.n_samples
    return r_meas, P0


def accel_noise(calib: Calibration, settings: AccelKfSettings) -> tuple[FloatArray, FloatArray]:
    """R = k cov(a_i) of eq. (11) per world axis and the initial covariance blocks (3, 3, 3)."""
    rot0 = euler_to_matrix(calib.euler0_rad)
    var_w = (rot0**2) @ calib.accel_var_b
    P0 = np.zeros((3, 3, 3))
    P0[:, 2, 2] = var_w / calib.n_samples
    return settings.r_factor * var_w, P0


def gyro_params(calib: Calibration, settings: GyroKfSettings) -> FloatArray:
    """The gyro filters' parameter array (layout ``GP_*`` of :mod:`imunav.kalman.kernels`)."""
    from scipy.stats import chi2  # (as the error-state filter's gates; imported when used)

    gp = np.zeros(GYRO_PARAMS_SIZE)
    gp[GP_TILT] = 1.0 if settings.tilt_source == "gravity" else 0.0
    gp[GP_GAMMA] = settings.gamma
    gp[GP_R : GP_R + 3] = gyro_noise(calib, settings)[0]
    gp[GP_MOTION_VAR] = settings.motion_tilt_std_rad**2
    gp[GP_REJECT] = settings.accel_rejection_mps2
    gp[GP_GATE] = float(chi2.ppf(settings.motion_gate_probability, 2))
    gp[GP_FORCE] = calib.gravity_mps2  # the static period's |mean f|
    gp[GP_HOVER_TAU_S] = settings.hover_tau_s
    gp[GP_HOVER_TILT_VAR] = settings.hover_tilt_std_rad**2
    return gp


def motion_gravity_counts(state: FloatArray) -> dict[str, int]:
    """Gravity looks in motion the gyro filters accepted and the gate refused (a gyro state array)."""
    return {"accepted": int(state[G_MOTION_ACCEPTED]), "rejected": int(state[G_MOTION_REJECTED])}


def accel_params(calib: Calibration, settings: AccelKfSettings) -> FloatArray:
    """The accelerometer filters' parameter array (layout ``AP_*`` of :mod:`imunav.kalman.kernels`)."""
    ap = np.zeros(ACCEL_PARAMS_SIZE)
    ap[AP_BETA] = settings.beta
    ap[AP_RPOS : AP_RPOS + 3] = accel_noise(calib, settings)[0]
    ap[AP_RZUPT] = settings.zupt_std_mps**2
    return ap


def initial_gyro_state(calib: Calibration, settings: GyroKfSettings) -> FloatArray:
    """Gyro filter state before the first sample: levelled angles, zero residual bias."""
    state = np.zeros(GYRO_STATE_SIZE)
    state[G_ANGLE : G_ANGLE + 3] = calib.euler0_rad
    _r, P0 = gyro_noise(calib, settings)
    for i in range(3):
        state[G_P + 3 * i : G_P + 3 * i + 3] = (P0[i, 0, 0], P0[i, 0, 1], P0[i, 1, 1])
    return state


def initial_accel_state(calib: Calibration, settings: AccelKfSettings) -> FloatArray:
    """Accelerometer filter state before the first sample: at the origin, at rest, zero bias."""
    state = np.zeros(ACCEL_STATE_SIZE)
    _r, P0 = accel_noise(calib, settings)
    for i in range(3):
        state[A_P + 6 * i : A_P + 6 * i + 6] = P0[i][np.triu_indices(3)]
    state[A_BIAS : A_BIAS + 3] = 0.0
    return state


def gyro_filter(
    t_s: FloatArray,
    rate_b: FloatArray,
    tilt_meas: FloatArray,
    stationary: BoolArray,
    calib: Calibration,
    settings: GyroKfSettings,
    *,
    use_updates: bool,
    state: FloatArray | None = None,
    accel_b: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Run the three gyro filters; return Euler angles (n, 3), bias states (n, 3), final state.

    ``accel_b`` (n, 3), the specific forces, is needed with ``settings.motion_gravity``."""
    n = t_s.size
    if accel_b is None:
        if settings.motion_gravity:
            raise SettingsError("motion_gravity needs the specific forces (accel_b)")
        accel_b = np.zeros((n, 3))
    if state is None:
        st = initial_gyro_state(calib, settings)
    else:
        if np.shape(state) != (GYRO_STATE_SIZE,):
            raise SettingsError(
                f"a gyro filter state holds {GYRO_STATE_SIZE} values, got shape {np.shape(state)}"
            )
        st = np.array(state, dtype=np.float64)
        # the step keeps its angles' sines (kernels._sin_cos_step); a state whose angles were set
        # or changed by hand gets them anew (one a previous call returned keeps its own: chunks
        # then give the numbers of one call, bit for bit)
        angles = st[G_ANGLE : G_ANGLE + 3]
        sin, cos = np.sin(angles), np.cos(angles)
        if (
            np.max(np.abs(st[G_SIN : G_SIN + 3] - sin)) > 1e-12
            or np.max(np.abs(st[G_COS : G_COS + 3] - cos)) > 1e-12
        ):
            st[G_SIN : G_SIN + 3], st[G_COS : G_COS + 3] = sin, cos
    euler = np.empty((n, 3))
    bias = np.empty((n, 3))
    gyro_kf_kernel(
        gyro_token(settings.motion_gravity),
        np.ascontiguousarray(t_s),
        np.ascontiguousarray(rate_b),
        np.ascontiguousarray(accel_b, dtype=np.float64),
        np.ascontiguousarray(tilt_meas),
        np.ascontiguousarray(stationary),
        use_updates,
        gyro_params(calib, settings),
        st,
        euler,
        bias,
    )
    return euler, bias, st


def accel_filter(
    t_s: FloatArray,
    accel_w: FloatArray,
    stationary: BoolArray,
    calib: Calibration,
    settings: AccelKfSettings,
    *,
    use_updates: bool,
    state: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Run the three accelerometer filters; return position, velocity, bias (each (n, 3)), state."""
    n = t_s.size
    st = initial_accel_state(calib, settings) if state is None else state.copy()
    r_pos, _P0 = accel_noise(calib, settings)
    pos = np.empty((n, 3))
    vel = np.empty((n, 3))
    bias = np.empty((n, 3))
    accel_kf_kernel(
        np.ascontiguousarray(t_s),
        np.ascontiguousarray(accel_w),
        np.ascontiguousarray(stationary),
        use_updates,
        settings.beta,
        r_pos,
        settings.zupt_std_mps**2,
        st,
        pos,
        vel,
        bias,
    )
    return pos, vel, bias, st
