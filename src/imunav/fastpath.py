"""Fused numba kernels behind :func:`imunav.pipeline.navigate` (kf methods) and the streaming Navigator.

The staged pipeline (``pipeline.navigate_staged``) runs each stage over the whole log with numpy
and scipy; that is the readable order of the paper and the oracle of these kernels. Here the same
stages run sample by sample in one pass, so no (n, 3) intermediate (rates, tilt, rotated
specific force) is ever stored::

    offline (navigate, causal=False)          causal (navigate(causal=True), Navigator)
    A  detect_kernel: trailing Alg. 1 mask    one pass, per sample (:func:`_causal_sample`):
       -> centre, short runs, bias knots        detector ring buffer (Alg. 1, trailing window)
    B  offline_kernel, per sample:              -> onset delay -> gyro filter (eq. 4-7)
       gyro bias trend -> gyro filter (4-7)     -> rotation + gravity (eq. 1-3)
       -> rotation + gravity (eq. 1-3)          -> accelerometer filter (eq. 8-11) -> ZVC
       -> accelerometer filter (eq. 8-11)
    C  detrend_kernel: ZVC + linear detrending
       + trapezoid position (§2.3)

The filter maths is :func:`imunav.kalman.kernels.gyro_step` / ``accel_step`` (one implementation);
everything a pass needs between samples lives in one flat float64 array (``state``): settings,
the two filters' states, the detector's running sums and its ring buffer, so a log can be cut
into chunks (or single samples) anywhere with identical numbers.

Causal semantics (what ``navigate(causal=True)`` and the Navigator compute, both through
:func:`_causal_sample`): windows are sized with the median step of the static period (known when
calibration ends); the detector at sample k uses the trailing window of min(k + 1, w) samples;
samples of the static period are at rest and count toward the onset delay (a sample after it is at
rest when the last ``min_len`` samples all were); the gyro bias is mu_0; roll and pitch are measured
against the mean specific force of the stationary run so far; velocity is zero where at rest.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.kalman import accel_noise, gyro_noise, initial_accel_state, initial_gyro_state
from imunav.kalman.kernels import (
    A_BIAS,
    A_POS,
    A_VEL,
    ACCEL_STATE_SIZE,
    G_ANGLE,
    G_BIAS,
    G_STARTED,
    GYRO_STATE_SIZE,
    accel_step,
    fdiv,
    gyro_step,
)
from imunav.methods import Method
from imunav.records import Calibration, FloatArray, ImuLog, Trajectory
from imunav.stationary import steps_from_median, thresholds, window_samples
from imunav.zvc import bias_knots

if TYPE_CHECKING:
    from imunav.pipeline import NavSettings

# ---- layout of the flat state array ---------------------------------------------------------
# settings
P_TILT, P_UPDATES, P_ZERO_VEL, P_STDMEAN = 0, 1, 2, 3
P_GAMMA, P_RG = 4, 5  # RG: 3
P_BETA, P_RPOS, P_RZUPT, P_GRAV = 8, 9, 12, 13  # RPOS: 3
P_MU0, P_AMEAN = 14, 17  # 3 each
P_TH = 20  # 6 std thresholds (gyro 3, accel 3), then their squares x (1 - eps), x (1 + eps)
P_TH2LO, P_TH2HI = 26, 32
P_THMEAN, P_THNORM = 38, 41  # gyro mean thresholds (3), |f| - g threshold
P_W, P_MINLEN, P_CALHI = 42, 43, 44
# filter states
OFF_G = 48
OFF_A = OFF_G + GYRO_STATE_SIZE
# per-sample output (pos, vel, euler) of causal_one
OFF_OUT = OFF_A + ACCEL_STATE_SIZE
# detector: sample count, consecutive at-rest count, sums (7), sums of squares (7),
# specific-force sum (3) and sample count of the current stationary run, ring (w x 7)
OFF_D = OFF_OUT + 9
D_K, D_RUN, D_S, D_S2 = OFF_D, OFF_D + 1, OFF_D + 2, OFF_D + 9
D_TS, D_TN = OFF_D + 16, OFF_D + 19
OFF_RING = OFF_D + 20
N_SIGNALS = 7
#: Relative margin of the squared thresholds inside which the exact sqrt comparison is made.
TH_EPS = 1e-9
#: Running sums are re-summed from the window every this many samples (as rolling_mean_var).
RESUM = 4096


def state_size(window: int) -> int:
    """Length of the flat state array for a detector window of ``window`` samples."""
    return OFF_RING + N_SIGNALS * window


# ---- scalar rotation helpers (paper eq. 1-3), tested against frames.py (scipy) --------------


@kernel(inline="always")
def rotate_euler(
    sr: float, cr: float, sp: float, cp: float, sy: float, cy: float, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """``Rz(yaw) Ry(pitch) Rx(roll) @ x`` from the angles' sines and cosines (paper eq. 3, corrected)."""
    y1 = cr * x1 - sr * x2
    y2 = sr * x1 + cr * x2
    z0 = cp * x0 + sp * y2
    z2 = -sp * x0 + cp * y2
    return cy * z0 - sy * y1, sy * z0 + cy * y1, z2


_I6, _I12, _I20, _I30, _I42, _I56, _I72, _I90 = (1.0 / d for d in (6, 12, 20, 30, 42, 56, 72, 90))


@kernel(inline="always")
def rotate_rotvec(
    v0: float, v1: float, v2: float, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """``exp([v]x) @ x`` (Rodrigues), series-expanded for small angles (error < 1e-22 there)."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-4:  # (multiplications by the reciprocals: a division costs ~4x a product)
        a = 1.0 - th2 * _I6 * (1.0 - th2 * _I20 * (1.0 - th2 * _I42 * (1.0 - th2 * _I72)))
        b = 0.5 * (1.0 - th2 * _I12 * (1.0 - th2 * _I30 * (1.0 - th2 * _I56 * (1.0 - th2 * _I90))))
    else:
        th = math.sqrt(th2)
        a = fdiv(math.sin(th), th)
        b = fdiv(1.0 - math.cos(th), th2)
    c0 = v1 * x2 - v2 * x1
    c1 = v2 * x0 - v0 * x2
    c2 = v0 * x1 - v1 * x0
    d0 = v1 * c2 - v2 * c1
    d1 = v2 * c0 - v0 * c2
    d2 = v0 * c1 - v1 * c0
    return x0 + a * c0 + b * d0, x1 + a * c1 + b * d1, x2 + a * c2 + b * d2


@kernel
def world_acceleration_kernel(
    t_s: NDArray[np.float64],
    euler_rad: NDArray[np.float64],
    rate_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    gravity_mps2: float,
    out: NDArray[np.float64],
) -> None:
    """Scalar twin of :func:`imunav.strapdown.world_acceleration` (mid-interval rotation, eq. 1, 3)."""
    n = t_s.shape[0]
    for k in range(n):
        j = k - 1 if k > 0 else 0
        e0 = euler_rad[j, 0]
        e1 = euler_rad[j, 1]
        e2 = euler_rad[j, 2]
        f0 = accel_b[k, 0]
        f1 = accel_b[k, 1]
        f2 = accel_b[k, 2]
        if k > 0:
            h = 0.5 * (t_s[k] - t_s[k - 1])
            f0, f1, f2 = rotate_rotvec(h * rate_b[k, 0], h * rate_b[k, 1], h * rate_b[k, 2], f0, f1, f2)
        w0, w1, w2 = rotate_euler(
            math.sin(e0), math.cos(e0), math.sin(e1), math.cos(e1), math.sin(e2), math.cos(e2), f0, f1, f2
        )
        out[k, 0] = w0
        out[k, 1] = w1
        out[k, 2] = w2 - gravity_mps2


@kernel(inline="always")
def level_roll_pitch(f0: float, f1: float, f2: float) -> tuple[float, float]:
    """Roll, pitch that make the specific force point up (frames.level_from_specific_force)."""
    return math.atan2(f1, f2), math.atan2(-f0, math.hypot(f1, f2))


# ---- the fused per-sample core ---------------------------------------------------------------


@kernel(inline="always")
def _nav_core(
    state: NDArray[np.float64],
    gs: NDArray[np.float64],
    acs: NDArray[np.float64],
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
) -> None:
    """Gyro filter -> mid-interval rotation and gravity -> accelerometer filter, for one sample.

    ``(p, q, r)``: body rate with the gyro bias (mu_0 or its trend) removed; ``(f0, f1, f2)``:
    specific force; ``still``: apply the stationary measurements. ``gs``, ``acs`` are the views of
    ``state`` holding the gyro and accelerometer filter states.
    """
    started = gs[G_STARTED] > 0.0
    t_prev = gs[0]
    sr, cr, sp, cp, sy, cy = gyro_step(
        gs,
        t,
        p,
        q,
        r,
        still,
        tilt_roll,
        tilt_pitch,
        state[P_TILT] > 0.0,
        state[P_GAMMA],
        state[P_RG],
        state[P_RG + 1],
        state[P_RG + 2],
    )
    # (read unconditionally: an array's last use on every path at one place lets numba prune
    # the reference counting of the inlined arguments)
    b0 = gs[G_BIAS]
    b1 = gs[G_BIAS + 1]
    b2 = gs[G_BIAS + 2]
    e0 = gs[G_ANGLE]
    e1 = gs[G_ANGLE + 1]
    e2 = gs[G_ANGLE + 2]
    if started:
        # rot_wb(euler_{k-1}) * exp((rate_k - bias_k) dt_k / 2) (frames.midpoint_rotation)
        h = 0.5 * (t - t_prev)
        f0, f1, f2 = rotate_rotvec(h * (p - b0), h * (q - b1), h * (r - b2), f0, f1, f2)
    else:  # the first sample uses its own attitude
        sr, cr, sp, cp = math.sin(e0), math.cos(e0), math.sin(e1), math.cos(e1)
        sy, cy = math.sin(e2), math.cos(e2)
    # paper eq. (1), (3): a_w = rot_wb f_b - [0, 0, g]
    u0, u1, u2 = rotate_euler(sr, cr, sp, cp, sy, cy, f0, f1, f2)
    accel_step(
        acs,
        t,
        u0,
        u1,
        u2 - state[P_GRAV],
        still,
        state[P_BETA],
        state[P_RPOS],
        state[P_RPOS + 1],
        state[P_RPOS + 2],
        state[P_RZUPT],
    )


# ---- Alg. 1 detector on a ring buffer ----------------------------------------------------------


@kernel(inline="always")
def _ring(k: int, w: int) -> int:
    """``k % w`` for k >= 0, w > 0, without the zero-divisor check (see kernels.fdiv)."""
    return np.remainder(k, w)  # type: ignore[no-any-return]


@kernel(inline="always")
def _below(state: NDArray[np.float64], i: int, var: float) -> bool:
    """sqrt(var) < threshold i, exactly, taking the sqrt only next to the threshold."""
    lo = state[P_TH2LO + i]
    hi = state[P_TH2HI + i]
    th = state[P_TH + i]
    if var < lo:
        return True
    if var > hi:
        return False
    return bool(math.sqrt(var) < th)


@kernel(inline="always")
def _detect_step(
    state: NDArray[np.float64], g0: float, g1: float, g2: float, f0: float, f1: float, f2: float
) -> bool:
    """Push one raw sample into the detector; True when the trailing window says "at rest".

    The same sums, re-summing and tests as ``stationary.rolling_mean_var`` / ``detect_stationary``
    (paper Alg. 1 lines 3-8, plus the window-mean tests of ``detector="std+mean"``).
    """
    w = int(state[P_W])
    k = int(state[D_K])
    state[D_K] = k + 1
    slot = OFF_RING + N_SIGNALS * _ring(k, w)
    x0 = g0 - state[P_MU0]
    x1 = g1 - state[P_MU0 + 1]
    x2 = g2 - state[P_MU0 + 2]
    x3 = f0 - state[P_AMEAN]
    x4 = f1 - state[P_AMEAN + 1]
    x5 = f2 - state[P_AMEAN + 2]
    x6 = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2) - state[P_GRAV]
    cnt = float(min(k + 1, w))
    still = True
    for j in range(N_SIGNALS):
        v = x0
        if j == 1:
            v = x1
        elif j == 2:
            v = x2
        elif j == 3:
            v = x3
        elif j == 4:
            v = x4
        elif j == 5:
            v = x5
        elif j == 6:
            v = x6
        s = state[D_S + j] + v
        s2 = state[D_S2 + j] + v * v
        if k >= w:
            old = state[slot + j]
            s -= old
            s2 -= old * old
        state[slot + j] = v
        if k % RESUM == RESUM - 1:  # re-sum to bound accumulated round-off
            s = 0.0
            s2 = 0.0
            for i in range(max(0, k - w + 1), k + 1):
                x = state[OFF_RING + N_SIGNALS * _ring(i, w) + j]
                s += x
                s2 += x * x
        state[D_S + j] = s
        state[D_S2 + j] = s2
        if still:
            mu = fdiv(s, cnt)
            if j < 6:
                still = _below(state, j, max(fdiv(s2, cnt) - mu * mu, 0.0))
                if still and j < 3 and state[P_STDMEAN] > 0.0:
                    still = abs(mu) < state[P_THMEAN + j]
            elif state[P_STDMEAN] > 0.0:
                still = abs(mu) < state[P_THNORM]
    return still


@kernel
def detect_kernel(
    gyro: NDArray[np.float64],
    accel: NDArray[np.float64],
    state: NDArray[np.float64],
    raw_out: NDArray[np.bool_],
) -> None:
    """Trailing-window Alg. 1 mask of a whole log (pass A of the offline path)."""
    for k in range(gyro.shape[0]):
        raw_out[k] = _detect_step(
            state, gyro[k, 0], gyro[k, 1], gyro[k, 2], accel[k, 0], accel[k, 1], accel[k, 2]
        )


# ---- causal: one sample, all stages ----------------------------------------------------------


@kernel(inline="always")
def _causal_sample(
    state: NDArray[np.float64],
    gs: NDArray[np.float64],
    acs: NDArray[np.float64],
    t: float,
    g0: float,
    g1: float,
    g2: float,
    f0: float,
    f1: float,
    f2: float,
) -> bool:
    """Detector, filters and ZVC for one sample (see the module docstring for the rules).

    ``gs``, ``acs``: the filter states' views of ``state`` (made once per chunk by the caller).
    """
    k = int(state[D_K])
    raw = _detect_step(state, g0, g1, g2, f0, f1, f2)
    in_static = k < state[P_CALHI]
    if in_static or raw:
        state[D_RUN] += 1.0
    else:
        state[D_RUN] = 0.0
    still = in_static or (raw and state[D_RUN] >= state[P_MINLEN])
    upd = still and state[P_UPDATES] > 0.0
    tilt_roll = 0.0
    tilt_pitch = 0.0
    # mean specific force of the stationary run so far (stationary.run_means(causal=True))
    if still:
        if state[D_TN] == 0.0:
            state[D_TS] = 0.0
            state[D_TS + 1] = 0.0
            state[D_TS + 2] = 0.0
        state[D_TS] += f0
        state[D_TS + 1] += f1
        state[D_TS + 2] += f2
        state[D_TN] += 1.0
    else:
        state[D_TN] = 0.0
    if upd and state[P_TILT] > 0.0:
        cnt = state[D_TN]
        tilt_roll, tilt_pitch = level_roll_pitch(
            fdiv(state[D_TS], cnt), fdiv(state[D_TS + 1], cnt), fdiv(state[D_TS + 2], cnt)
        )
    _nav_core(
        state,
        gs,
        acs,
        t,
        g0 - state[P_MU0],
        g1 - state[P_MU0 + 1],
        g2 - state[P_MU0 + 2],
        f0,
        f1,
        f2,
        upd,
        tilt_roll,
        tilt_pitch,
    )
    return still


@kernel(inline="always")
def _write_outputs(
    state: NDArray[np.float64],
    still: bool,
    k: int,
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
) -> None:
    zero = still and state[P_ZERO_VEL] > 0.0
    for i in range(3):
        pos[k, i] = state[OFF_A + A_POS + i]
        vel[k, i] = 0.0 if zero else state[OFF_A + A_VEL + i]
        euler[k, i] = state[OFF_G + G_ANGLE + i]
        gbias[k, i] = state[P_MU0 + i] + state[OFF_G + G_BIAS + i]
        abias[k, i] = state[OFF_A + A_BIAS + i]


@kernel
def causal_kernel(
    state: NDArray[np.float64],
    t_s: NDArray[np.float64],
    gyro: NDArray[np.float64],
    accel: NDArray[np.float64],
    still_out: NDArray[np.bool_],
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
) -> None:
    """The causal pipeline over a chunk of samples; ``state`` carries everything to the next chunk."""
    gs = state[OFF_G : OFF_G + GYRO_STATE_SIZE]
    acs = state[OFF_A : OFF_A + ACCEL_STATE_SIZE]
    for k in range(t_s.shape[0]):
        still = _causal_sample(
            state, gs, acs, t_s[k], gyro[k, 0], gyro[k, 1], gyro[k, 2], accel[k, 0], accel[k, 1], accel[k, 2]
        )
        still_out[k] = still
        _write_outputs(state, still, k, pos, vel, euler, gbias, abias)


@kernel
def causal_one(
    state: NDArray[np.float64], t: float, gyro: NDArray[np.float64], accel: NDArray[np.float64]
) -> int:
    """One sample of :func:`causal_kernel` for per-sample streaming (one small call from Python).

    Writes pos (3), vel (3), euler (3) to ``state[OFF_OUT:OFF_OUT + 9]`` and returns 1 when at
    rest, 0 when moving; a non-finite input leaves ``state`` untouched and returns -1.
    """
    bad = not math.isfinite(t)
    for i in range(3):
        bad = bad or not (math.isfinite(gyro[i]) and math.isfinite(accel[i]))
    if bad:
        return -1
    gs = state[OFF_G : OFF_G + GYRO_STATE_SIZE]
    acs = state[OFF_A : OFF_A + ACCEL_STATE_SIZE]
    still = _causal_sample(state, gs, acs, t, gyro[0], gyro[1], gyro[2], accel[0], accel[1], accel[2])
    zero = still and state[P_ZERO_VEL] > 0.0
    for i in range(3):
        state[OFF_OUT + i] = state[OFF_A + A_POS + i]
        state[OFF_OUT + 3 + i] = 0.0 if zero else state[OFF_A + A_VEL + i]
        state[OFF_OUT + 6 + i] = state[OFF_G + G_ANGLE + i]
    return 1 if still else 0


# ---- offline: mask post-processing, pass B, pass C ---------------------------------------------


@kernel
def centre_mask_kernel(
    raw: NDArray[np.bool_], w: int, min_len: int, cal_hi: int, out: NDArray[np.bool_]
) -> None:
    """Offline mask from the trailing one (stationary.detect_stationary(centered=True) + calibration).

    First short windows take the first full window's value; the mask moves back by w // 2 (the
    last value repeated); at-rest runs shorter than ``min_len`` become motion; the static period
    [0, cal_hi) is at rest.
    """
    n = raw.shape[0]
    shift = w // 2
    first = raw[w - 1] if n >= w else False
    for k in range(n):
        j = min(k + shift, n - 1)
        out[k] = first if j < w - 1 else raw[j]
    k = 0
    while k < n:
        if out[k]:
            a = k
            while k < n and out[k]:
                k += 1
            if k - a < min_len:
                out[a:k] = False
        else:
            k += 1
    out[: min(cal_hi, n)] = True


@kernel
def run_bounds(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """(start, stop) of the True runs of ``mask`` as an (m, 2) array (stop exclusive)."""
    n = mask.shape[0]
    m = 0
    for k in range(n):
        if mask[k] and (k == 0 or not mask[k - 1]):
            m += 1
    out = np.empty((m, 2), dtype=np.int64)
    i = 0
    for k in range(n):
        if mask[k] and (k == 0 or not mask[k - 1]):
            out[i, 0] = k
        if mask[k] and (k == n - 1 or not mask[k + 1]):
            out[i, 1] = k + 1
            i += 1
    return out


@kernel
def run_tilts(accel: NDArray[np.float64], runs: NDArray[np.int64]) -> NDArray[np.float64]:
    """Roll, pitch (m, 2) of the mean specific force of each run (stationary.run_means offline)."""
    out = np.empty((runs.shape[0], 2))
    for r in range(runs.shape[0]):
        a, b = runs[r, 0], runs[r, 1]
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(a, b):
            s0 += accel[k, 0]
            s1 += accel[k, 1]
            s2 += accel[k, 2]
        cnt = float(b - a)
        out[r, 0], out[r, 1] = level_roll_pitch(s0 / cnt, s1 / cnt, s2 / cnt)
    return out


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
    # (one exit, arrays read unconditionally: see _nav_core)
    if t <= first:
        c0, c1, c2 = k0, k1, k2
    elif not (j == m - 1 or t == t0):
        dtk = t1 - t0
        x = t - t0
        c0 = fdiv(d0 - c0, dtk) * x + c0
        c1 = fdiv(d1 - c1, dtk) * x + c1
        c2 = fdiv(d2 - c2, dtk) * x + c2
    return j, c0, c1, c2


# cos(th / 2) = 1 + Q2 th^2 + Q4 th^4 + Q6 th^6, sin(th / 2) / th = 1/2 + R2 th^2 + R4 th^4 + R6 th^6
_Q2, _Q4, _Q6 = -1.0 / 8.0, 1.0 / 384.0, -1.0 / 46080.0
_R2, _R4, _R6 = -1.0 / 48.0, 1.0 / 3840.0, -1.0 / 645120.0


@kernel
def pose_rotations(
    t_s: NDArray[np.float64],
    gyro: NDArray[np.float64],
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
            v0 = (gyro[k, 0] - b0) * dt
            v1 = (gyro[k, 1] - b1) * dt
            v2 = (gyro[k, 2] - b2) * dt
            th2 = v0 * v0 + v1 * v1 + v2 * v2
            if th2 < 1e-4:  # series in th^2 (truncation < 1e-21): no sqrt, sin, cos, division
                c = 1.0 + th2 * (_Q2 + th2 * (_Q4 + th2 * _Q6))
                sc = 0.5 + th2 * (_R2 + th2 * (_R4 + th2 * _R6))
            else:
                th = math.sqrt(th2)
                c = math.cos(0.5 * th)
                sc = fdiv(math.sin(0.5 * th), th)
            dw, dx, dy, dz = c, sc * v0, sc * v1, sc * v2
            qw, qx, qy, qz = (
                qw * dw - qx * dx - qy * dy - qz * dz,
                qw * dx + qx * dw + qy * dz - qz * dy,
                qw * dy - qx * dz + qy * dw + qz * dx,
                qw * dz + qx * dy - qy * dx + qz * dw,
            )
        while i < at.shape[0] and at[i] == k:
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = qw, qx, qy, qz
            i += 1
    return out


@kernel
def offline_kernel(
    state: NDArray[np.float64],
    t_s: NDArray[np.float64],
    gyro: NDArray[np.float64],
    accel: NDArray[np.float64],
    still_mask: NDArray[np.bool_],
    knot_t: NDArray[np.float64],
    knot_b: NDArray[np.float64],
    run_stop: NDArray[np.int64],
    run_tilt: NDArray[np.float64],
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
) -> None:
    """Pass B: gyro bias (knots, as np.interp; mu_0 without knots) -> filters, rotation, per sample.

    While stationary, roll and pitch are measured against the mean specific force of the whole
    stationary run (``run_tilt`` per run, runs ending at ``run_stop``; pipeline's run_means).
    """
    n = t_s.shape[0]
    m = knot_t.shape[0]
    upd_on = state[P_UPDATES] > 0.0
    j = 0  # knot interval
    r = 0  # stationary run
    b0 = state[P_MU0]
    b1 = state[P_MU0 + 1]
    b2 = state[P_MU0 + 2]
    gs = state[OFF_G : OFF_G + GYRO_STATE_SIZE]
    acs = state[OFF_A : OFF_A + ACCEL_STATE_SIZE]
    for k in range(n):
        t = t_s[k]
        if m > 0:
            j, b0, b1, b2 = knot_bias(knot_t, knot_b, j, t)
        still = still_mask[k]
        upd = still and upd_on
        tilt_roll = 0.0
        tilt_pitch = 0.0
        if still:
            while run_stop[r] <= k:
                r += 1
            tilt_roll = run_tilt[r, 0]
            tilt_pitch = run_tilt[r, 1]
        _nav_core(
            state, gs, acs, t, gyro[k, 0] - b0, gyro[k, 1] - b1, gyro[k, 2] - b2, accel[k, 0], accel[k, 1],
            accel[k, 2], upd, tilt_roll, tilt_pitch,
        )  # fmt: skip
        zero = still and state[P_ZERO_VEL] > 0.0
        for i in range(3):
            pos[k, i] = state[OFF_A + A_POS + i]
            vel[k, i] = 0.0 if zero else state[OFF_A + A_VEL + i]
            euler[k, i] = state[OFF_G + G_ANGLE + i]
            abias[k, i] = state[OFF_A + A_BIAS + i]
        gbias[k, 0] = b0 + state[OFF_G + G_BIAS]
        gbias[k, 1] = b1 + state[OFF_G + G_BIAS + 1]
        gbias[k, 2] = b2 + state[OFF_G + G_BIAS + 2]


@kernel
def detrend_kernel(
    t_s: NDArray[np.float64], still: NDArray[np.bool_], vel: NDArray[np.float64], pos: NDArray[np.float64]
) -> None:
    """Pass C, in place: zvc.detrend_velocity then zvc.integrate_velocity (paper §2.3).

    Per moving segment [a, b) that ends at rest, the residual velocity at b - 1 is removed as a
    ramp from the last stationary sample before it; velocity is zero at rest; position follows by
    the trapezoid rule from the origin.
    """
    n = t_s.shape[0]
    k = 0
    while k < n:
        if still[k]:
            vel[k, 0] = 0.0
            vel[k, 1] = 0.0
            vel[k, 2] = 0.0
            k += 1
            continue
        a = k
        b = a
        while b < n and not still[b]:
            b += 1
        if b < n:
            t0 = t_s[a - 1] if a > 0 else t_s[0]
            t1 = t_s[b - 1]
            if t1 > t0:
                r0 = vel[b - 1, 0]
                r1 = vel[b - 1, 1]
                r2 = vel[b - 1, 2]
                for i in range(a, b):
                    ramp = (t_s[i] - t0) / (t1 - t0)
                    vel[i, 0] -= ramp * r0
                    vel[i, 1] -= ramp * r1
                    vel[i, 2] -= ramp * r2
        k = b
    pos[0, 0] = 0.0
    pos[0, 1] = 0.0
    pos[0, 2] = 0.0
    for i in range(1, n):
        h = 0.5 * (t_s[i] - t_s[i - 1])
        pos[i, 0] = pos[i - 1, 0] + h * (vel[i, 0] + vel[i - 1, 0])
        pos[i, 1] = pos[i - 1, 1] + h * (vel[i, 1] + vel[i - 1, 1])
        pos[i, 2] = pos[i - 1, 2] + h * (vel[i, 2] + vel[i - 1, 2])


# ---- Python side: settings -> state, the two batch paths ---------------------------------------


def make_state(
    calib: Calibration,
    settings: NavSettings,
    *,
    window: int,
    min_len: int,
    cal_hi: int,
    use_updates: bool,
    zero_velocity: bool,
) -> FloatArray:
    """The flat state array before the first sample: settings, initial filter states, empty detector."""
    st = np.zeros(state_size(window))
    st[P_TILT] = 1.0 if settings.gyro_kf.tilt_source == "gravity" else 0.0
    st[P_UPDATES] = 1.0 if use_updates else 0.0
    st[P_ZERO_VEL] = 1.0 if zero_velocity else 0.0
    st[P_STDMEAN] = 1.0 if settings.stationary.detector == "std+mean" else 0.0
    st[P_GAMMA] = settings.gyro_kf.gamma
    r_gyro, _p0 = gyro_noise(calib, settings.gyro_kf)
    st[P_RG : P_RG + 3] = r_gyro
    st[P_BETA] = settings.accel_kf.beta
    r_pos, _p0 = accel_noise(calib, settings.accel_kf)
    st[P_RPOS : P_RPOS + 3] = r_pos
    st[P_RZUPT] = settings.accel_kf.zupt_std_mps**2
    st[P_GRAV] = calib.gravity_mps2
    st[P_MU0 : P_MU0 + 3] = calib.gyro_bias_b_radps
    st[P_AMEAN : P_AMEAN + 3] = calib.accel_mean_b_mps2
    th = thresholds(calib, settings.stationary)
    std_th = np.concatenate((th.gyro_std_radps, th.accel_std_mps2))
    st[P_TH : P_TH + 6] = std_th
    st[P_TH2LO : P_TH2LO + 6] = std_th * std_th * (1.0 - TH_EPS)
    st[P_TH2HI : P_TH2HI + 6] = std_th * std_th * (1.0 + TH_EPS)
    st[P_THMEAN : P_THMEAN + 3] = th.gyro_mean_radps
    st[P_THNORM] = th.accel_norm_mps2
    st[P_W] = window
    st[P_MINLEN] = min_len
    st[P_CALHI] = cal_hi
    st[OFF_G : OFF_G + GYRO_STATE_SIZE] = initial_gyro_state(calib, settings.gyro_kf)
    st[OFF_A : OFF_A + ACCEL_STATE_SIZE] = initial_accel_state(calib, settings.accel_kf)
    return st


def _outputs(n: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    return np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))


def navigate_offline(
    log: ImuLog, calib: Calibration, method: Method, settings: NavSettings, cal_hi: int
) -> Trajectory:
    """``navigate(log, method)`` for the kf methods (zupt mode, no low-pass): passes A, B, C."""
    s = settings
    t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    n = t.size
    w = window_samples(t, s.stationary.window_s)
    min_len = max(1, steps_from_median(t, lambda dt: round(s.stationary.min_stationary_s / dt)))
    st = make_state(
        calib, s, window=w, min_len=min_len, cal_hi=cal_hi, use_updates=method.zvc, zero_velocity=method.zvc
    )
    raw = np.empty(n, dtype=np.bool_)
    detect_kernel(gyro, accel, st, raw)  # pass A: trailing Alg. 1
    still = np.empty(n, dtype=np.bool_)
    centre_mask_kernel(raw, w, min_len, cal_hi, still)
    del raw
    detrend = method.zvc and method.detrend and s.zvc.detrend
    if detrend:
        min_n = max(2, steps_from_median(t, lambda dt: round(s.zvc.min_period_s * (1.0 / dt))))
        knot_t, knot_b = bias_knots(t, gyro, still, min_n, w // 2)
    else:
        knot_t, knot_b = np.empty(0), np.empty((0, 3))
    extra: dict[str, object] = {}
    if detrend and s.zvc.pose_accel_bias:
        from imunav.poses import correct_accel_bias

        accel, calib, extra["pose_accel_bias"] = correct_accel_bias(
            t, gyro, accel, still, knot_t, knot_b, calib, min_n, w // 2
        )
        st = make_state(
            calib,
            s,
            window=w,
            min_len=min_len,
            cal_hi=cal_hi,
            use_updates=method.zvc,
            zero_velocity=method.zvc,
        )
    runs = run_bounds(still)
    tilts = run_tilts(accel, runs)
    pos, vel, euler, gbias, abias = _outputs(n)
    offline_kernel(
        st, t, gyro, accel, still, knot_t, knot_b, runs[:, 1].copy(), tilts, pos, vel, euler, gbias, abias
    )
    if detrend:
        detrend_kernel(t, still, vel, pos)  # pass C
    return Trajectory(
        t_s=t,
        pos_w_m=pos,
        vel_w_mps=vel,
        euler_rad=euler,
        stationary=still,
        method=method.name,
        gyro_bias_b_radps=gbias,
        accel_bias_w_mps2=abias,
        calibration=calib,
        meta={**log.meta, **extra, "method": method.name, "causal": False, "zvc_mode": s.zvc.mode},
    )


def causal_windows(t_static: FloatArray, settings: NavSettings) -> tuple[int, int]:
    """Detector window and onset delay, samples, from the static period's median step (causal)."""
    dt = float(np.median(np.diff(t_static)))
    w = max(2, round(settings.stationary.window_s / dt))
    return w, max(1, round(settings.stationary.min_stationary_s / dt))


def causal_state(
    log: ImuLog, calib: Calibration, method: Method, settings: NavSettings, cal_hi: int
) -> FloatArray:
    """The causal state before the first sample of ``log`` (navigation starts at its sample 0)."""
    w, min_len = causal_windows(log.t_s[: max(cal_hi, 2)], settings)
    return make_state(
        calib,
        settings,
        window=w,
        min_len=min_len,
        cal_hi=cal_hi,
        use_updates=method.zvc,
        zero_velocity=method.zvc,
    )


def navigate_causal(
    log: ImuLog, calib: Calibration, method: Method, settings: NavSettings, cal_hi: int
) -> Trajectory:
    """``navigate(log, method, causal=True)`` for the kf methods: one causal pass (= the Navigator)."""
    t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    n = t.size
    st = causal_state(log, calib, method, settings, cal_hi)
    still = np.empty(n, dtype=np.bool_)
    pos, vel, euler, gbias, abias = _outputs(n)
    causal_kernel(st, t, gyro, accel, still, pos, vel, euler, gbias, abias)
    return Trajectory(
        t_s=t,
        pos_w_m=pos,
        vel_w_mps=vel,
        euler_rad=euler,
        stationary=still,
        method=method.name,
        gyro_bias_b_radps=gbias,
        accel_bias_w_mps2=abias,
        calibration=calib,
        meta={**log.meta, "method": method.name, "causal": True, "zvc_mode": settings.zvc.mode},
    )
