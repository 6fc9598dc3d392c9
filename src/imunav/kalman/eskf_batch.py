"""Numba epoch logic, batch loop and RTS backward pass of the error-state filter.

The per-sample maths is in :mod:`imunav.kalman.eskf_kernels`; this module composes it:
:func:`eskf_epoch_updates` (the gated rest / gravity updates on the block means at a covariance
epoch), :func:`eskf_kernel` (the batch loop, also the streaming entry point: state in, state out)
and :func:`eskf_rts_backward` (the smoother's backward pass over the stored epochs).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.frames import euler_to_quat
from imunav.kalman.eskf_aiding import eskf_flight_aiding, follow_vertical_bias
from imunav.kalman.eskf_kernels import (
    C_P,
    C_PHI,
    CAND_TURN,
    ERR_SIZE,
    FLIGHT_DRAG,
    N_AIRBORNE,
    N_AUX_REJECTED,
    N_BA,
    N_BG,
    N_BLOCK_ACCEL,
    N_BLOCK_GYRO,
    N_BLOCK_N,
    N_BLOCK_REST_N,
    N_BLOCK_T,
    N_BLOCK_TURN_N,
    N_BLOCK_VEL,
    N_DRAG_REJECTED_S,
    N_EPOCHS,
    N_GRAV_ACCEPTED,
    N_GRAV_REJECTED,
    N_HOLD_ACTIVE,
    N_HOLD_POS,
    N_HOVER_DEV_MPS2,
    N_LAST_NIS,
    N_POS,
    N_QUAT,
    N_REJECTED_S,
    N_REST_ACCEPTED,
    N_REST_FORCED,
    N_REST_REJECTED,
    N_REST_STATUS,
    N_SAMPLES,
    N_STARTED,
    N_STILL_REJECTED,
    N_TURN_ACCEPTED,
    N_VEL,
    P_ACCEL_PSD,
    P_ACCEL_REJECT,
    P_FORCE_AFTER_S,
    P_GATE_AUX,
    P_GATE_MOTION,
    P_GATE_REST,
    P_GRAV_FLOOR_VAR,
    P_GRAV_MOTION_VAR,
    P_GRAVITY,
    P_GYRO_PSD,
    P_HOLD_VAR,
    P_HOVER_FORCE,
    P_STILL_FLOOR_VAR,
    P_TURN_ARM,
    P_USE_DRAG,
    P_USE_HOLD,
    P_USE_MOTION_GRAVITY,
    P_USE_REST_GRAVITY,
    P_USE_STILL_TEST,
    P_USE_ZERO_RATE,
    P_ZERO_RATE_FLOOR_VAR,
    P_ZUPT_VAR,
    REST_ACCEPTED,
    REST_FORCED,
    REST_NONE,
    REST_PENDING,
    REST_REJECTED,
    REST_TURN,
    X_ATT,
    X_BA,
    X_BG,
    X_POS,
    X_VEL,
    eskf_predict,
    eskf_propagate_covariance,
    quat_exp,
    quat_mul,
    quat_to_euler,
)
from imunav.kalman.eskf_updates import (
    eskf_update_gravity,
    eskf_update_state,
    eskf_update_zero_velocity,
)
from imunav.kalman.gravity_motion import accel_accepted


@kernel(inline="always")
def eskf_epoch_updates(
    nom: NDArray[np.float64], cov: NDArray[np.float64], params: NDArray[np.float64]
) -> int:
    """The updates of one covariance epoch from the block (the samples since the last epoch).

    A block whose samples are all rest candidates is a rest candidate. It must first pass the
    stillness test (the zero-rate and gravity NIS, not applied, within the rest gate); then the
    zero-velocity update is gated (chi-square on the velocity innovation with the predicted
    covariance). Accepted:
    zero-rate (block-mean gyro = bias), gravity direction (block-mean specific force) and, when
    enabled, position hold follow, each gated by the auxiliary gate. Rejected: counted; a
    candidate run rejected continuously for ``rest_force_after_s`` is then accepted ungated
    (forced: the velocity gate only; a block that fails the stillness test is never forced), as
    PX4 EKF2 resets after a fusion timeout. A candidate block with a turn-in-place sample
    (CAND_TURN: the body yaws, its velocity is zero) is tested on gravity alone, gets the
    zero-velocity and gravity updates (no zero-rate, no position hold), their variances widened
    for an IMU up to ``turn_lever_arm_m`` off the axis; it is never forced, and when accepted its code
    is REST_TURN (aided, but not at rest: neither stationary nor a landing). A block with no still
    candidate (none, or only turn samples and not accepted) may use gravity aiding in motion when
    | |f| - reference | is within the acceleration rejection limit and the innovation passes the
    motion gate; the reference follows the vertical accelerometer bias while the tilt is known
    (:func:`imunav.kalman.eskf_aiding.follow_vertical_bias`). Returns the REST_* code of the block;
    resets the block.
    """
    n = nom[N_BLOCK_N]
    n_rest = nom[N_BLOCK_REST_N]
    block_t = nom[N_BLOCK_T]
    g = params[P_GRAVITY]
    status = REST_NONE
    inv_n = 1.0 / n if n > 0.0 else 0.0
    mgx, mgy, mgz = nom[N_BLOCK_GYRO] * inv_n, nom[N_BLOCK_GYRO + 1] * inv_n, nom[N_BLOCK_GYRO + 2] * inv_n
    mfx, mfy, mfz = nom[N_BLOCK_ACCEL] * inv_n, nom[N_BLOCK_ACCEL + 1] * inv_n, nom[N_BLOCK_ACCEL + 2] * inv_n
    n_turn = nom[N_BLOCK_TURN_N]
    turn = n_turn > 0.0  # turning in place: the rate is not the bias
    # a block with no still candidate may use gravity aiding in motion (a turn in place that is
    # not accepted too: before the turn detector it was such a block)
    motion_gravity = n > 0.0 and n_rest == n_turn
    if n > 0.0 and n_rest == n and block_t > 0.0:
        r_rate = params[P_GYRO_PSD] / block_t + params[P_ZERO_RATE_FLOOR_VAR]
        r_grav = params[P_ACCEL_PSD] / block_t + params[P_GRAV_FLOOR_VAR]
        r_zupt = params[P_ZUPT_VAR]
        if turn:  # the IMU off the turn's axis moves at |w| r and feels |w|^2 r
            wx, wy, wz = mgx - nom[N_BG], mgy - nom[N_BG + 1], mgz - nom[N_BG + 2]
            w2 = wx * wx + wy * wy + wz * wz
            arm = params[P_TURN_ARM]
            r_zupt += w2 * arm * arm
            r_grav += w2 * w2 * arm * arm
        still = True
        if params[P_USE_STILL_TEST] > 0.0:
            # the body is still only if its rate is the bias and its specific force is gravity
            # seen through the current attitude: a steady tilted acceleration (|f| = g, no jerk)
            # fails the second test. Gate -1: NIS only, nothing applied.
            nis_rate = 0.0
            if not turn:
                _ok, nis_rate = eskf_update_state(nom, cov, X_BG, N_BG, mgx, mgy, mgz, r_rate, -1.0, False)
            _ok, nis_grav = eskf_update_gravity(
                nom, cov, mfx, mfy, mfz, g, r_grav + params[P_STILL_FLOOR_VAR], -1.0, False
            )
            still = nis_rate <= params[P_GATE_REST] and nis_grav <= params[P_GATE_REST]
        # forcing overrules the velocity gate (the filter underestimated its drift; the other rest
        # updates of a forced block are forced too), never a candidate that is not still, nor a turn
        force = still and not turn and nom[N_REJECTED_S] >= params[P_FORCE_AFTER_S]
        if still:
            ok, nis = eskf_update_zero_velocity(nom, cov, r_zupt, params[P_GATE_REST], force)
        else:
            ok, nis = False, math.inf
            nom[N_STILL_REJECTED] += 1.0
        nom[N_LAST_NIS] = nis
        if ok:
            motion_gravity = False
            if turn:  # (never forced)
                status = REST_TURN
                nom[N_TURN_ACCEPTED] += 1.0
            elif nis > params[P_GATE_REST]:
                status = REST_FORCED
                nom[N_REST_FORCED] += 1.0
            else:
                status = REST_ACCEPTED
                nom[N_REST_ACCEPTED] += 1.0
            nom[N_REJECTED_S] = 0.0
            gate = params[P_GATE_AUX]
            if params[P_USE_ZERO_RATE] > 0.0 and not turn:
                ok2, _nis = eskf_update_state(nom, cov, X_BG, N_BG, mgx, mgy, mgz, r_rate, gate, force)
                if not ok2:
                    nom[N_AUX_REJECTED] += 1.0
            if params[P_USE_REST_GRAVITY] > 0.0:
                ok2, _nis = eskf_update_gravity(nom, cov, mfx, mfy, mfz, g, r_grav, gate, force)
                if not ok2:
                    nom[N_AUX_REJECTED] += 1.0
            if turn:  # off its axis the IMU circles: no position hold, and a turn ends one
                nom[N_HOLD_ACTIVE] = 0.0
            elif params[P_USE_HOLD] > 0.0:
                if nom[N_HOLD_ACTIVE] > 0.0:
                    ok2, _nis = eskf_update_state(
                        nom,
                        cov,
                        X_POS,
                        N_POS,
                        nom[N_HOLD_POS],
                        nom[N_HOLD_POS + 1],
                        nom[N_HOLD_POS + 2],
                        params[P_HOLD_VAR],
                        gate,
                        force,
                    )
                    if not ok2:
                        nom[N_AUX_REJECTED] += 1.0
                else:
                    nom[N_HOLD_ACTIVE] = 1.0
                    for i in range(3):
                        nom[N_HOLD_POS + i] = nom[N_POS + i]
        else:
            status = REST_REJECTED
            nom[N_REST_REJECTED] += 1.0
            # the forcing timer counts still blocks the velocity gate refused; one that is not
            # still interrupts the run (else a steady acceleration would arm it)
            nom[N_REJECTED_S] = nom[N_REJECTED_S] + block_t if still and not turn else 0.0
            nom[N_HOLD_ACTIVE] = 0.0
    else:
        nom[N_REJECTED_S] = 0.0
        nom[N_HOLD_ACTIVE] = 0.0
    # in the air with drag aiding, the horizontal specific force is drag, not a tilt of gravity
    drag_air = params[P_USE_DRAG] > 0.0 and nom[N_AIRBORNE] > 0.0
    # acceleration rejection against what the accelerometer read at rest, |g + b_u|, moved with
    # the vertical bias (follow_vertical_bias), not against |f - b_a| and g: the bias estimate
    # along the vertical wanders in flight (simulated 600 s flight, tilt RMSE median 1.34 deg
    # against |g + b_u|, 2.40 against |f - b_a| and g, 1.59 against |f| and g, measured with the
    # gravity-in-motion std of 0.5 m/s^2 of then)
    aid_motion = motion_gravity and params[P_USE_MOTION_GRAVITY] > 0.0 and not drag_air
    if aid_motion and accel_accepted(
        mfx, mfy, mfz, params[P_HOVER_FORCE], nom[N_HOVER_DEV_MPS2], params[P_ACCEL_REJECT]
    ):
        ok, _nis = eskf_update_gravity(
            nom, cov, mfx, mfy, mfz, g, params[P_GRAV_MOTION_VAR], params[P_GATE_MOTION], False
        )
        if ok:
            nom[N_GRAV_ACCEPTED] += 1.0
        else:
            nom[N_GRAV_REJECTED] += 1.0
    if n > 0.0:
        follow_vertical_bias(nom, cov, params, mfx, mfy, mfz, block_t)
        mvx, mvy, mvz = nom[N_BLOCK_VEL] * inv_n, nom[N_BLOCK_VEL + 1] * inv_n, nom[N_BLOCK_VEL + 2] * inv_n
        rest_applied = status in (REST_ACCEPTED, REST_FORCED)
        eskf_flight_aiding(
            nom, cov, params, rest_applied, (mgx, mgy, mgz), (mfx, mfy, mfz), (mvx, mvy, mvz), block_t
        )
    nom[N_REST_STATUS] = float(status)
    nom[N_BLOCK_N] = 0.0
    nom[N_BLOCK_REST_N] = 0.0
    nom[N_BLOCK_TURN_N] = 0.0
    nom[N_BLOCK_T] = 0.0
    for i in range(3):
        nom[N_BLOCK_GYRO + i] = 0.0
        nom[N_BLOCK_ACCEL + i] = 0.0
        nom[N_BLOCK_VEL + i] = 0.0
    return status


@kernel(inline="always")
def _quat_log_delta(
    aw: float, ax: float, ay: float, az: float, bw: float, bx: float, by: float, bz: float
) -> tuple[float, float, float]:
    """Rotation vector v with q_a = Exp(v) q_b (world-frame difference of two attitudes)."""
    dw, dx, dy, dz = quat_mul(aw, ax, ay, az, bw, -bx, -by, -bz)
    if dw < 0.0:
        dw, dx, dy, dz = -dw, -dx, -dy, -dz
    s = math.sqrt(dx * dx + dy * dy + dz * dz)
    if s < 1e-12:
        return 2.0 * dx, 2.0 * dy, 2.0 * dz
    k = 2.0 * math.atan2(s, dw) / s
    return k * dx, k * dy, k * dz


@kernel
def eskf_kernel(
    t_s: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    rest_candidate: NDArray[np.int8],
    params: NDArray[np.float64],
    nom: NDArray[np.float64],
    cov: NDArray[np.float64],
    pos_out: NDArray[np.float64],
    vel_out: NDArray[np.float64],
    euler_out: NDArray[np.float64],
    gyro_bias_out: NDArray[np.float64],
    accel_bias_out: NDArray[np.float64],
    pos_std_out: NDArray[np.float64],
    vel_std_out: NDArray[np.float64],
    rest_flag_out: NDArray[np.int8],
    store_k: NDArray[np.int64],
    store_phi: NDArray[np.float64],
    store_pp: NDArray[np.float64],
    store_pf: NDArray[np.float64],
    store_dx: NDArray[np.float64],
) -> None:
    """Run the filter over samples (raw readings), updating ``nom`` / ``cov`` in place.

    ``rest_candidate[k]``: CAND_NONE, CAND_STILL or CAND_TURN (eskf_kernels).
    Per sample k the outputs hold the state after sample k (and after the epoch's updates when
    k closes a covariance epoch). ``pos_std_out`` / ``vel_std_out`` are the per-axis sqrt of the
    diagonal of P at the last epoch. ``rest_flag_out[k]``: 0 not a candidate; for a candidate,
    the decision of the last rest block of its run (1 accepted, 2 rejected, 3 forced, 6 a turn in
    place accepted) or 4 while none has been made yet; 5 not a candidate, in the air, its last
    drag update accepted. The
    ``store_*`` arrays (length 0: not stored) receive, per epoch e
    (e = 0 the initial state), the sample index, Phi since the previous epoch, P before and after
    the updates and the total injected correction (15,) — what the RTS smoother needs.
    """
    n = t_s.shape[0]
    capacity = store_k.shape[0]
    p0 = np.empty(16)  # nominal (pos, vel, quat, bg, ba) before an epoch's updates
    drag = params[P_USE_DRAG] > 0.0
    std = np.empty(6)  # sqrt of P's position and velocity diagonal: it changes at epochs only
    for i in range(6):
        std[i] = math.sqrt(max(cov[C_P, X_POS + i, X_POS + i], 0.0))
    for k in range(n):
        code = rest_candidate[k]
        cand = code != 0
        if code == CAND_TURN:
            nom[N_BLOCK_TURN_N] += 1.0
        first = nom[N_STARTED] == 0.0
        due = eskf_predict(
            nom,
            cov,
            params,
            t_s[k],
            gyro_b[k, 0],
            gyro_b[k, 1],
            gyro_b[k, 2],
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
            cand,
        )
        if first and capacity > 0:
            store_k[0] = int(nom[N_SAMPLES]) - 1
            for i in range(ERR_SIZE):
                store_dx[0, i] = 0.0
                for j in range(ERR_SIZE):
                    store_phi[0, i, j] = 1.0 if i == j else 0.0
                    store_pp[0, i, j] = cov[C_P, i, j]
                    store_pf[0, i, j] = cov[C_P, i, j]
        status = int(nom[N_REST_STATUS])
        if due:
            e = int(nom[N_EPOCHS]) + 1
            store = e < capacity
            if store:
                for i in range(ERR_SIZE):
                    for j in range(ERR_SIZE):
                        store_phi[e, i, j] = cov[C_PHI, i, j]
            eskf_propagate_covariance(nom, cov)
            if store:
                for i in range(ERR_SIZE):
                    for j in range(ERR_SIZE):
                        store_pp[e, i, j] = cov[C_P, i, j]
                for i in range(16):
                    p0[i] = nom[N_POS + i]
            status = eskf_epoch_updates(nom, cov, params)
            for i in range(6):
                std[i] = math.sqrt(max(cov[C_P, X_POS + i, X_POS + i], 0.0))
            if store:
                store_k[e] = int(nom[N_SAMPLES]) - 1
                for i in range(ERR_SIZE):
                    for j in range(ERR_SIZE):
                        store_pf[e, i, j] = cov[C_P, i, j]
                for i in range(3):
                    store_dx[e, X_POS + i] = nom[N_POS + i] - p0[i]
                    store_dx[e, X_VEL + i] = nom[N_VEL + i] - p0[3 + i]
                    store_dx[e, X_BG + i] = nom[N_BG + i] - p0[10 + i]
                    store_dx[e, X_BA + i] = nom[N_BA + i] - p0[13 + i]
                d0, d1, d2 = _quat_log_delta(
                    nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3], p0[6], p0[7], p0[8], p0[9]
                )
                store_dx[e, X_ATT], store_dx[e, X_ATT + 1], store_dx[e, X_ATT + 2] = d0, d1, d2
        if not cand:
            # in the air, aided while the last drag epoch was accepted (or forced)
            aided = drag and nom[N_AIRBORNE] > 0.0 and nom[N_DRAG_REJECTED_S] == 0.0
            rest_flag_out[k] = FLIGHT_DRAG if aided else REST_NONE
        elif status == REST_NONE:
            rest_flag_out[k] = REST_PENDING
        else:
            rest_flag_out[k] = status
        roll, pitch, yaw = quat_to_euler(nom[N_QUAT], nom[N_QUAT + 1], nom[N_QUAT + 2], nom[N_QUAT + 3])
        euler_out[k, 0], euler_out[k, 1], euler_out[k, 2] = roll, pitch, yaw
        for i in range(3):
            pos_out[k, i] = nom[N_POS + i]
            vel_out[k, i] = nom[N_VEL + i]
            gyro_bias_out[k, i] = nom[N_BG + i]
            accel_bias_out[k, i] = nom[N_BA + i]
            pos_std_out[k, i] = std[i]
            vel_std_out[k, i] = std[3 + i]


@kernel
def eskf_rts_backward(
    store_phi: NDArray[np.float64],
    store_pp: NDArray[np.float64],
    store_pf: NDArray[np.float64],
    store_dx: NDArray[np.float64],
    m: int,
    corr_out: NDArray[np.float64],
    std_out: NDArray[np.float64],
) -> None:
    """Rauch-Tung-Striebel backward pass over m stored epochs in error-state form.

    With C_e = P_f,e Phi_{e+1}^T P_p,{e+1}^-1, the smoothed correction of the filtered nominal at
    epoch e is ``corr_e = C_e (corr_{e+1} + dx_{e+1})`` (dx: the correction the filter injected
    at e+1; corr of the last epoch is 0) and ``P_s,e = P_f,e + C_e (P_s,{e+1} - P_p,{e+1}) C_e^T``.
    Writes corr_out (m, 15) and std_out (m, 15) = sqrt(diag P_s).
    """
    ps = store_pf[m - 1].copy()
    for i in range(ERR_SIZE):
        corr_out[m - 1, i] = 0.0
        std_out[m - 1, i] = math.sqrt(max(ps[i, i], 0.0))
    for e in range(m - 2, -1, -1):
        pf = store_pf[e]
        pp = np.ascontiguousarray(store_pp[e + 1])
        phi = store_phi[e + 1]
        # C^T = P_p^-1 Phi P_f (both P symmetric)
        ct = np.linalg.solve(pp, phi @ pf)
        c = ct.T
        d = corr_out[e + 1] + store_dx[e + 1]
        corr_out[e] = c @ d
        ps = pf + c @ (ps - pp) @ ct
        ps = 0.5 * (ps + ps.T)
        for i in range(ERR_SIZE):
            std_out[e, i] = math.sqrt(max(ps[i, i], 0.0))


@kernel
def eskf_rts_apply(
    t_s: NDArray[np.float64],
    ks: NDArray[np.int64],
    corr: NDArray[np.float64],
    std: NDArray[np.float64],
    store_dx: NDArray[np.float64],
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gyro_bias: NDArray[np.float64],
    accel_bias: NDArray[np.float64],
    pos_std: NDArray[np.float64],
    vel_std: NDArray[np.float64],
) -> None:
    """The filtered per-sample outputs -> smoothed, in place, from the m epochs' corrections.

    Sample k lies after epoch e (the last with ``ks[e] <= k``; 0 before the first); between e and
    e+1 the correction is interpolated linearly in time from ``corr_e`` to ``corr_{e+1} + dx_{e+1}``
    (the prediction just before epoch e+1), the std from ``std_e`` to ``std_{e+1}``; at an epoch and
    after the last one, they are the epoch's. Applied as p + dp, v + dv, Exp(dtheta_w) rot_wb,
    biases + dbias.
    """
    m = ks.shape[0]
    c = np.empty(ERR_SIZE)
    e = 0
    for k in range(t_s.shape[0]):
        while e + 1 < m and ks[e + 1] <= k:
            e += 1
        nx = min(e + 1, m - 1)
        t_e = t_s[ks[e]]
        t_n = t_s[ks[nx]]
        frac = 0.0
        if not (ks[e] == k or e == m - 1):
            frac = (t_s[k] - t_e) / (t_n - t_e if t_n > t_e else 1.0)
        for i in range(ERR_SIZE):
            c[i] = (1.0 - frac) * corr[e, i] + frac * (corr[nx, i] + store_dx[nx, i])
        for i in range(3):
            pos[k, i] += c[X_POS + i]
            vel[k, i] += c[X_VEL + i]
            gyro_bias[k, i] += c[X_BG + i]
            accel_bias[k, i] += c[X_BA + i]
            pos_std[k, i] = (1.0 - frac) * std[e, X_POS + i] + frac * std[nx, X_POS + i]
            vel_std[k, i] = (1.0 - frac) * std[e, X_VEL + i] + frac * std[nx, X_VEL + i]
        qw, qx, qy, qz = euler_to_quat(euler[k, 0], euler[k, 1], euler[k, 2])
        dw, dx, dy, dz = quat_exp(c[X_ATT], c[X_ATT + 1], c[X_ATT + 2])
        qw, qx, qy, qz = quat_mul(dw, dx, dy, dz, qw, qx, qy, qz)
        euler[k, 0], euler[k, 1], euler[k, 2] = quat_to_euler(qw, qx, qy, qz)
