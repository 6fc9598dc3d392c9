"""Numba aiding of a flying multirotor in the error-state filter: drag, vertical prior, hover reference.

Rotor drag (model and frames: :mod:`imunav.drag`). At a covariance epoch in flight, from the block
means of the raw gyro ``mg``, specific force ``mf`` and the nominal velocity ``mv_w``::

    omega = mg - bg,  alpha = (omega - omega_prev) / block_t           (causal)
    f_cm_b = mf - ba - (alpha x r + omega x (omega x r))
    v_cm_b = rot_wb^T mv_w - omega x r
    z = rot_rb f_cm_b (x, y rows),  h = -mu * (rot_rb v_cm_b) (x, y rows),  y = z - h

    z is a measurement of the raw specific force, so h also holds + u_a . ba; H (row a, rotor
    axis u_a in the IMU frame, w_a = rot_wb u_a):
        dv: -mu_a w_a,   dtheta: -mu_a (w_a x mv_w),   dba: u_a

(the attitude error is a world-frame rotation, ``rot_wb_true = Exp(dtheta) rot_wb``, so
``rot_wb_true^T v = rot_wb^T (v + [v]x dtheta)``). The update is chi-square gated (2 dof); its
gain is kept off the vertical position and velocity and off the accelerometer bias along the
thrust axis (drag says nothing about them: letting the update move them through correlations of
P made the vertical error worse in our EuRoC prototype), with the Joseph form of the covariance
update, which is right for any gain (:func:`imunav.kalman.eskf_updates.update3`, 2 rows). A drag
run rejected for ``rest_force_after_s`` is accepted
once (the filter underestimated its drift), as the rest updates are.

Vertical-speed prior (``--vertical-prior SIGMA``): in flight, vel_z = 0 with variance
``SIGMA^2 * (1 s / block_t)`` per epoch: one independent look of std SIGMA per second, whatever
the covariance period (an indoor flight's height changes slowly on average).

Flight phase: ``N_AIRBORNE`` is set once the blocks have been other than accepted rest for
``P_GROUND_SWITCH_S`` in a row (take-off: the rotor vibration and the motion keep the rest
detector off), and cleared after that long of accepted rest (landed). On the ground the rest
updates hold; the drag model is invalid there (a tilted ground would read as velocity).

Gravity aiding in motion: its acceleration rejection's reference follows the accelerometer bias
along the vertical (:func:`follow_vertical_bias`), so a warming accelerometer does not end it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel
from imunav.kalman.eskf_kernels import (
    C_H,
    C_P,
    ERR_SIZE,
    N_AIRBORNE,
    N_BA,
    N_BG,
    N_DRAG_ACCEPTED,
    N_DRAG_REJECTED,
    N_DRAG_REJECTED_S,
    N_HOVER_DEV_MPS2,
    N_LANDINGS,
    N_MOTION_S,
    N_PREV_RATE,
    N_QUAT,
    N_REST_RUN_S,
    N_TAKEOFFS,
    N_VEL,
    N_VERT_UPDATES,
    P_ACCEL_PSD,
    P_DRAG_ARM,
    P_DRAG_MU,
    P_DRAG_ROT,
    P_DRAG_VAR,
    P_FORCE_AFTER_S,
    P_GATE_DRAG,
    P_GROUND_SWITCH_S,
    P_HOVER_FORCE,
    P_HOVER_TAU_S,
    P_HOVER_TILT_VAR,
    P_USE_DRAG,
    P_VERT_VAR,
    X_ATT,
    X_BA,
    X_VEL,
    quat_to_matrix,
)
from imunav.kalman.eskf_updates import update3
from imunav.kalman.gravity_motion import follow_hover


@kernel(inline="always")
def eskf_update_drag(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    params: NDArray[np.float64],
    mg: tuple[float, float, float],
    mf: tuple[float, float, float],
    mv: tuple[float, float, float],
    block_t: float,
    force: bool,
) -> tuple[bool, float]:
    """The rotor-drag update from block means (raw gyro ``mg``, raw specific force ``mf``, nominal
    velocity ``mv``); also stores this block's rate for the next angular acceleration."""
    wx, wy, wz = mg[0] - nom[N_BG], mg[1] - nom[N_BG + 1], mg[2] - nom[N_BG + 2]
    ax = fdiv(wx - nom[N_PREV_RATE], block_t)
    ay = fdiv(wy - nom[N_PREV_RATE + 1], block_t)
    az = fdiv(wz - nom[N_PREV_RATE + 2], block_t)
    rx, ry, rz = params[P_DRAG_ARM], params[P_DRAG_ARM + 1], params[P_DRAG_ARM + 2]
    # omega x r, then alpha x r + omega x (omega x r)
    cx, cy, cz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
    lx = ay * rz - az * ry + (wy * cz - wz * cy)
    ly = az * rx - ax * rz + (wz * cx - wx * cz)
    lz = ax * ry - ay * rx + (wx * cy - wy * cx)
    fx = mf[0] - nom[N_BA] - lx
    fy = mf[1] - nom[N_BA + 1] - ly
    fz = mf[2] - nom[N_BA + 2] - lz
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_to_matrix(
        nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3]
    )
    vbx = r00 * mv[0] + r10 * mv[1] + r20 * mv[2] - cx
    vby = r01 * mv[0] + r11 * mv[1] + r21 * mv[2] - cy
    vbz = r02 * mv[0] + r12 * mv[1] + r22 * mv[2] - cz
    H = cov[C_H]
    y = np.empty(2)
    for a in range(2):
        o = P_DRAG_ROT + 3 * a
        ux, uy, uz = params[o], params[o + 1], params[o + 2]
        mu = params[P_DRAG_MU + a]
        y[a] = ux * fx + uy * fy + uz * fz + mu * (ux * vbx + uy * vby + uz * vbz)
        # the rotor axis in the world frame
        qx = r00 * ux + r01 * uy + r02 * uz
        qy = r10 * ux + r11 * uy + r12 * uz
        qz = r20 * ux + r21 * uy + r22 * uz
        for j in range(ERR_SIZE):
            H[a, j] = 0.0
        H[a, X_VEL], H[a, X_VEL + 1], H[a, X_VEL + 2] = -mu * qx, -mu * qy, -mu * qz
        # -mu (w x v)
        H[a, X_ATT] = -mu * (qy * mv[2] - qz * mv[1])
        H[a, X_ATT + 1] = -mu * (qz * mv[0] - qx * mv[2])
        H[a, X_ATT + 2] = -mu * (qx * mv[1] - qy * mv[0])
        H[a, X_BA], H[a, X_BA + 1], H[a, X_BA + 2] = ux, uy, uz
    for j in range(ERR_SIZE):
        H[2, j] = 0.0
    nom[N_PREV_RATE], nom[N_PREV_RATE + 1], nom[N_PREV_RATE + 2] = wx, wy, wz
    r = params[P_DRAG_VAR] + fdiv(params[P_ACCEL_PSD], block_t)
    tx, ty, tz = params[P_DRAG_ROT + 6], params[P_DRAG_ROT + 7], params[P_DRAG_ROT + 8]
    return update3(nom, cov, y[0], y[1], 0.0, r, r, 1.0, params[P_GATE_DRAG], force, True, tx, ty, tz)


@kernel(inline="always")
def eskf_update_vertical(
    nom: NDArray[np.float64], cov: NDArray[np.float64], var: float
) -> tuple[bool, float]:
    """Vertical-speed prior: 0 = vel_z + noise (variance ``var``), ungated."""
    H = cov[C_H]
    for a in range(3):
        for j in range(ERR_SIZE):
            H[a, j] = 0.0
    H[0, X_VEL + 2] = 1.0
    return update3(nom, cov, -nom[N_VEL + 2], 0.0, 0.0, var, 1.0, 1.0, np.inf, True)


@kernel(inline="always")
def eskf_flight_aiding(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    params: NDArray[np.float64],
    rest_applied: bool,
    mg: tuple[float, float, float],
    mf: tuple[float, float, float],
    mv: tuple[float, float, float],
    block_t: float,
) -> bool:
    """Flight phase and, in the air, the drag and vertical-speed updates of one epoch.

    ``rest_applied``: the block's rest updates were applied (accepted or forced). Returns True
    when airborne (after this block's phase change)."""
    switch_s = params[P_GROUND_SWITCH_S]
    if rest_applied:
        nom[N_REST_RUN_S] += block_t
        nom[N_MOTION_S] = 0.0
    else:
        nom[N_MOTION_S] += block_t
        nom[N_REST_RUN_S] = 0.0
    if nom[N_AIRBORNE] == 0.0 and nom[N_MOTION_S] >= switch_s:
        nom[N_AIRBORNE] = 1.0
        nom[N_TAKEOFFS] += 1.0
    elif nom[N_AIRBORNE] > 0.0 and nom[N_REST_RUN_S] >= switch_s:
        nom[N_AIRBORNE] = 0.0
        nom[N_LANDINGS] += 1.0
    airborne = nom[N_AIRBORNE] > 0.0
    if params[P_USE_DRAG] > 0.0:
        if airborne and not rest_applied and block_t > 0.0:
            force = nom[N_DRAG_REJECTED_S] >= params[P_FORCE_AFTER_S]
            ok, _nis = eskf_update_drag(nom, cov, params, mg, mf, mv, block_t, force)
            if ok:
                nom[N_DRAG_ACCEPTED] += 1.0
                nom[N_DRAG_REJECTED_S] = 0.0
            else:
                nom[N_DRAG_REJECTED] += 1.0
                nom[N_DRAG_REJECTED_S] += block_t
        else:  # the rate for the next angular acceleration
            nom[N_PREV_RATE] = mg[0] - nom[N_BG]
            nom[N_PREV_RATE + 1] = mg[1] - nom[N_BG + 1]
            nom[N_PREV_RATE + 2] = mg[2] - nom[N_BG + 2]
            nom[N_DRAG_REJECTED_S] = 0.0
    if params[P_VERT_VAR] > 0.0 and airborne and not rest_applied and block_t > 0.0:
        eskf_update_vertical(nom, cov, fdiv(params[P_VERT_VAR], block_t))
        nom[N_VERT_UPDATES] += 1.0
    return bool(airborne)


@kernel(inline="always")
def follow_vertical_bias(
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    params: NDArray[np.float64],
    mfx: float,
    mfy: float,
    mfz: float,
    block_t: float,
) -> None:
    """Move the acceleration rejection's reference with the accelerometer bias along the vertical.

    :func:`imunav.kalman.gravity_motion.follow_hover` on the block-mean f rotated to the world
    (time constant ``P_HOVER_TAU_S``), while P's horizontal attitude variance is at most
    ``P_HOVER_TILT_VAR``.
    """
    _r0, _r1, _r2, _r3, _r4, _r5, r20, r21, r22 = quat_to_matrix(
        nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3]
    )
    nom[N_HOVER_DEV_MPS2] = follow_hover(
        nom[N_HOVER_DEV_MPS2],
        r20 * mfx + r21 * mfy + r22 * mfz,  # row z of rot_wb times the block-mean f
        params[P_HOVER_FORCE],
        block_t,
        params[P_HOVER_TAU_S],
        cov[C_P, X_ATT, X_ATT] + cov[C_P, X_ATT + 1, X_ATT + 1],
        params[P_HOVER_TILT_VAR],
    )
