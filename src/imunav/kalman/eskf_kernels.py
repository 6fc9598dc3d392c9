"""Numba scalar steps of the 15-state error-state Kalman filter (see :mod:`imunav.kalman.eskf`).

Error state ``dx = (dp_w, dv_w, dtheta_w, dbg_b, dba_b)`` (15): the attitude error is a small
rotation in the WORLD frame, ``rot_wb_true = Exp(dtheta_w) rot_wb_est`` (so yaw is component 2
and the gravity update leaves it alone). Continuous model (f = accel - ba, w = gyro - bg)::

    dp' = dv
    dv' = -[rot_wb f]x dtheta - rot_wb dba + n_a
    dtheta' = -rot_wb dbg + n_g
    dbg' = n_bg,  dba' = n_ba

Per IMU sample the nominal state is integrated (exact quaternion increment of the bias-corrected
rate; specific force rotated at mid-interval; gravity removed; v_k = v_{k-1} + a_k dt, position by
the trapezoid rule, as :mod:`imunav.strapdown`) and the per-sample transition
``Phi_k = I + F_k dt`` (with the dt^2/2 terms of the trapezoid position) is multiplied into an
accumulated ``Phi`` and the noise ``Q_k = diag(q) dt`` summed. At each covariance epoch (every
``cov_period_s``) ``P <- Phi P Phi^T + (Phi Qs Phi^T + Qs) / 2`` (the trapezoid rule of the
noise integral over the period; exact as the period -> 0), then the rest / gravity updates use
the block means of the raw readings over the period. After each update the error is injected
into the nominal state and reset to zero; the reset Jacobian is taken as I (its first-order
term rotates P by half the injected attitude correction, negligible for the small corrections
of an aided filter).

State arrays, owned by the caller and updated in place (so a log can be chunked):

``nom``  (NOM_SIZE,) float64: nominal state, block sums, counters (indices ``N_*`` below).
``cov``  (COV_LAYERS, 15, 15) float64: ``cov[C_P]`` = P, ``cov[C_PHI]`` = accumulated Phi since
         the last epoch, ``cov[C_H]``, ``cov[C_PHT]``, ``cov[C_W]`` scratch.
``params`` (PARAM_SIZE,) float64: the settings as numbers (indices ``P_*``), see eskf.params_array.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel

# --- error-state indices
X_POS, X_VEL, X_ATT, X_BG, X_BA = 0, 3, 6, 9, 12
ERR_SIZE = 15

# --- nominal state array
N_T, N_STARTED = 0, 1
N_POS, N_VEL, N_QUAT, N_BG, N_BA = 2, 5, 8, 12, 15
N_EPOCH_T = 18  # time of the last covariance epoch, s
N_BLOCK_N, N_BLOCK_REST_N, N_BLOCK_T = 19, 20, 21  # samples, rest candidates, sum of dt in the block
N_BLOCK_GYRO, N_BLOCK_ACCEL = 22, 25  # sums of the raw gyro / accel readings over the block
N_REST_STATUS = 28  # last rest decision of the current candidate run (REST_* codes)
N_REJECTED_S = 29  # time the current candidate run has been rejected continuously, s
N_HOLD_ACTIVE, N_HOLD_POS = 30, 31  # position held since the run's first accepted block
N_EPOCHS, N_REST_ACCEPTED, N_REST_REJECTED, N_REST_FORCED = 34, 35, 36, 37
N_GRAV_ACCEPTED, N_GRAV_REJECTED = 38, 39  # gravity aiding in motion
N_AUX_REJECTED = 40  # zero-rate / rest-gravity / position-hold updates rejected by their gate
N_LAST_NIS = 41  # NIS of the last zero-velocity candidate
N_SAMPLES = 42  # samples processed (global index of the next sample)
N_QSUM = 43  # (15,) accumulated diagonal noise since the last epoch
N_STILL_REJECTED = (
    58  # rest candidates whose rate or specific force (a turn: specific force) contradicts rest
)
N_BLOCK_VEL = 59  # (3) sum of the nominal velocity over the block (drag aiding)
N_PREV_RATE = 62  # (3) the previous block's mean bias-corrected rate (angular acceleration)
N_AIRBORNE, N_MOTION_S, N_REST_RUN_S = 65, 66, 67  # flight phase: in the air; continuous times, s
N_TAKEOFFS, N_LANDINGS = 68, 69
N_DRAG_ACCEPTED, N_DRAG_REJECTED, N_DRAG_REJECTED_S, N_VERT_UPDATES = 70, 71, 72, 73
N_BLOCK_TURN_N = 74  # samples of the block that are turn-in-place candidates (CAND_TURN)
N_TURN_ACCEPTED = 75  # accepted zero-velocity updates of turn-in-place blocks
N_HOVER_DEV_MPS2 = 76  # the acceleration rejection's reference - |f_static|: vertical bias drift, m/s^2
NOM_SIZE = 77

# --- covariance layers
C_P, C_PHI, C_H, C_PHT, C_W = 0, 1, 2, 3, 4
COV_LAYERS = 5

# --- parameters
P_COV_PERIOD = 0
P_GRAVITY = 1
P_GYRO_PSD, P_ACCEL_PSD, P_GYRO_RW_PSD, P_ACCEL_RW_PSD = 2, 3, 4, 5  # densities squared
P_ZUPT_VAR, P_ZERO_RATE_FLOOR_VAR, P_GRAV_FLOOR_VAR, P_GRAV_MOTION_VAR, P_HOLD_VAR = 6, 7, 8, 9, 10
P_GATE_REST, P_GATE_AUX, P_GATE_MOTION = 11, 12, 13  # chi-square quantiles, 3 degrees of freedom
P_ACCEL_REJECT = 14  # | |f| - reference | limit for gravity aiding in motion, m/s^2
P_FORCE_AFTER_S = 15  # accept a candidate run rejected continuously this long
P_USE_ZERO_RATE, P_USE_REST_GRAVITY, P_USE_HOLD, P_USE_MOTION_GRAVITY = 16, 17, 18, 19
P_USE_STILL_TEST = 20  # test a candidate's rate and specific force against the state first
P_STILL_FLOOR_VAR = 21  # floor of the specific-force test, (m/s^2)^2
P_GYRO_SCALE_VAR = 22  # gyro scale-factor variance: attitude noise per radian turned, rad^2/rad
P_USE_DRAG = 23  # rotor-drag aiding in flight (imunav.drag)
P_DRAG_MU = 24  # (2) mu_x, mu_y, 1/s
P_DRAG_ROT = 26  # (9) rot_rb row-major: rows are the rotor x, y, thrust axes in the IMU frame
P_DRAG_ARM = 35  # (3) lever arm of the IMU from the CoM, IMU frame, m
P_DRAG_VAR, P_GATE_DRAG = 38, 39  # drag measurement variance (m/s^2)^2; chi-square, 2 dof
P_VERT_VAR = 40  # vertical-speed prior variance in flight, (m/s)^2 (0: off)
P_GROUND_SWITCH_S = 41  # continuous motion that means take-off / accepted rest that means landing, s
P_TURN_ARM = 42  # largest distance of the IMU from a turn-in-place axis, m (velocity |w| r)
P_HOVER_FORCE = 43  # |mean f| of the static period (bias along gravity included), m/s^2
P_HOVER_TAU_S = 44  # time constant of the reference's mean of the world-vertical specific force, s
P_HOVER_TILT_VAR = 45  # the reference follows while P's horizontal tilt variance is at most this, rad^2
PARAM_SIZE = 46

# --- rest candidate codes (the filter's input per sample)
#: not a candidate; at rest (still: zero velocity, rate = bias, specific force = gravity); turning
#: in place about the vertical (zero velocity and gravity only: a yaw at hover or on the ground)
CAND_NONE, CAND_STILL, CAND_TURN = 0, 1, 2

# --- rest flags per sample
REST_NONE, REST_ACCEPTED, REST_REJECTED, REST_FORCED, REST_PENDING = 0, 1, 2, 3, 4
FLIGHT_DRAG = 5  # not a rest candidate; in the air with drag aiding
REST_TURN = 6  # a turn in place whose zero-velocity update was accepted (aided, not stationary)


@kernel(inline="always")
def quat_mul(
    w1: float, x1: float, y1: float, z1: float, w2: float, x2: float, y2: float, z2: float
) -> tuple[float, float, float, float]:
    """Hamilton product q1 * q2 of (w, x, y, z) quaternions."""
    return (
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    )


@kernel(inline="always")
def quat_exp(vx: float, vy: float, vz: float) -> tuple[float, float, float, float]:
    """Unit quaternion of the rotation vector v (rad): (cos(|v|/2), sin(|v|/2) v/|v|)."""
    a = math.sqrt(vx * vx + vy * vy + vz * vz)
    if a < 1e-8:
        s = 0.5 - a * a / 48.0
        return 1.0 - a * a / 8.0, s * vx, s * vy, s * vz
    s = math.sin(0.5 * a) / a
    return math.cos(0.5 * a), s * vx, s * vy, s * vz


@kernel(inline="always")
def quat_to_matrix(
    w: float, x: float, y: float, z: float
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """Row-major elements of rot_wb of a unit quaternion (w, x, y, z)."""
    return (
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    )


@kernel(inline="always")
def quat_to_euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of rot_wb = Rz(yaw) Ry(pitch) Rx(roll), rad."""
    r20 = 2.0 * (x * z - w * y)
    r20 = min(1.0, max(-1.0, r20))
    roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
    yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
    return roll, -math.asin(r20), yaw


@kernel(inline="always")
def eskf_predict(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    params: NDArray[np.float64],
    t: float,
    gx: float,
    gy: float,
    gz: float,
    ax: float,
    ay: float,
    az: float,
    candidate: bool,
) -> bool:
    """One IMU sample: nominal integration, Phi / Q accumulation, block sums; in place.

    ``(gx, gy, gz)`` raw gyro, rad/s, ``(ax, ay, az)`` raw specific force, m/s^2 (body), the
    average over (t_prev, t]. ``candidate``: the caller's detector says "at rest" or "turning in
    place" here (any CAND_* code but CAND_NONE).
    The first sample of a fresh state only initialises the time. Returns True when a covariance
    epoch is due (then call :func:`eskf_propagate_covariance` and :func:`eskf_epoch_updates`).
    """
    nom[N_BLOCK_N] += 1.0
    if candidate:
        nom[N_BLOCK_REST_N] += 1.0
    nom[N_BLOCK_GYRO] += gx
    nom[N_BLOCK_GYRO + 1] += gy
    nom[N_BLOCK_GYRO + 2] += gz
    nom[N_BLOCK_ACCEL] += ax
    nom[N_BLOCK_ACCEL + 1] += ay
    nom[N_BLOCK_ACCEL + 2] += az
    nom[N_SAMPLES] += 1.0
    if nom[N_STARTED] == 0.0:
        nom[N_T] = t
        nom[N_EPOCH_T] = t
        nom[N_STARTED] = 1.0
        for i in range(3):
            nom[N_BLOCK_VEL + i] += nom[N_VEL + i]
        return False
    dt = t - nom[N_T]
    nom[N_T] = t
    nom[N_BLOCK_T] += dt
    wx = gx - nom[N_BG]
    wy = gy - nom[N_BG + 1]
    wz = gz - nom[N_BG + 2]
    fx = ax - nom[N_BA]
    fy = ay - nom[N_BA + 1]
    fz = az - nom[N_BA + 2]
    qw, qx, qy, qz = nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3]
    hw, hx, hy, hz = quat_exp(0.5 * dt * wx, 0.5 * dt * wy, 0.5 * dt * wz)
    mw, mx, my, mz = quat_mul(qw, qx, qy, qz, hw, hx, hy, hz)
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_matrix(mw, mx, my, mz)
    fwx = r00 * fx + r01 * fy + r02 * fz
    fwy = r10 * fx + r11 * fy + r12 * fz
    fwz = r20 * fx + r21 * fy + r22 * fz
    # full-step attitude: q * Exp(w dt / 2) * Exp(w dt / 2) = q * Exp(w dt)
    nw, nx, ny, nz = quat_mul(mw, mx, my, mz, hw, hx, hy, hz)
    norm = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
    nom[N_QUAT] = nw / norm
    nom[N_QUAT + 1] = nx / norm
    nom[N_QUAT + 2] = ny / norm
    nom[N_QUAT + 3] = nz / norm
    v0x, v0y, v0z = nom[N_VEL], nom[N_VEL + 1], nom[N_VEL + 2]
    v1x = v0x + fwx * dt
    v1y = v0y + fwy * dt
    v1z = v0z + (fwz - params[P_GRAVITY]) * dt
    nom[N_VEL], nom[N_VEL + 1], nom[N_VEL + 2] = v1x, v1y, v1z
    nom[N_BLOCK_VEL] += v1x
    nom[N_BLOCK_VEL + 1] += v1y
    nom[N_BLOCK_VEL + 2] += v1z
    nom[N_POS] += 0.5 * (v0x + v1x) * dt
    nom[N_POS + 1] += 0.5 * (v0y + v1y) * dt
    nom[N_POS + 2] += 0.5 * (v0z + v1z) * dt

    # Phi <- Phi_k Phi. Rows of Phi for bg and ba stay unit rows; theta rows are nonzero only in
    # columns 6..11, velocity rows in 3..14. A = -[f_w]x, R = rot_wb at mid-interval.
    phi = cov[C_PHI]
    h2 = 0.5 * dt * dt
    for j in range(3, 15):
        t0 = phi[6, j]
        t1 = phi[7, j]
        t2 = phi[8, j]
        # A @ theta_col: -[f]x t = t x f
        u0 = t1 * fwz - t2 * fwy
        u1 = t2 * fwx - t0 * fwz
        u2 = t0 * fwy - t1 * fwx
        if j >= 12:  # - R ba_col, ba_col = e_(j-12)
            c = j - 12
            if c == 0:
                u0 -= r00
                u1 -= r10
                u2 -= r20
            elif c == 1:
                u0 -= r01
                u1 -= r11
                u2 -= r21
            else:
                u0 -= r02
                u1 -= r12
                u2 -= r22
        phi[0, j] += dt * phi[3, j] + h2 * u0
        phi[1, j] += dt * phi[4, j] + h2 * u1
        phi[2, j] += dt * phi[5, j] + h2 * u2
        phi[3, j] += dt * u0
        phi[4, j] += dt * u1
        phi[5, j] += dt * u2
    # theta rows: - R bg_col, bg_col = e_(j-9)
    phi[6, 9] -= dt * r00
    phi[7, 9] -= dt * r10
    phi[8, 9] -= dt * r20
    phi[6, 10] -= dt * r01
    phi[7, 10] -= dt * r11
    phi[8, 10] -= dt * r21
    phi[6, 11] -= dt * r02
    phi[7, 11] -= dt * r12
    phi[8, 11] -= dt * r22
    qa = params[P_ACCEL_PSD] * dt
    # white noise, plus the scale-factor error: k^2 |w dt| (x 1 rad), so that a turn of theta
    # leaves the std k sqrt(theta) (the error of a constant scale k is k theta: exact at 1 rad)
    qg = params[P_GYRO_PSD] * dt + params[P_GYRO_SCALE_VAR] * math.sqrt(wx * wx + wy * wy + wz * wz) * dt
    qbg = params[P_GYRO_RW_PSD] * dt
    qba = params[P_ACCEL_RW_PSD] * dt
    for i in range(3):
        nom[N_QSUM + X_VEL + i] += qa
        nom[N_QSUM + X_ATT + i] += qg
        nom[N_QSUM + X_BG + i] += qbg
        nom[N_QSUM + X_BA + i] += qba
    return bool(nom[N_T] - nom[N_EPOCH_T] + 0.5 * dt >= params[P_COV_PERIOD])


@kernel(inline="always")
def _phi_row_span(i: int) -> tuple[int, int]:
    """Columns [lo, hi) where row i of the accumulated Phi can be nonzero; (i, i) for unit rows."""
    if i < X_VEL:
        return 0, ERR_SIZE
    if i < X_ATT:
        return X_VEL, ERR_SIZE
    if i < X_BG:
        return X_ATT, X_BA
    return i, i


@kernel(inline="always")
def eskf_propagate_covariance(nom: NDArray[np.float64], cov: NDArray[np.float64]) -> None:
    """P <- Phi P Phi^T + (Phi Qs Phi^T + Qs) / 2 at a covariance epoch; reset Phi = I, Qs = 0.

    Uses the structure of Phi (see eskf_predict): rows of dp span all columns, rows of dv columns
    3..14, rows of dtheta columns 6..11, the bias rows are unit rows; the skipped terms are zeros.
    """
    P = cov[C_P]
    phi = cov[C_PHI]
    W = cov[C_W]
    # W = Phi (P + Qs / 2)
    for i in range(ERR_SIZE):
        lo, hi = _phi_row_span(i)
        for j in range(ERR_SIZE):
            if lo == hi:  # a bias row: unit row
                s = P[i, j]
                if i == j:
                    s += 0.5 * nom[N_QSUM + i]
            else:
                s = 0.0
                for m in range(lo, hi):
                    pm = P[m, j]
                    if m == j:
                        pm += 0.5 * nom[N_QSUM + m]
                    s += phi[i, m] * pm
            W[i, j] = s
    # P = W Phi^T + Qs / 2
    for j in range(ERR_SIZE):
        lo, hi = _phi_row_span(j)
        for i in range(j + 1):
            if lo == hi:
                s = W[i, j]
            else:
                s = 0.0
                for m in range(lo, hi):
                    s += W[i, m] * phi[j, m]
            P[i, j] = s
    for i in range(ERR_SIZE):
        P[i, i] += 0.5 * nom[N_QSUM + i]
        for j in range(i + 1, ERR_SIZE):
            P[j, i] = P[i, j]
    for i in range(ERR_SIZE):
        nom[N_QSUM + i] = 0.0
        for j in range(ERR_SIZE):
            phi[i, j] = 1.0 if i == j else 0.0
    nom[N_EPOCH_T] = nom[N_T]
    nom[N_EPOCHS] += 1.0
