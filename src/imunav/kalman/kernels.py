"""Fast numba kernels of the per-axis filters, written as scalar code.

One kernel serves batch and streaming: the filter state lives in a flat float64 array that the
kernel reads and writes, so a log can be processed in one call or chunk by chunk with identical
numbers. The per-sample steps (:func:`gyro_step`, :func:`accel_step`) are the only
implementation of the filters' maths; the loops below, the fused navigation kernels of
:mod:`imunav.navloop` and the streaming :class:`~imunav.streaming.Navigator` all call them.
:mod:`imunav.kalman.reference` holds the plain matrix-form loop these are tested against.

State layouts (indices into the state array; the parameter layouts GP_*, AP_* below):

gyro  : t_prev, started, was_stationary, angle[3], bias[3], P[3 x (p00, p01, p11)], held[3],
        hover reference deviation, gravity looks in motion accepted / refused by the gate,
        sin and cos of the angles (3 + 3), samples since they were last taken from libm
accel : t_prev, started, was_stationary, pos[3], vel[3], bias[3], P[3 x (6 upper-triangular)], held[3]
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel
from imunav.frames import level_roll_pitch
from imunav.kalman.gravity_motion import accel_accepted, follow_hover

G_T, G_STARTED, G_WAS_STILL = 0, 1, 2
G_ANGLE, G_BIAS, G_P, G_HELD = 3, 6, 9, 18
G_HOVER_DEV_MPS2, G_MOTION_ACCEPTED, G_MOTION_REJECTED = 21, 22, 23
G_SIN, G_COS, G_TRIG_AGE = 24, 27, 30
GYRO_STATE_SIZE = 31
#: The angles' sines and cosines follow each step by the angle sum (:func:`_sin_cos_step`) and are
#: taken from libm again once this many steps have followed that way (rounding then stays at
#: ~1e-14, at most ~2e-13: a couple of ulps a step).
TRIG_RESYNC = 1024

A_T, A_STARTED, A_WAS_STILL = 0, 1, 2
A_POS, A_VEL, A_BIAS, A_P, A_HELD = 3, 6, 9, 12, 30
ACCEL_STATE_SIZE = 33

#: Parameter layouts: gyro (tilt measured from gravity (1) or held (0), gamma, R of eq. 7 per axis;
#: gravity aiding in motion, switched on by the caller's token: the tilt looks' variance times 1 s
#: (rad^2 s), the rejection limit, the gate (chi-square, 2 dof), the static |mean f|, the hover
#: reference's time constant and tilt-variance limit); accelerometer (beta, R of eq. 11 per world
#: axis, R of the zero-velocity measurement).
GP_TILT, GP_GAMMA, GP_R = 0, 1, 2
GP_MOTION_VAR, GP_REJECT, GP_GATE, GP_FORCE, GP_HOVER_TAU_S, GP_HOVER_TILT_VAR = 5, 6, 7, 8, 9, 10
GYRO_PARAMS_SIZE = 11
AP_BETA, AP_RPOS, AP_RZUPT = 0, 1, 4
ACCEL_PARAMS_SIZE = 5

TWO_PI = 2.0 * math.pi


@kernel(inline="always")
def _wrap(a: float) -> float:
    """Wrap to [-pi, pi) (frames.wrap_angle); an angle already inside is returned unchanged."""
    if -math.pi <= a < math.pi:
        return a
    return (a + math.pi) % TWO_PI - math.pi


@kernel(inline="always")
def _euler_rates(
    sr: float, cr: float, sp: float, cp: float, p: float, q: float, r: float
) -> tuple[float, float, float]:
    """Body rates -> (roll, pitch, yaw) rates for rot_wb = Rz Ry Rx (see frames.body_rates_to_euler_rates).

    Takes sin/cos of roll and pitch so callers can reuse them (tan(pitch) = sin / cos).
    """
    qr = q * sr + r * cr
    return p + qr * fdiv(sp, cp), q * cr - r * sr, fdiv(qr, cp)


#: Reciprocals of the sine and cosine series' factorial ratios (:func:`_sin_cos_step`).
_I6, _I20, _I42, _I2, _I12, _I30, _I56 = 1 / 6, 1 / 20, 1 / 42, 1 / 2, 1 / 12, 1 / 30, 1 / 56


@kernel(inline="always")
def _sin_cos_step(x: float, s: float, c: float, d: float) -> tuple[float, float]:
    """sin x, cos x from s = sin(x - d), c = cos(x - d): the angle sum with the series of sin d and
    cos d where |d| < 0.01 rad (truncation below 1e-23, so within an ulp or two of libm's), libm
    beyond. Each step's angles are a small step from the last ones (the midpoint half a step):
    a libm sincos costs ~100 instructions, and five a sample were ~25 % of a causal ``navigate``'s."""
    if abs(d) >= 0.01:
        return math.sin(x), math.cos(x)
    d2 = d * d
    sd = d * (1.0 - d2 * _I6 * (1.0 - d2 * _I20 * (1.0 - d2 * _I42)))
    cd = 1.0 - d2 * _I2 * (1.0 - d2 * _I12 * (1.0 - d2 * _I30 * (1.0 - d2 * _I56)))
    return s * cd + c * sd, c * cd - s * sd


@kernel(inline="always")
def _gyro_predict_cov(
    p00: float, p01: float, p11: float, dt: float, gamma: float
) -> tuple[float, float, float]:
    """P = A P A^T + Q, Q = gamma I (paper eq. 6), one axis."""
    return p00 - 2.0 * dt * p01 + dt * dt * p11 + gamma, p01 - dt * p11, p11 + gamma


@kernel(inline="always")
def _gyro_update(
    angle: float, bias: float, p00: float, p01: float, p11: float, z: float, r: float
) -> tuple[float, float, float, float, float]:
    """Measurement z of the angle (paper eq. 5): y = C chi + v, C = [1, 0]; R = cov(omega_i) (eq. 7)."""
    y = _wrap(z - angle)
    s = p00 + r
    k0 = fdiv(p00, s)
    k1 = fdiv(p01, s)
    return angle + k0 * y, bias + k1 * y, (1.0 - k0) * p00, (1.0 - k0) * p01, p11 - k1 * p01


@kernel
def _motion_gravity(
    still: bool,
    dt: float,
    f0: float,
    f1: float,
    f2: float,
    a0: float,
    b0: float,
    p00x: float,
    p01x: float,
    p11x: float,
    a1: float,
    b1: float,
    p00y: float,
    p01y: float,
    p11y: float,
    hover: float,
    n_accepted: float,
    n_rejected: float,
    motion_var: float,
    reject: float,
    gate: float,
    force: float,
    hover_tau: float,
    hover_tilt_var: float,
) -> tuple[float, float, float, float, float, float, float, float, float, float, float, float, float]:
    """Roll and pitch filters after one sample of gravity aiding in motion (see :func:`gyro_step`).

    A moving sample whose |f| passes the rejection test measures roll and pitch (eq. 5) with R =
    ``motion_var`` / dt, if the two innovations pass the chi-square gate; the hover reference then
    follows the world-vertical f. Returns (roll: angle, bias, P), (pitch: the same), the reference's
    deviation and the accepted / refused counts. (Not inlined: compiled once; only the kernels whose
    token asks for gravity aiding in motion call it.)
    """
    if not still and accel_accepted(f0, f1, f2, force, hover, reject):
        z0, z1 = level_roll_pitch(f0, f1, f2)
        rm = fdiv(motion_var, dt)  # one look of motion_var per second
        y0 = _wrap(z0 - a0)
        y1 = _wrap(z1 - a1)
        if fdiv(y0 * y0, p00x + rm) + fdiv(y1 * y1, p00y + rm) <= gate:
            a0, b0, p00x, p01x, p11x = _gyro_update(a0, b0, p00x, p01x, p11x, z0, rm)
            a1, b1, p00y, p01y, p11y = _gyro_update(a1, b1, p00y, p01y, p11y, z1, rm)
            n_accepted += 1.0
        else:
            n_rejected += 1.0
    # the world-vertical f: row z of rot_wb = Rz Ry Rx, (-sin p, cos p sin r, cos p cos r)
    c1 = math.cos(a1)
    fz_w = -math.sin(a1) * f0 + c1 * math.sin(a0) * f1 + c1 * math.cos(a0) * f2
    hover = follow_hover(hover, fz_w, force, dt, hover_tau, p00x + p00y, hover_tilt_var)
    return a0, b0, p00x, p01x, p11x, a1, b1, p00y, p01y, p11y, hover, n_accepted, n_rejected


@kernel(inline="always")
def gyro_step(
    state: NDArray[np.float64],
    o: int,
    gp: NDArray[np.float64],
    po: int,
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
    motion: bool,
) -> tuple[float, float, float, float, float, float]:
    """One sample of the three gyro filters (paper eq. 4-7), in place on ``state``.

    ``(p, q, r)`` is the calibrated body rate of the sample, rad/s; ``(f0, f1, f2)`` its specific
    force, m/s^2 (read only with gravity aiding in motion); ``still`` says whether the stationary
    measurement is applied; ``tilt_roll``, ``tilt_pitch`` are the gravity direction's roll and
    pitch (used only when still and the parameters say the tilt is measured from gravity).
    ``gp[po:]`` are the parameters (``GP_*``).

    Returns sin(roll), cos(roll), sin(pitch), cos(pitch), sin(yaw), cos(yaw) of the angles
    *before* the step (those of the previous sample; all zero on the first sample, which only
    initialises).

    With ``motion`` (a compile-time constant of the caller's token, so the default loop does not
    carry it), a moving sample whose |f| passes the acceleration rejection test
    (:mod:`imunav.kalman.gravity_motion`) is a measurement of roll and pitch (eq. 5, the gravity
    direction of that one sample): :func:`_motion_gravity`.

    The state is read into locals first and written back last, with only scalar code between:
    numba then prunes the reference counting of the inlined array argument (a per-sample atomic
    increment/decrement pair and an opaque call that forces every value through memory). Only the
    opt-in motion block, compiled in with ``motion`` alone, reads and writes its own slots between.
    """
    tilt_from_gravity = gp[po + GP_TILT] > 0.0
    gamma = gp[po + GP_GAMMA]
    r0 = gp[po + GP_R]
    r1 = gp[po + GP_R + 1]
    r2 = gp[po + GP_R + 2]
    t_prev = state[o + G_T]
    started = state[o + G_STARTED] > 0.0
    was_still = state[o + G_WAS_STILL] > 0.0
    a0 = state[o + G_ANGLE]
    a1 = state[o + G_ANGLE + 1]
    a2 = state[o + G_ANGLE + 2]
    b0 = state[o + G_BIAS]
    b1 = state[o + G_BIAS + 1]
    b2 = state[o + G_BIAS + 2]
    p00x, p01x, p11x = state[o + G_P], state[o + G_P + 1], state[o + G_P + 2]
    p00y, p01y, p11y = state[o + G_P + 3], state[o + G_P + 4], state[o + G_P + 5]
    p00z, p01z, p11z = state[o + G_P + 6], state[o + G_P + 7], state[o + G_P + 8]
    h0 = state[o + G_HELD]
    h1 = state[o + G_HELD + 1]
    h2 = state[o + G_HELD + 2]
    # sin and cos of the angles (those of the previous sample), kept by the last step
    sr, sp, sy = state[o + G_SIN], state[o + G_SIN + 1], state[o + G_SIN + 2]
    cr, cp, cy = state[o + G_COS], state[o + G_COS + 1], state[o + G_COS + 2]
    age = state[o + G_TRIG_AGE]
    a0_in, a1_in, a2_in = a0, a1, a2
    dt = 0.0
    if started:
        dt = t - t_prev
        u0, u1, _u2 = _euler_rates(sr, cr, sp, cp, p, q, r)
        # midpoint rule: the Euler rates at the middle of the interval, a + d
        d0 = 0.5 * dt * (u0 - b0)
        d1 = 0.5 * dt * (u1 - b1)
        sm0, cm0 = _sin_cos_step(a0 + d0, sr, cr, d0)
        sm1, cm1 = _sin_cos_step(a1 + d1, sp, cp, d1)
        u0, u1, u2 = _euler_rates(sm0, cm0, sm1, cm1, p, q, r)
        # paper eq. (4): chi_{k+1} = A chi_k + B u_k, per axis
        a0 = a0 + dt * (u0 - b0)
        a1 = a1 + dt * (u1 - b1)
        a2 = _wrap(a2 + dt * (u2 - b2))
        p00x, p01x, p11x = _gyro_predict_cov(p00x, p01x, p11x, dt, gamma)
        p00y, p01y, p11y = _gyro_predict_cov(p00y, p01y, p11y, dt, gamma)
        p00z, p01z, p11z = _gyro_predict_cov(p00z, p01z, p11z, dt, gamma)
    if still:
        if not was_still:
            h0, h1, h2 = a0, a1, a2
        z0 = tilt_roll if tilt_from_gravity else h0
        z1 = tilt_pitch if tilt_from_gravity else h1
        a0, b0, p00x, p01x, p11x = _gyro_update(a0, b0, p00x, p01x, p11x, z0, r0)
        a1, b1, p00y, p01y, p11y = _gyro_update(a1, b1, p00y, p01y, p11y, z1, r1)
        a2, b2, p00z, p01z, p11z = _gyro_update(a2, b2, p00z, p01z, p11z, h2, r2)
        a2 = _wrap(a2)
    if motion and started:  # (not in the paper) gravity aiding in motion, with rejection and gate
        a0, b0, p00x, p01x, p11x, a1, b1, p00y, p01y, p11y, hover, n_accepted, n_rejected = _motion_gravity(
            still, dt, f0, f1, f2, a0, b0, p00x, p01x, p11x, a1, b1, p00y, p01y, p11y,
            state[o + G_HOVER_DEV_MPS2], state[o + G_MOTION_ACCEPTED], state[o + G_MOTION_REJECTED],
            gp[po + GP_MOTION_VAR], gp[po + GP_REJECT], gp[po + GP_GATE], gp[po + GP_FORCE],
            gp[po + GP_HOVER_TAU_S], gp[po + GP_HOVER_TILT_VAR],
        )  # fmt: skip
        state[o + G_HOVER_DEV_MPS2] = hover
        state[o + G_MOTION_ACCEPTED] = n_accepted
        state[o + G_MOTION_REJECTED] = n_rejected
    state[o + G_T] = t
    state[o + G_STARTED] = 1.0
    state[o + G_WAS_STILL] = 1.0 if still else 0.0
    state[o + G_ANGLE] = a0
    state[o + G_ANGLE + 1] = a1
    state[o + G_ANGLE + 2] = a2
    state[o + G_BIAS] = b0
    state[o + G_BIAS + 1] = b1
    state[o + G_BIAS + 2] = b2
    state[o + G_P], state[o + G_P + 1], state[o + G_P + 2] = p00x, p01x, p11x
    state[o + G_P + 3], state[o + G_P + 4], state[o + G_P + 5] = p00y, p01y, p11y
    state[o + G_P + 6], state[o + G_P + 7], state[o + G_P + 8] = p00z, p01z, p11z
    state[o + G_HELD] = h0
    state[o + G_HELD + 1] = h1
    state[o + G_HELD + 2] = h2
    # the new angles' sin and cos for the next sample: from these by the angle sum, from libm on
    # the first sample, every TRIG_RESYNC samples, and after a step of 0.01 rad or more (a wrap)
    resync = not started or age >= TRIG_RESYNC
    e0 = 1.0 if resync else a0 - a0_in
    e1 = 1.0 if resync else a1 - a1_in
    e2 = 1.0 if resync else a2 - a2_in
    ns0, nc0 = _sin_cos_step(a0, sr, cr, e0)
    ns1, nc1 = _sin_cos_step(a1, sp, cp, e1)
    ns2, nc2 = _sin_cos_step(a2, sy, cy, e2)
    state[o + G_SIN], state[o + G_SIN + 1], state[o + G_SIN + 2] = ns0, ns1, ns2
    state[o + G_COS], state[o + G_COS + 1], state[o + G_COS + 2] = nc0, nc1, nc2
    state[o + G_TRIG_AGE] = 0.0 if resync else age + 1.0
    if not started:  # the first sample only initialises (see the docstring)
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    return sr, cr, sp, cp, sy, cy


@kernel
def gyro_kf_kernel(
    token: NDArray[np.float64],
    t_s: NDArray[np.float64],
    rate_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    tilt_meas: NDArray[np.float64],
    stationary: NDArray[np.bool_],
    use_updates: bool,
    params: NDArray[np.float64],
    state: NDArray[np.float64],
    euler_out: NDArray[np.float64],
    bias_out: NDArray[np.float64],
) -> None:
    """Gyro filters of paper eq. (4)-(7) on the three Euler axes, sample by sample.

    ``rate_b`` (n, 3) are calibrated body rates; the filter input u is their Euler-angle rate
    (midpoint rule), so the per-axis model stays right when several axes turn. ``accel_b`` (n, 3)
    the specific forces (read only with gravity aiding in motion). ``tilt_meas`` (n, 2) are the
    roll, pitch of the gravity direction, used while stationary when the parameters (``GP_*``)
    say so. ``token``: zero-size, with 2 dimensions for gravity aiding in motion (1: without; a
    compile-time switch, :func:`gyro_token`). ``state`` is updated in place; outputs are written
    per sample.
    """
    motion = token.ndim > 1
    n = t_s.shape[0]
    for k in range(n):
        still = use_updates and stationary[k]
        gyro_step(
            state,
            0,
            params,
            0,
            t_s[k],
            rate_b[k, 0],
            rate_b[k, 1],
            rate_b[k, 2],
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
            still,
            tilt_meas[k, 0],
            tilt_meas[k, 1],
            motion,
        )
        for i in range(3):
            euler_out[k, i] = state[G_ANGLE + i]
            bias_out[k, i] = state[G_BIAS + i]


def gyro_token(motion_gravity: bool) -> NDArray[np.float64]:
    """The zero-size array whose number of dimensions switches :func:`gyro_kf_kernel`'s gravity
    aiding in motion on (2) or off (1): numba compiles each version once."""
    return np.empty((0,) * (1 + int(motion_gravity)))


@kernel(inline="always")
def _update3(state: NDArray[np.float64], o: int, x0: int, p0: int, j: int, z: float, r: float) -> None:
    """Scalar measurement of state component j in {0, 1} (H = e_j) of a 3-state filter, in place.

    P is stored as its upper triangle (00, 01, 02, 11, 12, 22) at ``p0``; the state components
    at ``x0``, ``x0 + 3``, ``x0 + 6``. P <- P - K (H P), K = P H^T / (H P H^T + r).
    """
    p00 = state[o + p0]
    p01 = state[o + p0 + 1]
    p02 = state[o + p0 + 2]
    p11 = state[o + p0 + 3]
    p12 = state[o + p0 + 4]
    p22 = state[o + p0 + 5]
    if j == 0:  # row j of P
        h0, h1, h2 = p00, p01, p02
    else:
        h0, h1, h2 = p01, p11, p12
    s = (p00 if j == 0 else p11) + r
    y = z - state[o + x0 + 3 * j]
    K0 = fdiv(h0, s)
    K1 = fdiv(h1, s)
    K2 = fdiv(h2, s)
    state[o + x0] += K0 * y
    state[o + x0 + 3] += K1 * y
    state[o + x0 + 6] += K2 * y
    state[o + p0] = p00 - K0 * h0
    state[o + p0 + 1] = p01 - K0 * h1
    state[o + p0 + 2] = p02 - K0 * h2
    state[o + p0 + 3] = p11 - K1 * h1
    state[o + p0 + 4] = p12 - K1 * h2
    state[o + p0 + 5] = p22 - K2 * h2


@kernel(inline="always")
def accel_step(
    state: NDArray[np.float64],
    o: int,
    t: float,
    u0: float,
    u1: float,
    u2: float,
    still: bool,
    beta: float,
    r_pos0: float,
    r_pos1: float,
    r_pos2: float,
    r_zupt: float,
) -> None:
    """One sample of the three accelerometer filters (paper eq. 8-11), in place on ``state``.

    ``(u0, u1, u2)`` is the gravity-free world acceleration of the sample (the filter input u).
    While ``still``, each axis measures the position held since the period began (R = r_pos)
    and zero velocity (R = ``r_zupt``).
    """
    if state[o + A_STARTED] > 0.0:
        dt = t - state[o + A_T]
        h = 0.5 * dt * dt
        for i in range(3):
            u = u0 if i == 0 else (u1 if i == 1 else u2)
            pi = state[o + A_POS + i]
            vi = state[o + A_VEL + i]
            bi = state[o + A_BIAS + i]
            # paper eq. (8): zeta_{k+1} = D zeta_k + F u_k
            state[o + A_POS + i] = pi + dt * vi - h * bi + h * u
            state[o + A_VEL + i] = vi - dt * bi + dt * u
            # P = D P D^T + beta I (paper eq. 10)
            j = A_P + 6 * i
            p00 = state[o + j]
            p01 = state[o + j + 1]
            p02 = state[o + j + 2]
            p11 = state[o + j + 3]
            p12 = state[o + j + 4]
            p22 = state[o + j + 5]
            # rows of D P
            m00 = p00 + dt * p01 - h * p02
            m01 = p01 + dt * p11 - h * p12
            m02 = p02 + dt * p12 - h * p22
            m11 = p11 - dt * p12
            m12 = p12 - dt * p22
            # (D P) D^T, upper triangle
            state[o + j] = m00 + dt * m01 - h * m02 + beta
            state[o + j + 1] = m01 - dt * m02
            state[o + j + 2] = m02
            state[o + j + 3] = m11 - dt * m12 + beta
            state[o + j + 4] = m12
            state[o + j + 5] = p22 + beta
    else:
        state[o + A_STARTED] = 1.0
    state[o + A_T] = t
    if still:
        if state[o + A_WAS_STILL] == 0.0:
            for i in range(3):
                state[o + A_HELD + i] = state[o + A_POS + i]
        for i in range(3):
            r_i = r_pos0 if i == 0 else (r_pos1 if i == 1 else r_pos2)
            # paper eq. (9): z = H zeta + e, H = [1, 0, 0]; R = k cov(a_i) (eq. 11)
            _update3(state, o, A_POS + i, A_P + 6 * i, 0, state[o + A_HELD + i], r_i)
            # ZVC on velocity (§2.3: "velocity = 0" at rest) as a measurement
            _update3(state, o, A_POS + i, A_P + 6 * i, 1, 0.0, r_zupt)
    state[o + A_WAS_STILL] = 1.0 if still else 0.0


@kernel
def accel_kf_kernel(
    t_s: NDArray[np.float64],
    accel_w: NDArray[np.float64],
    stationary: NDArray[np.bool_],
    use_updates: bool,
    beta: float,
    r_pos: NDArray[np.float64],
    r_zupt: float,
    state: NDArray[np.float64],
    pos_out: NDArray[np.float64],
    vel_out: NDArray[np.float64],
    bias_out: NDArray[np.float64],
) -> None:
    """Accelerometer filters of paper eq. (8)-(11) on the three world axes, sample by sample.

    ``accel_w`` (n, 3) is the gravity-free world acceleration (the filter input u).
    """
    n = t_s.shape[0]
    for k in range(n):
        still = use_updates and stationary[k]
        accel_step(
            state,
            0,
            t_s[k],
            accel_w[k, 0],
            accel_w[k, 1],
            accel_w[k, 2],
            still,
            beta,
            r_pos[0],
            r_pos[1],
            r_pos[2],
            r_zupt,
        )
        for i in range(3):
            pos_out[k, i] = state[A_POS + i]
            vel_out[k, i] = state[A_VEL + i]
            bias_out[k, i] = state[A_BIAS + i]
