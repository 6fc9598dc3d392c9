"""Numba measurement updates of the error-state filter (see :mod:`imunav.kalman.eskf_kernels`).

:func:`update3` is the gated 3-D update (chi-square on the NIS, then inject and reset); the
zero-velocity, zero-rate, position-hold and gravity updates fill its H and innovation. The
rotor-drag and vertical-speed updates of a flying multirotor are in
:mod:`imunav.kalman.eskf_aiding`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel
from imunav.kalman.eskf_kernels import (
    C_H,
    C_P,
    C_PHT,
    C_W,
    ERR_SIZE,
    N_BA,
    N_BG,
    N_POS,
    N_QUAT,
    N_VEL,
    X_ATT,
    X_BA,
    X_BG,
    X_POS,
    X_VEL,
    quat_exp,
    quat_mul,
    quat_to_matrix,
)


@kernel(inline="always")
def inject(nom: NDArray[np.float64], dx: NDArray[np.float64]) -> None:
    """Nominal <- nominal (+) dx: add p, v, biases; rotate the attitude by Exp(dtheta_w) on the left."""
    for i in range(3):
        nom[N_POS + i] += dx[X_POS + i]
        nom[N_VEL + i] += dx[X_VEL + i]
        nom[N_BG + i] += dx[X_BG + i]
        nom[N_BA + i] += dx[X_BA + i]
    ew, ex, ey, ez = quat_exp(dx[X_ATT], dx[X_ATT + 1], dx[X_ATT + 2])
    qw, qx, qy, qz = quat_mul(ew, ex, ey, ez, nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3])
    norm = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    nom[N_QUAT] = qw / norm
    nom[N_QUAT + 1] = qx / norm
    nom[N_QUAT + 2] = qy / norm
    nom[N_QUAT + 3] = qz / norm


@kernel(inline="always")
def _restrict_gain(
    K: NDArray[np.float64], y0: float, y1: float, y2: float, tx: float, ty: float, tz: float
) -> None:
    """Zero the gain rows of the vertical position and velocity, project the accelerometer-bias rows
    off the axis t; then the correction dx = K y again (column 3)."""
    for a in range(3):
        K[X_POS + 2, a] = 0.0
        K[X_VEL + 2, a] = 0.0
        d = tx * K[X_BA, a] + ty * K[X_BA + 1, a] + tz * K[X_BA + 2, a]
        K[X_BA, a] -= d * tx
        K[X_BA + 1, a] -= d * ty
        K[X_BA + 2, a] -= d * tz
    for i in range(ERR_SIZE):
        K[i, 3] = K[i, 0] * y0 + K[i, 1] * y1 + K[i, 2] * y2


@kernel(inline="always")
def update3(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    y0: float,
    y1: float,
    y2: float,
    r0: float,
    r1: float,
    r2: float,
    gate: float,
    force: bool,
    restrict: bool = False,
    tx: float = 0.0,
    ty: float = 0.0,
    tz: float = 1.0,
) -> tuple[bool, float]:
    """3-D measurement with H = cov[C_H][0:3] and innovation y, R = diag(r); gated, in place.

    NIS = y^T S^-1 y with S = H P H^T + R; accepted when NIS <= gate (or ``force``). On
    acceptance K = P H^T S^-1, dx = K y is injected and P <- P - K H P (symmetrised).
    A 1- or 2-D measurement pads H with zero rows (y 0, r 1): S is then block-diagonal with ones,
    and NIS, K and dx are exactly those of the smaller measurement.

    ``restrict``: the gain of the vertical position and velocity is zeroed and that of the
    accelerometer bias projected off the unit axis ``t`` (IMU frame) before the correction; the
    covariance then takes the Joseph form ``P - K H P - P H^T K^T + K S K^T``, right for any gain.
    Returns (accepted, NIS).
    """
    P = cov[C_P]
    H = cov[C_H]
    PHt = cov[C_PHT]
    K = cov[C_W]
    for i in range(ERR_SIZE):
        for a in range(3):
            s = 0.0
            for j in range(ERR_SIZE):
                s += P[i, j] * H[a, j]
            PHt[i, a] = s
    s00 = r0
    s01 = 0.0
    s02 = 0.0
    s11 = r1
    s12 = 0.0
    s22 = r2
    for j in range(ERR_SIZE):
        s00 += H[0, j] * PHt[j, 0]
        s01 += H[0, j] * PHt[j, 1]
        s02 += H[0, j] * PHt[j, 2]
        s11 += H[1, j] * PHt[j, 1]
        s12 += H[1, j] * PHt[j, 2]
        s22 += H[2, j] * PHt[j, 2]
    # inverse of the symmetric S by its adjugate
    c00 = s11 * s22 - s12 * s12
    c01 = s02 * s12 - s01 * s22
    c02 = s01 * s12 - s02 * s11
    c11 = s00 * s22 - s02 * s02
    c12 = s01 * s02 - s00 * s12
    c22 = s00 * s11 - s01 * s01
    det = s00 * c00 + s01 * c01 + s02 * c02
    i00, i01, i02 = fdiv(c00, det), fdiv(c01, det), fdiv(c02, det)
    i11, i12, i22 = fdiv(c11, det), fdiv(c12, det), fdiv(c22, det)
    z0 = i00 * y0 + i01 * y1 + i02 * y2
    z1 = i01 * y0 + i11 * y1 + i12 * y2
    z2 = i02 * y0 + i12 * y1 + i22 * y2
    nis = y0 * z0 + y1 * z1 + y2 * z2
    if not (force or nis <= gate):
        return False, nis
    # K = PHt S^-1 into columns 0..2 of the scratch, dx = K y = PHt z into column 3
    for i in range(ERR_SIZE):
        p0, p1, p2 = PHt[i, 0], PHt[i, 1], PHt[i, 2]
        K[i, 0] = p0 * i00 + p1 * i01 + p2 * i02
        K[i, 1] = p0 * i01 + p1 * i11 + p2 * i12
        K[i, 2] = p0 * i02 + p1 * i12 + p2 * i22
        K[i, 3] = p0 * z0 + p1 * z1 + p2 * z2
    if restrict:
        _restrict_gain(K, y0, y1, y2, tx, ty, tz)
        for i in range(ERR_SIZE):
            # row i of K S
            ks0 = K[i, 0] * s00 + K[i, 1] * s01 + K[i, 2] * s02
            ks1 = K[i, 0] * s01 + K[i, 1] * s11 + K[i, 2] * s12
            ks2 = K[i, 0] * s02 + K[i, 1] * s12 + K[i, 2] * s22
            for j in range(i, ERR_SIZE):
                v = P[i, j] - (K[i, 0] * PHt[j, 0] + K[i, 1] * PHt[j, 1] + K[i, 2] * PHt[j, 2])
                v -= PHt[i, 0] * K[j, 0] + PHt[i, 1] * K[j, 1] + PHt[i, 2] * K[j, 2]
                P[i, j] = v + ks0 * K[j, 0] + ks1 * K[j, 1] + ks2 * K[j, 2]
    else:
        for i in range(ERR_SIZE):
            for j in range(i, ERR_SIZE):
                v = P[i, j] - (K[i, 0] * PHt[j, 0] + K[i, 1] * PHt[j, 1] + K[i, 2] * PHt[j, 2])
                w = P[j, i] - (K[j, 0] * PHt[i, 0] + K[j, 1] * PHt[i, 1] + K[j, 2] * PHt[i, 2])
                P[i, j] = 0.5 * (v + w)
    for i in range(ERR_SIZE):
        for j in range(i + 1, ERR_SIZE):
            P[j, i] = P[i, j]
    inject(nom, K[:, 3])
    return True, nis


@kernel(inline="always")
def _set_h_identity(cov: NDArray[np.float64], col: int) -> None:
    """H = [0 .. I(at col) .. 0] (3 x 15)."""
    H = cov[C_H]
    for a in range(3):
        for j in range(ERR_SIZE):
            H[a, j] = 0.0
        H[a, col + a] = 1.0


@kernel(inline="always")
def eskf_update_zero_velocity(
    nom: NDArray[np.float64], cov: NDArray[np.float64], r: float, gate: float, force: bool
) -> tuple[bool, float]:
    """Zero-velocity update: z = 0 = vel_w + noise (variance r, m^2/s^2). Returns (accepted, NIS)."""
    _set_h_identity(cov, X_VEL)
    return update3(nom, cov, -nom[N_VEL], -nom[N_VEL + 1], -nom[N_VEL + 2], r, r, r, gate, force)


@kernel(inline="always")
def eskf_update_state(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    x_col: int,
    n_col: int,
    vx: float,
    vy: float,
    vz: float,
    r: float,
    gate: float,
    force: bool,
) -> tuple[bool, float]:
    """A 3-vector of the state measured directly: the nominal's ``nom[n_col:n_col+3]`` (error-state
    columns ``x_col``) = (vx, vy, vz) + noise (variance r). Zero rate at rest: the gyro bias is the
    block-mean raw gyro (X_BG, N_BG); position hold: the position is the run's (X_POS, N_POS)."""
    _set_h_identity(cov, x_col)
    y0, y1, y2 = vx - nom[n_col], vy - nom[n_col + 1], vz - nom[n_col + 2]
    return update3(nom, cov, y0, y1, y2, r, r, r, gate, force)


@kernel(inline="always")
def eskf_update_gravity(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    fx: float,
    fy: float,
    fz: float,
    gravity: float,
    r: float,
    gate: float,
    force: bool,
) -> tuple[bool, float]:
    """Gravity direction: the raw specific force f_b = rot_wb^T (0, 0, g) + ba + noise (var r).

    H = [0, 0, rot_wb^T [g_w]x, 0, I] (roll, pitch and the accelerometer bias; not yaw).
    """
    qw, qx, qy, qz = nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_matrix(qw, qx, qy, qz)
    H = cov[C_H]
    for a in range(3):
        for j in range(ERR_SIZE):
            H[a, j] = 0.0
        H[a, X_BA + a] = 1.0
    # rot_wb^T [g]x: column 0 = g * (row 1 of rot_wb), column 1 = -g * (row 0), column 2 = 0
    H[0, X_ATT], H[1, X_ATT], H[2, X_ATT] = gravity * r10, gravity * r11, gravity * r12
    H[0, X_ATT + 1], H[1, X_ATT + 1], H[2, X_ATT + 1] = -gravity * r00, -gravity * r01, -gravity * r02
    # predicted: rot_wb^T (0, 0, g) + ba = g * (row 2 of rot_wb) + ba
    y0 = fx - (gravity * r20 + nom[N_BA])
    y1 = fy - (gravity * r21 + nom[N_BA + 1])
    y2 = fz - (gravity * r22 + nom[N_BA + 2])
    return update3(nom, cov, y0, y1, y2, r, r, r, gate, force)
