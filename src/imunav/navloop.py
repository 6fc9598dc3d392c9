"""The per-sample loop: one body (:func:`_sample`) that calls every stage's step, and its kernels.

``offline_kernel`` (pass B of :func:`imunav.pipeline.navigate`), ``causal_kernel`` (causal
navigation over a chunk) and ``causal_one`` (one sample, for the streaming Navigator) all run the
same body; the buffer layout and the method token are :mod:`imunav.navbuffer`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel
from imunav.bias import knot_bias
from imunav.frames import level_roll_pitch
from imunav.kalman.kernels import (
    A_BIAS,
    A_POS,
    A_VEL,
    AP_BETA,
    AP_RPOS,
    AP_RZUPT,
    G_ANGLE,
    G_BIAS,
    G_STARTED,
    G_T,
    GP_TILT,
    accel_step,
    gyro_step,
)
from imunav.navbuffer import (
    B_AP,
    B_AS,
    B_DP,
    B_DS,
    B_GP,
    B_GS,
    B_LP,
    B_LS,
    B_NAV,
    B_SD,
    B_VP,
    B_VS,
    B_ZAP,
    B_ZAS,
    B_ZGP,
    B_ZGS,
    N_CALHI,
    N_DB_TH,
    N_DBP,
    N_DBSTARTED,
    N_DBT,
    N_DBV,
    N_GRAV,
    N_LITERAL_ACCEL,
    N_MINLEN,
    N_MU0,
    N_OUT,
    N_RUN,
    N_TN,
    N_TS,
    N_VOUT,
    motion_switch,
    offsets,
    switches,
)
from imunav.runs import onset_step
from imunav.stationary import DS_K, detect_step
from imunav.strapdown import (
    SD_POS,
    SD_VEL,
    lowpass_step,
    midpoint_force,
    strapdown_euler,
    strapdown_step,
    world_accel_euler,
)
from imunav.validity import validity_step
from imunav.zvc import alg2_step, deadband

# ---- the loop body ------------------------------------------------------------------------------


@kernel(inline="always")
def _sample(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    o: tuple[int, ...],
    t: float,
    p: float,
    q: float,
    r: float,
    f0: float,
    f1: float,
    f2: float,
    still: bool,
    tilt_roll: float,
    tilt_pitch: float,
) -> tuple[float, ...]:
    """All stages for one sample; returns pos (3), vel (3), euler (3), the filters' inputs (6).

    ``(p, q, r)``: body rate with the gyro bias (mu_0 or its trend) removed; ``(f0, f1, f2)``:
    specific force; ``still``: at rest by the detector; ``tilt_*``: gravity's roll and pitch in
    the current stationary run. The inputs returned are the rate and world acceleration the
    filters (or the integrator) used, before their own bias states.

    Every switch and parameter of this body is read into a local first, unconditionally (the
    gyro filters read theirs inside ``gyro_step``, under the compile-time ``kalman``): an array read only
    on some paths (``still and buf[on + ...]``) keeps numba from pruning the reference counting of
    every array inlined here, which costs two atomic operations per array per sample.
    """
    on, ogp, ogs, oap, oas, osd = o[B_NAV], o[B_GP], o[B_GS], o[B_AP], o[B_AS], o[B_SD]
    olp, ols, ozgp, ozgs, ozap, ozas = o[B_LP], o[B_LS], o[B_ZGP], o[B_ZGS], o[B_ZAP], o[B_ZAS]
    kalman, lowpass, literal, zvc = switches(token)
    deadband_on = literal
    zero_vel = zvc and not literal
    upd = still and zvc
    gravity = buf[on + N_GRAV]
    th = buf[on + N_DB_TH]
    beta = buf[oap + AP_BETA]
    ra0 = buf[oap + AP_RPOS]
    ra1 = buf[oap + AP_RPOS + 1]
    ra2 = buf[oap + AP_RPOS + 2]
    rz = buf[oap + AP_RZUPT]
    if lowpass:  # the paper's low-pass baseline (§3.3)
        p, q, r, f0, f1, f2 = lowpass_step(buf, olp, buf, ols, p, q, r, f0, f1, f2)
    if literal:  # paper Alg. 2 as printed, on the rates
        p, q, r = alg2_step(buf, ozgp, buf, ozgs, p, q, r)
    if kalman:
        started = buf[ogs + G_STARTED] > 0.0
        t_prev = buf[ogs + G_T]
        # paper eq. (4)-(7): attitude
        sr, cr, sp, cp, sy, cy = gyro_step(
            buf, ogs, buf, ogp, t, p, q, r, f0, f1, f2, upd, tilt_roll, tilt_pitch, motion_switch(token)
        )
        # (read unconditionally: an array's last use on every path at one place lets numba prune
        # the reference counting of the inlined arguments)
        b0 = buf[ogs + G_BIAS]
        b1 = buf[ogs + G_BIAS + 1]
        b2 = buf[ogs + G_BIAS + 2]
        e0 = buf[ogs + G_ANGLE]
        e1 = buf[ogs + G_ANGLE + 1]
        e2 = buf[ogs + G_ANGLE + 2]
        if started:  # rot_wb(euler_{k-1}) exp((rate_k - bias_k) dt_k / 2)
            f0, f1, f2 = midpoint_force(0.5 * (t - t_prev), p - b0, q - b1, r - b2, f0, f1, f2)
        else:  # the first sample uses its own attitude
            sr, cr, sp, cp = math.sin(e0), math.cos(e0), math.sin(e1), math.cos(e1)
            sy, cy = math.sin(e2), math.cos(e2)
        # paper eq. (1), (3): a_w = rot_wb f_b - [0, 0, g]
        u0, u1, u2 = world_accel_euler(sr, cr, sp, cp, sy, cy, f0, f1, f2, gravity)
        if literal and buf[on + N_LITERAL_ACCEL] > 0.0:  # Alg. 2 as printed, on the world acceleration
            u0, u1, u2 = alg2_step(buf, ozap, buf, ozas, u0, u1, u2)
        # paper eq. (8)-(11): position, velocity
        accel_step(buf, oas, t, u0, u1, u2, upd, beta, ra0, ra1, ra2, rz)
        x0 = buf[oas + A_POS]
        x1 = buf[oas + A_POS + 1]
        x2 = buf[oas + A_POS + 2]
        v0 = buf[oas + A_VEL]
        v1 = buf[oas + A_VEL + 1]
        v2 = buf[oas + A_VEL + 2]
    else:  # raw, lpf: calibrated strapdown integration
        u0, u1, u2 = strapdown_step(buf, osd, t, p, q, r, f0, f1, f2, gravity)
        e0, e1, e2 = strapdown_euler(buf, osd)
        x0 = buf[osd + SD_POS]
        x1 = buf[osd + SD_POS + 1]
        x2 = buf[osd + SD_POS + 2]
        v0 = buf[osd + SD_VEL]
        v1 = buf[osd + SD_VEL + 1]
        v2 = buf[osd + SD_VEL + 2]
    if deadband_on:  # Alg. 2 lines 7-8 on velocity, position by the trapezoid rule
        # (literal mode only: a compile-time branch, so reading buf here keeps the pruning)
        db_v0, db_v1, db_v2 = buf[on + N_DBV], buf[on + N_DBV + 1], buf[on + N_DBV + 2]
        db_x0, db_x1, db_x2 = buf[on + N_DBP], buf[on + N_DBP + 1], buf[on + N_DBP + 2]
        db_t = buf[on + N_DBT]
        db_started = buf[on + N_DBSTARTED] > 0.0
        v0, v1, v2 = deadband(v0, th), deadband(v1, th), deadband(v2, th)
        x0 = x1 = x2 = 0.0
        if db_started:
            h = 0.5 * (t - db_t)
            x0 = db_x0 + h * (v0 + db_v0)
            x1 = db_x1 + h * (v1 + db_v1)
            x2 = db_x2 + h * (v2 + db_v2)
        buf[on + N_DBSTARTED] = 1.0
        buf[on + N_DBT] = t
        buf[on + N_DBV], buf[on + N_DBV + 1], buf[on + N_DBV + 2] = v0, v1, v2
        buf[on + N_DBP], buf[on + N_DBP + 1], buf[on + N_DBP + 2] = x0, x1, x2
    elif still and zero_vel:  # ZVC: the velocity at rest is zero (§2.3)
        v0 = v1 = v2 = 0.0
    return x0, x1, x2, v0, v1, v2, e0, e1, e2, p, q, r, u0, u1, u2


@kernel(inline="always")
def _bias_states(
    token: NDArray[np.float64], buf: NDArray[np.float64], ogs: int, oas: int
) -> tuple[float, float, float, float, float, float]:
    """The gyro (body) and accelerometer (world) bias states of the filters (zero without them)."""
    kf = 1.0 if switches(token)[0] else 0.0
    return (
        kf * buf[ogs + G_BIAS],
        kf * buf[ogs + G_BIAS + 1],
        kf * buf[ogs + G_BIAS + 2],
        kf * buf[oas + A_BIAS],
        kf * buf[oas + A_BIAS + 1],
        kf * buf[oas + A_BIAS + 2],
    )


@kernel(inline="always")
def _causal_sample(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    o: tuple[int, ...],
    t: float,
    g0: float,
    g1: float,
    g2: float,
    f0: float,
    f1: float,
    f2: float,
) -> tuple[bool, tuple[float, ...]]:
    """Detector step, onset rule, tilt of the run so far, then :func:`_sample`: (still, its outputs)."""
    on, odp, ods, ogp = o[B_NAV], o[B_DP], o[B_DS], o[B_GP]
    in_static = buf[ods + DS_K] < buf[on + N_CALHI]
    tilt_on = switches(token)[3] & (buf[ogp + GP_TILT] > 0.0)
    min_len = buf[on + N_MINLEN]
    run = buf[on + N_RUN]
    ts0 = buf[on + N_TS]
    ts1 = buf[on + N_TS + 1]
    ts2 = buf[on + N_TS + 2]
    tn = buf[on + N_TN]
    mu0 = buf[on + N_MU0]
    mu1 = buf[on + N_MU0 + 1]
    mu2 = buf[on + N_MU0 + 2]
    raw = detect_step(token, buf, odp, buf, ods, g0, g1, g2, f0, f1, f2)
    run, still = onset_step(run, in_static, raw, min_len)
    tilt_roll = 0.0
    tilt_pitch = 0.0
    # the mean specific force of the stationary run so far (the gravity direction at rest)
    if still:
        if tn == 0.0:
            ts0 = ts1 = ts2 = 0.0
        ts0 += f0
        ts1 += f1
        ts2 += f2
        tn += 1.0
    else:
        tn = 0.0
    if still and tilt_on:
        tilt_roll, tilt_pitch = level_roll_pitch(fdiv(ts0, tn), fdiv(ts1, tn), fdiv(ts2, tn))
    buf[on + N_RUN] = run
    buf[on + N_TS] = ts0
    buf[on + N_TS + 1] = ts1
    buf[on + N_TS + 2] = ts2
    buf[on + N_TN] = tn
    out = _sample(
        token,
        buf,
        o,
        t,
        g0 - mu0,
        g1 - mu1,
        g2 - mu2,
        f0,
        f1,
        f2,
        still,
        tilt_roll,
        tilt_pitch,
    )
    return still, out


@kernel(inline="always")
def _store(
    k: int,
    out: tuple[float, ...],
    b0: float,
    b1: float,
    b2: float,
    biases: tuple[float, float, float, float, float, float],
    validity: tuple[float, float, float],
    pos_w: NDArray[np.float64],
    vel_w: NDArray[np.float64],
    euler_rad: NDArray[np.float64],
    gyro_bias_b: NDArray[np.float64],
    accel_bias_w: NDArray[np.float64],
    inputs: NDArray[np.float64],
    unaided_s: NDArray[np.float64],
    pos_std_w: NDArray[np.float64],
) -> None:
    """Write one sample's outputs; ``inputs`` (n, 12: filter inputs, then bias states) when it has rows.

    ``validity``: (unaided_s, horizontal and vertical position std) of :func:`validity_step`.
    """
    pos_w[k, 0], pos_w[k, 1], pos_w[k, 2] = out[0], out[1], out[2]
    vel_w[k, 0], vel_w[k, 1], vel_w[k, 2] = out[3], out[4], out[5]
    euler_rad[k, 0], euler_rad[k, 1], euler_rad[k, 2] = out[6], out[7], out[8]
    gyro_bias_b[k, 0], gyro_bias_b[k, 1], gyro_bias_b[k, 2] = b0 + biases[0], b1 + biases[1], b2 + biases[2]
    accel_bias_w[k, 0], accel_bias_w[k, 1], accel_bias_w[k, 2] = biases[3], biases[4], biases[5]
    unaided_s[k] = validity[0]
    pos_std_w[k, 0], pos_std_w[k, 1], pos_std_w[k, 2] = validity[1], validity[1], validity[2]
    if inputs.shape[0] > 0:  # (its own array: a conditional use does not stop the pruning)
        inputs[k, 0], inputs[k, 1], inputs[k, 2] = out[9], out[10], out[11]
        inputs[k, 3], inputs[k, 4], inputs[k, 5] = out[12], out[13], out[14]
        inputs[k, 6], inputs[k, 7], inputs[k, 8] = biases[0], biases[1], biases[2]
        inputs[k, 9], inputs[k, 10], inputs[k, 11] = biases[3], biases[4], biases[5]


@kernel
def offline_kernel(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    t_s: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    still_mask: NDArray[np.bool_],
    knot_t: NDArray[np.float64],
    knot_b: NDArray[np.float64],
    run_stop: NDArray[np.int64],
    run_tilt: NDArray[np.float64],
    pos_w: NDArray[np.float64],
    vel_w: NDArray[np.float64],
    euler_rad: NDArray[np.float64],
    gyro_bias_b: NDArray[np.float64],
    accel_bias_w: NDArray[np.float64],
    inputs: NDArray[np.float64],
    unaided_s: NDArray[np.float64],
    pos_std_w: NDArray[np.float64],
) -> None:
    """Pass B: gyro bias (trend knots, as np.interp; mu_0 without knots), then :func:`_sample` and the
    validity step per sample.

    While stationary, roll and pitch are measured against the mean specific force of the whole
    stationary run (``run_tilt`` per run, runs ending at ``run_stop``).
    """
    o = offsets(buf)
    on, ogs, oas, ovp, ovs = o[B_NAV], o[B_GS], o[B_AS], o[B_VP], o[B_VS]
    zvc = switches(token)[3]
    m = knot_t.shape[0]
    j = 0  # knot interval
    r = 0  # stationary run
    b0 = buf[on + N_MU0]
    b1 = buf[on + N_MU0 + 1]
    b2 = buf[on + N_MU0 + 2]
    for k in range(t_s.shape[0]):
        t = t_s[k]
        if m > 0:
            j, b0, b1, b2 = knot_bias(knot_t, knot_b, j, t)
        still = still_mask[k]
        tilt_roll = 0.0
        tilt_pitch = 0.0
        if still:
            while run_stop[r] <= k:
                r += 1
            tilt_roll = run_tilt[r, 0]
            tilt_pitch = run_tilt[r, 1]
        out = _sample(
            token,
            buf,
            o,
            t,
            gyro_b[k, 0] - b0,
            gyro_b[k, 1] - b1,
            gyro_b[k, 2] - b2,
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
            still,
            tilt_roll,
            tilt_pitch,
        )
        validity = validity_step(buf, ovp, buf, ovs, t, still and zvc)
        biases = _bias_states(token, buf, ogs, oas)
        _store(
            k,
            out,
            b0,
            b1,
            b2,
            biases,
            validity,
            pos_w,
            vel_w,
            euler_rad,
            gyro_bias_b,
            accel_bias_w,
            inputs,
            unaided_s,
            pos_std_w,
        )


@kernel
def causal_kernel(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    t_s: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    still_out: NDArray[np.bool_],
    pos_w: NDArray[np.float64],
    vel_w: NDArray[np.float64],
    euler_rad: NDArray[np.float64],
    gyro_bias_b: NDArray[np.float64],
    accel_bias_w: NDArray[np.float64],
    inputs: NDArray[np.float64],
    unaided_s: NDArray[np.float64],
    pos_std_w: NDArray[np.float64],
) -> None:
    """The causal pipeline over a chunk of samples; ``buf`` carries everything to the next chunk."""
    o = offsets(buf)
    on, ogs, oas, ovp, ovs = o[B_NAV], o[B_GS], o[B_AS], o[B_VP], o[B_VS]
    zvc = switches(token)[3]
    for k in range(t_s.shape[0]):
        res = _causal_sample(
            token,
            buf,
            o,
            t_s[k],
            gyro_b[k, 0],
            gyro_b[k, 1],
            gyro_b[k, 2],
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
        )
        still_out[k] = res[0]
        out = res[1]
        validity = validity_step(buf, ovp, buf, ovs, t_s[k], res[0] and zvc)
        _store(
            k,
            out,
            buf[on + N_MU0],
            buf[on + N_MU0 + 1],
            buf[on + N_MU0 + 2],
            _bias_states(token, buf, ogs, oas),
            validity,
            pos_w,
            vel_w,
            euler_rad,
            gyro_bias_b,
            accel_bias_w,
            inputs,
            unaided_s,
            pos_std_w,
        )


@kernel
def causal_one(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    t: float,
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
) -> int:
    """One sample of :func:`causal_kernel` (and of the validity step) for per-sample streaming.

    ``gyro_b``, ``accel_b``: float64 1-d arrays (any stride). Writes pos (3), vel (3), euler (3)
    to the nav block at ``N_OUT`` and unaided_s, pos_std_m (3) at ``N_VOUT``; returns 1 when at
    rest, 0 when moving. A length other than 3 returns -2, a non-finite input -1, and either
    leaves ``buf`` untouched.
    """
    if gyro_b.shape[0] != 3 or accel_b.shape[0] != 3:
        return -2
    g0, g1, g2 = gyro_b[0], gyro_b[1], gyro_b[2]
    f0, f1, f2 = accel_b[0], accel_b[1], accel_b[2]
    finite = math.isfinite(t) and math.isfinite(g0) and math.isfinite(g1) and math.isfinite(g2)
    if not (finite and math.isfinite(f0) and math.isfinite(f1) and math.isfinite(f2)):
        return -1
    o = offsets(buf)
    on = o[B_NAV]
    still, out = _causal_sample(token, buf, o, t, g0, g1, g2, f0, f1, f2)
    tau, std_h, std_v = validity_step(buf, o[B_VP], buf, o[B_VS], t, still and switches(token)[3])
    buf[on + N_OUT], buf[on + N_OUT + 1], buf[on + N_OUT + 2] = out[0], out[1], out[2]
    buf[on + N_OUT + 3], buf[on + N_OUT + 4], buf[on + N_OUT + 5] = out[3], out[4], out[5]
    buf[on + N_OUT + 6], buf[on + N_OUT + 7], buf[on + N_OUT + 8] = out[6], out[7], out[8]
    buf[on + N_VOUT], buf[on + N_VOUT + 1], buf[on + N_VOUT + 2], buf[on + N_VOUT + 3] = (
        tau,
        std_h,
        std_h,
        std_v,
    )
    return 1 if still else 0
