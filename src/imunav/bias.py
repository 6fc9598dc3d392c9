"""Sensor biases between and from the stationary periods (offline, beyond the paper's single mu_0).

Gyro bias trend (paper §2.3's drift, read as temperature drift): each stationary run's mean
gyro is a knot at the run's two ends (:func:`bias_knots`); between knots the bias is linear and
outside them held (:func:`knot_bias`, the per-sample step the pipeline calls).

Accelerometer bias from poses:
One static pose cannot tell a horizontal accelerometer bias from a tilt: levelling absorbs it,
and the result is right as long as the body keeps its attitude. Once the body turns (a quadrotor
yawing to face its next leg, a hand-held sensor set down another way) the absorbed tilt stays
fixed in the world while the bias turns with the body, and the difference integrates into
position. At rest in pose j the accelerometer reads ``f_j = Q_j^T u + b`` (``u`` gravity in the
first pose's body frame, ``Q_j`` the body rotation from the first pose to pose j, from the
calibrated gyro, ``b`` the bias): poses rotated against each other separate ``b`` from ``u`` for
the components perpendicular to the rotation axes. A weak zero-mean prior keeps the unobserved
directions at zero, so a log with one pose, or poses of one attitude, is left as it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from imunav._numba import fdiv, kernel
from imunav._types import BoolArray, FloatArray
from imunav.calibrate import with_accel_bias
from imunav.frames import quat_mul_rotvec
from imunav.records import Calibration
from imunav.runs import stationary_runs

# ---- gyro bias trend ----------------------------------------------------------------------------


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


@kernel(inline="always")
def knot_bias(
    knot_t: NDArray[np.float64], knot_b: NDArray[np.float64], j: int, t: float
) -> tuple[int, float, float, float]:
    """Gyro bias at ``t`` from the trend knots (as ``np.interp``), for times visited in order.

    ``j`` is the knot interval found for the previous time (start at 0); returns it updated.
    """
    m = knot_t.shape[0]
    while j + 1 < m and knot_t[j + 1] <= t:
        j += 1
    jn = min(j + 1, m - 1)
    t0 = knot_t[j]
    t1 = knot_t[jn]
    first = knot_t[0]
    c0 = knot_b[j, 0]
    c1 = knot_b[j, 1]
    c2 = knot_b[j, 2]
    d0 = knot_b[jn, 0]
    d1 = knot_b[jn, 1]
    d2 = knot_b[jn, 2]
    k0 = knot_b[0, 0]
    k1 = knot_b[0, 1]
    k2 = knot_b[0, 2]
    # (one exit, arrays read unconditionally: numba then prunes the reference counting)
    if t <= first:
        c0, c1, c2 = k0, k1, k2
    elif not (j == m - 1 or t == t0):
        dtk = t1 - t0
        x = t - t0
        c0 = fdiv(d0 - c0, dtk) * x + c0
        c1 = fdiv(d1 - c1, dtk) * x + c1
        c2 = fdiv(d2 - c2, dtk) * x + c2
    return j, c0, c1, c2


@kernel
def pose_rotations(
    t_s: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    knot_t: NDArray[np.float64],
    knot_b: NDArray[np.float64],
    mu0: NDArray[np.float64],
    at: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Body rotation from sample ``at[0]`` to each sample ``at[i]`` (increasing), quaternions (w, x, y, z).

    Integrates the bias-corrected gyro (trend knots, or ``mu0`` without knots) as exact rotation
    increments: q <- q * exp(omega_k dt_k / 2), each sample standing for (t_{k-1}, t_k].
    """
    out = np.empty((at.shape[0], 4))
    m = knot_t.shape[0]
    qw, qx, qy, qz = 1.0, 0.0, 0.0, 0.0
    j = 0
    b0, b1, b2 = mu0[0], mu0[1], mu0[2]
    i = 0
    for k in range(at[0], at[-1] + 1):
        if k > at[0]:
            t = t_s[k]
            if m > 0:
                j, b0, b1, b2 = knot_bias(knot_t, knot_b, j, t)
            dt = t - t_s[k - 1]
            qw, qx, qy, qz = quat_mul_rotvec(
                qw, qx, qy, qz, (gyro_b[k, 0] - b0) * dt, (gyro_b[k, 1] - b1) * dt, (gyro_b[k, 2] - b2) * dt
            )
        while i < at.shape[0] and at[i] == k:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = qw, qx, qy, qz
            i += 1
    return out


# ---- accelerometer bias from stationary poses ---------------------------------------------------
@dataclass(frozen=True)
class PoseBiasEstimate:
    """Accelerometer bias estimated from several stationary poses.

    Attributes
    ----------
    accel_bias_b_mps2 : (3,)
        Estimated bias, body frame, m/s^2 (zero along directions the poses do not observe).
    n_poses : int
        Stationary periods used.
    spread_deg : float
        Largest rotation between the first pose and another, deg (0: nothing observable).
    residual_mps2 : float
        RMS of the fit residual, m/s^2.
    """

    accel_bias_b_mps2: FloatArray
    n_poses: int
    spread_deg: float
    residual_mps2: float

    def as_dict(self) -> dict[str, object]:
        """Plain-Python view for meta and JSON."""
        return {
            "accel_bias_b_mps2": self.accel_bias_b_mps2.tolist(),
            "poses": self.n_poses,
            "spread_deg": self.spread_deg,
            "residual_mps2": self.residual_mps2,
        }


def estimate_accel_bias_from_poses(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    runs: list[tuple[int, int]],
    *,
    knot_t: FloatArray,
    knot_b: FloatArray,
    mu0: FloatArray,
    noise_std_mps2: float,
    gyro_noise_std_radps: float = 0.0,
    prior_std_mps2: float = 0.1,
    model_std_mps2: float = 0.005,
    min_spread_deg: float = 10.0,
) -> PoseBiasEstimate:
    """Least-squares accelerometer bias from the mean specific force of stationary runs.

    Parameters
    ----------
    t_s : (n,) s
    gyro_b_radps : (n, 3) raw gyro, rad/s (the bias trend ``knot_t``/``knot_b``, or ``mu0``, is removed)
    accel_b_mps2 : (n, 3) specific force, m/s^2
    runs : stationary index ranges [a, b) to use as poses
    noise_std_mps2 : per-sample accelerometer noise at rest (weights each pose by sqrt(samples))
    gyro_noise_std_radps : per-sample gyro noise at rest (its random walk tilts the rotations)
    prior_std_mps2 : std of the zero-mean prior on each bias component
    model_std_mps2 : error floor of each pose equation beyond noise (scale factor, axis
        misalignment and gyro errors in ``Q_j``); it keeps weakly observed directions (rotation
        axes only slightly tilted between poses) at the prior instead of amplifying model errors
    min_spread_deg : below this largest rotation between poses nothing is estimated
    """
    if len(runs) < 2:
        return PoseBiasEstimate(np.zeros(3), len(runs), 0.0, 0.0)
    mids = np.array([(a + b) // 2 for a, b in runs], dtype=np.int64)
    q = pose_rotations(t_s, gyro_b_radps, knot_t, knot_b, np.asarray(mu0, dtype=np.float64), mids)
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]])  # first pose -> pose j, body frame
    spread = float(np.degrees(np.max(rot.magnitude())))
    if spread < min_spread_deg:
        return PoseBiasEstimate(np.zeros(3), len(runs), spread, 0.0)
    # Eliminate gravity between consecutive poses: f_j - R_j^T f_{j-1} = (I - R_j^T) b, with
    # R_j the rotation from pose j-1 to pose j. Directions along every rotation axis have
    # (I - R_j^T) ~ 0 and are left to the prior (zero) instead of being traded against gravity.
    # Each equation's error: the two pose means' noise, the gyro's angle random walk over the
    # motion between them (tilting R_j, times |f|), and a model floor.
    rel = rot[:-1].inv() * rot[1:]
    mats = rel.as_matrix()
    f = np.array([accel_b_mps2[a:b].mean(axis=0) for a, b in runs])
    counts = np.array([b - a for a, b in runs], dtype=np.float64)
    dt = float(np.median(np.diff(t_s)))
    arw = gyro_noise_std_radps * dt * np.sqrt(np.diff(mids).astype(np.float64))  # rad, per pair
    g = float(np.linalg.norm(f[0]))
    sigma = np.sqrt(
        noise_std_mps2**2 * (1.0 / counts[1:] + 1.0 / counts[:-1]) + (g * arw) ** 2 + model_std_mps2**2
    )
    rows = np.concatenate([np.eye(3) - m.T for m in mats])
    rhs = np.concatenate([f[j + 1] - m.T @ f[j] for j, m in enumerate(mats)])
    w = np.repeat(1.0 / sigma, 3)
    A = np.vstack((w[:, None] * rows, np.eye(3) / prior_std_mps2))
    y = np.concatenate((w * rhs, np.zeros(3)))
    x, *_ = np.linalg.lstsq(A, y, rcond=None)
    fit = rows @ x - rhs
    return PoseBiasEstimate(x.copy(), len(runs), spread, float(np.sqrt(np.mean(fit**2))))


def correct_accel_bias(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    stationary: np.ndarray,
    knot_t: FloatArray,
    knot_b: FloatArray,
    calib: Calibration,
    min_samples: int,
    margin: int = 0,
) -> tuple[FloatArray, Calibration, dict[str, object]]:
    """Estimate the bias from the stationary runs of at least ``min_samples``; remove it if found.

    Each run is used without ``margin`` samples at either end (where a centred detector window
    may still hold the end or start of a motion).

    Returns the (possibly corrected) specific force, the calibration of the same static period
    after the correction, and what was found (for the trajectory's meta).
    """
    runs = [
        (a + margin, b - margin) for a, b in stationary_runs(stationary) if b - a - 2 * margin >= min_samples
    ]
    est = estimate_accel_bias_from_poses(
        t_s,
        gyro_b_radps,
        accel_b_mps2,
        runs,
        knot_t=knot_t,
        knot_b=knot_b,
        mu0=calib.gyro_bias_b_radps,
        noise_std_mps2=float(np.sqrt(np.max(calib.accel_var_b))),
        gyro_noise_std_radps=float(np.sqrt(np.max(calib.gyro_var_b))),
    )
    if not np.any(est.accel_bias_b_mps2):
        return accel_b_mps2, calib, est.as_dict()
    return accel_b_mps2 - est.accel_bias_b_mps2, with_accel_bias(calib, est.accel_bias_b_mps2), est.as_dict()
