"""navigate(): the stage order of the paper's pipeline, in one place, for every method.

Per sample (:func:`_sample`, the loop body every kernel below runs)::

    gyro bias removed (mu_0, or its trend: imunav.bias)      rest decision (stationary: Alg. 1)
    -> [low-pass: strapdown.lowpass_step]                     -> [Alg. 2 on the rates: zvc.alg2_step]
    -> gyro filters, eq. 4-7 (kalman.gyro_step)    | or plain strapdown integration (strapdown_step)
    -> mid-interval rotation, gravity removed, eq. 1-3 (strapdown.midpoint_force, world_accel_euler)
    -> [Alg. 2 on the world acceleration]
    -> accelerometer filters, eq. 8-11 (kalman.accel_step)
    -> zero velocity at rest | [Alg. 2's dead band on velocity, position re-integrated]

Offline (:func:`navigate`): pass A runs the detector over the log (trailing windows), the mask is
centred and short runs removed; the gyro bias knots and the accelerometer bias from rest poses
are found (imunav.bias); pass B runs :func:`_sample` per sample; pass C detrends the velocity
(zvc.detrend_kernel, §2.3). Causal (``causal=True`` and the streaming Navigator): one pass of
:func:`_causal_sample` = detector step -> onset rule -> :func:`_sample`.

Every stage owns its parameters and state (small float64 arrays, layouts in its module). They
travel together in one buffer (:class:`Blocks`: a header of (start, stop) offsets, then each
block), so a log can be cut into chunks (or single samples) anywhere with identical numbers and
one streaming call passes a single array. Causal rules: windows are sized with the median step of
the static period; the detector at sample k uses the min(k + 1, w) samples up to k; samples of the
static period are at rest; roll and pitch are measured against the mean specific force of the
stationary run so far; the gyro bias is mu_0; no detrending.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel
from imunav._types import FloatArray
from imunav.bias import bias_knots, correct_accel_bias, knot_bias
from imunav.calibrate import calibrate
from imunav.frames import level_roll_pitch
from imunav.kalman import accel_params, gyro_params, initial_accel_state, initial_gyro_state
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
    GP_GAMMA,
    GP_R,
    GP_TILT,
    accel_step,
    gyro_step,
)
from imunav.methods import DEFAULT_METHOD, Method, get_method
from imunav.records import Calibration, ImuLog, Trajectory, hand_over
from imunav.settings import NavSettings
from imunav.stationary import (
    DS_K,
    centre_mask_kernel,
    detect_kernel,
    detect_step,
    detector_params,
    detector_state,
    min_run_samples,
    onset_step,
    run_bounds,
    run_tilts,
    window_samples,
)
from imunav.strapdown import (
    SD_POS,
    SD_VEL,
    lowpass_params,
    lowpass_state,
    lowpass_step,
    midpoint_force,
    strapdown_euler,
    strapdown_state,
    strapdown_step,
    world_accel_euler,
)
from imunav.zvc import alg2_params, alg2_state, alg2_step, deadband, detrend_kernel

__all__ = ["Blocks", "NavSettings", "navigate"]

# ---- the composer's own block: switches, constants, per-run state -------------------------------
N_LITERAL_ACCEL, N_DB_TH, N_GRAV, N_MU0, N_CALHI, N_MINLEN = 3, 7, 8, 9, 12, 13
# state: onset count, the stationary run's specific-force sum (3) and count, the last outputs
# (pos, vel, euler), the dead-banded velocity (3), its position (3), time, started
N_RUN, N_TS, N_TN, N_OUT, N_DBV, N_DBP, N_DBT, N_DBSTARTED = 14, 15, 18, 19, 28, 31, 34, 35
NAV_SIZE = 36

#: The method's stages, as bits of a code that the kernels see as the ndim - 1 of a zero-size
#: ``token`` array (:func:`method_token`): numba compiles (and caches) one version of each kernel
#: per method, with the stages the method does not run removed from the loop.
S_KALMAN, S_LOWPASS, S_LITERAL, S_ZVC = 1, 2, 4, 8


def method_token(method: Method, settings: NavSettings) -> NDArray[np.float64]:
    """The zero-size array whose number of dimensions tells the kernels which stages run."""
    code = S_KALMAN * method.kalman + S_LOWPASS * method.lowpass + S_ZVC * method.zvc
    if method.zvc and settings.zvc.mode == "literal":
        code += S_LITERAL
    return np.empty((0,) * (1 + code))


@kernel(inline="always")
def _switches(token: NDArray[np.float64]) -> tuple[bool, bool, bool, bool]:
    """(kalman, lowpass, literal Alg. 2, ZVC) from the token's type: constants once compiled."""
    code = token.ndim - 1
    return (code & S_KALMAN) != 0, (code & S_LOWPASS) != 0, (code & S_LITERAL) != 0, (code & S_ZVC) != 0


#: The blocks of the navigation buffer, in order (``B_*`` index this tuple).
BLOCK_NAMES = (
    "nav",
    "detector_p",
    "detector_s",
    "gyro_p",
    "gyro_s",
    "accel_p",
    "accel_s",
    "strapdown",
    "lowpass_p",
    "lowpass_s",
    "alg2_rate_p",
    "alg2_rate_s",
    "alg2_accel_p",
    "alg2_accel_s",
)
B_NAV, B_DP, B_DS, B_GP, B_GS, B_AP, B_AS, B_SD, B_LP, B_LS, B_ZGP, B_ZGS, B_ZAP, B_ZAS = range(14)
HEADER = 2 * len(BLOCK_NAMES)


class Blocks:
    """Builds the navigation buffer from each stage's parameter and state arrays."""

    def __init__(self, **blocks: FloatArray) -> None:
        unknown = set(blocks) - set(BLOCK_NAMES)
        if unknown:
            raise KeyError(f"unknown blocks {sorted(unknown)}")
        self.blocks = {name: blocks.get(name, np.zeros(0)) for name in BLOCK_NAMES}

    def pack(self) -> FloatArray:
        """One float64 buffer: (start, stop) of every block, then the blocks."""
        sizes = [self.blocks[name].size for name in BLOCK_NAMES]
        buf = np.zeros(HEADER + sum(sizes))
        at = HEADER
        for i, name in enumerate(BLOCK_NAMES):
            buf[2 * i], buf[2 * i + 1] = at, at + sizes[i]
            buf[at : at + sizes[i]] = self.blocks[name]
            at += sizes[i]
        return buf


def block(buf: FloatArray, i: int) -> FloatArray:
    """Block ``i`` of a navigation buffer (a view)."""
    return buf[int(buf[2 * i]) : int(buf[2 * i + 1])]


@kernel(inline="always")
def _offsets(buf: NDArray[np.float64]) -> tuple[int, ...]:
    """The start of every block (``B_*`` order), from the buffer's header.

    Stages get the shared buffer and their block's offset, never a view: a view (which shares the
    buffer's reference count) used on only some paths keeps numba from pruning the reference
    counting of every array in the loop, two atomic operations per array per sample.
    """
    return (
        int(buf[0]),
        int(buf[2]),
        int(buf[4]),
        int(buf[6]),
        int(buf[8]),
        int(buf[10]),
        int(buf[12]),
        int(buf[14]),
        int(buf[16]),
        int(buf[18]),
        int(buf[20]),
        int(buf[22]),
        int(buf[24]),
        int(buf[26]),
    )


# ---- the loop body ------------------------------------------------------------------------------


@kernel(inline="always")
def _sample(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    on: int,
    ogp: int,
    ogs: int,
    oap: int,
    oas: int,
    osd: int,
    olp: int,
    ols: int,
    ozgp: int,
    ozgs: int,
    ozap: int,
    ozas: int,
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

    Every switch and parameter is read into a local first, unconditionally: an array read only
    on some paths (``still and buf[on + ...]``) keeps numba from pruning the reference counting of
    every array inlined here, which costs two atomic operations per array per sample.
    """
    kalman, lowpass, literal, zvc = _switches(token)
    deadband_on = literal
    zero_vel = zvc and not literal
    upd = still and zvc
    gravity = buf[on + N_GRAV]
    th = buf[on + N_DB_TH]
    tilt_gravity = buf[ogp + GP_TILT] > 0.0
    gamma = buf[ogp + GP_GAMMA]
    rg0 = buf[ogp + GP_R]
    rg1 = buf[ogp + GP_R + 1]
    rg2 = buf[ogp + GP_R + 2]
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
            buf, ogs, t, p, q, r, upd, tilt_roll, tilt_pitch, tilt_gravity, gamma, rg0, rg1, rg2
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
    kf = 1.0 if _switches(token)[0] else 0.0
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
    on: int,
    odp: int,
    ods: int,
    ogp: int,
    ogs: int,
    oap: int,
    oas: int,
    osd: int,
    olp: int,
    ols: int,
    ozgp: int,
    ozgs: int,
    ozap: int,
    ozas: int,
    t: float,
    g0: float,
    g1: float,
    g2: float,
    f0: float,
    f1: float,
    f2: float,
) -> tuple[bool, tuple[float, ...]]:
    """Detector step, onset rule, tilt of the run so far, then :func:`_sample`: (still, its outputs)."""
    in_static = buf[ods + DS_K] < buf[on + N_CALHI]
    tilt_on = _switches(token)[3] & (buf[ogp + GP_TILT] > 0.0)
    min_len = buf[on + N_MINLEN]
    run = buf[on + N_RUN]
    ts0 = buf[on + N_TS]
    ts1 = buf[on + N_TS + 1]
    ts2 = buf[on + N_TS + 2]
    tn = buf[on + N_TN]
    mu0 = buf[on + N_MU0]
    mu1 = buf[on + N_MU0 + 1]
    mu2 = buf[on + N_MU0 + 2]
    raw = detect_step(buf, odp, buf, ods, g0, g1, g2, f0, f1, f2)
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
        on,
        ogp,
        ogs,
        oap,
        oas,
        osd,
        olp,
        ols,
        ozgp,
        ozgs,
        ozap,
        ozas,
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
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
    inputs: NDArray[np.float64],
) -> None:
    """Write one sample's outputs; ``inputs`` (n, 12: filter inputs, then bias states) when it has rows."""
    pos[k, 0], pos[k, 1], pos[k, 2] = out[0], out[1], out[2]
    vel[k, 0], vel[k, 1], vel[k, 2] = out[3], out[4], out[5]
    euler[k, 0], euler[k, 1], euler[k, 2] = out[6], out[7], out[8]
    gbias[k, 0], gbias[k, 1], gbias[k, 2] = b0 + biases[0], b1 + biases[1], b2 + biases[2]
    abias[k, 0], abias[k, 1], abias[k, 2] = biases[3], biases[4], biases[5]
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
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
    inputs: NDArray[np.float64],
) -> None:
    """Pass B: gyro bias (trend knots, as np.interp; mu_0 without knots), then :func:`_sample` per sample.

    While stationary, roll and pitch are measured against the mean specific force of the whole
    stationary run (``run_tilt`` per run, runs ending at ``run_stop``).
    """
    on, _odp, _ods, ogp, ogs, oap, oas, osd, olp, ols, ozgp, ozgs, ozap, ozas = _offsets(buf)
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
            on,
            ogp,
            ogs,
            oap,
            oas,
            osd,
            olp,
            ols,
            ozgp,
            ozgs,
            ozap,
            ozas,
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
        _store(k, out, b0, b1, b2, _bias_states(token, buf, ogs, oas), pos, vel, euler, gbias, abias, inputs)


@kernel
def causal_kernel(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    t_s: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    still_out: NDArray[np.bool_],
    pos: NDArray[np.float64],
    vel: NDArray[np.float64],
    euler: NDArray[np.float64],
    gbias: NDArray[np.float64],
    abias: NDArray[np.float64],
    inputs: NDArray[np.float64],
) -> None:
    """The causal pipeline over a chunk of samples; ``buf`` carries everything to the next chunk."""
    on, odp, ods, ogp, ogs, oap, oas, osd, olp, ols, ozgp, ozgs, ozap, ozas = _offsets(buf)
    for k in range(t_s.shape[0]):
        res = _causal_sample(
            token,
            buf,
            on,
            odp,
            ods,
            ogp,
            ogs,
            oap,
            oas,
            osd,
            olp,
            ols,
            ozgp,
            ozgs,
            ozap,
            ozas,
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
        _store(
            k,
            out,
            buf[on + N_MU0],
            buf[on + N_MU0 + 1],
            buf[on + N_MU0 + 2],
            _bias_states(token, buf, ogs, oas),
            pos,
            vel,
            euler,
            gbias,
            abias,
            inputs,
        )


@kernel
def causal_one(
    token: NDArray[np.float64],
    buf: NDArray[np.float64],
    t: float,
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
) -> int:
    """One sample of :func:`causal_kernel` for per-sample streaming (one small call from Python).

    ``gyro_b``, ``accel_b``: (3,) float64 (the caller checks shapes). Writes pos (3), vel (3),
    euler (3) to the nav block at ``N_OUT`` and returns 1 when at rest, 0 when moving; a
    non-finite input leaves ``buf`` untouched and returns -1.
    """
    bad = not math.isfinite(t)
    for i in range(3):
        bad = bad or not (math.isfinite(gyro_b[i]) and math.isfinite(accel_b[i]))
    if bad:
        return -1
    on, odp, ods, ogp, ogs, oap, oas, osd, olp, ols, ozgp, ozgs, ozap, ozas = _offsets(buf)
    res = _causal_sample(
        token,
        buf,
        on,
        odp,
        ods,
        ogp,
        ogs,
        oap,
        oas,
        osd,
        olp,
        ols,
        ozgp,
        ozgs,
        ozap,
        ozas,
        t,
        gyro_b[0],
        gyro_b[1],
        gyro_b[2],
        accel_b[0],
        accel_b[1],
        accel_b[2],
    )
    out = res[1]
    buf[on + N_OUT], buf[on + N_OUT + 1], buf[on + N_OUT + 2] = out[0], out[1], out[2]
    buf[on + N_OUT + 3], buf[on + N_OUT + 4], buf[on + N_OUT + 5] = out[3], out[4], out[5]
    buf[on + N_OUT + 6], buf[on + N_OUT + 7], buf[on + N_OUT + 8] = out[6], out[7], out[8]
    return 1 if res[0] else 0


# ---- Python side: settings -> buffer, the two passes ------------------------------------------


def _buffer(
    calib: Calibration,
    m: Method,
    s: NavSettings,
    *,
    window: int,
    min_len: int,
    cal_hi: int,
    rate_hz: float,
    zvc_window: int,
    mu0_w: FloatArray | None = None,
) -> FloatArray:
    """The navigation buffer before the first sample: every stage's parameters and initial state."""
    literal = m.zvc and s.zvc.mode == "literal"
    nav = np.zeros(NAV_SIZE)
    nav[N_DB_TH] = s.zvc.velocity_threshold_mps
    nav[N_GRAV] = calib.gravity_mps2
    nav[N_MU0 : N_MU0 + 3] = calib.gyro_bias_b_radps
    nav[N_CALHI] = cal_hi
    nav[N_MINLEN] = min_len
    blocks: dict[str, FloatArray] = {
        "nav": nav,
        "detector_p": detector_params(calib, s.stationary, window),
        "detector_s": detector_state(window),
        "gyro_p": gyro_params(calib, s.gyro_kf),
        "gyro_s": initial_gyro_state(calib, s.gyro_kf),
        "accel_p": accel_params(calib, s.accel_kf),
        "accel_s": initial_accel_state(calib, s.accel_kf),
        "strapdown": strapdown_state(calib.euler0_rad),
    }
    if m.lowpass:
        lp = lowpass_params(rate_hz, s.lpf)
        blocks |= {"lowpass_p": lp, "lowpass_s": lowpass_state(lp)}
    if literal:  # paper Alg. 2: thresholds from the static noise (line 7)
        th_rate = s.zvc.threshold_factor * np.sqrt(calib.gyro_var_b)
        blocks |= {
            "alg2_rate_p": alg2_params(calib.gyro_bias_b_radps, th_rate, zvc_window),
            "alg2_rate_s": alg2_state(zvc_window),
        }
        if mu0_w is not None:
            nav[N_LITERAL_ACCEL] = 1.0
            th_w = s.zvc.threshold_factor * np.sqrt(calib.accel_var_b)
            blocks |= {
                "alg2_accel_p": alg2_params(mu0_w, th_w, zvc_window),
                "alg2_accel_s": alg2_state(zvc_window),
            }
    return Blocks(**blocks).pack()


class _Outputs:
    """The per-sample outputs of a pass (and, on request, the filters' inputs and bias states)."""

    def __init__(self, n: int, intermediates: bool) -> None:
        self.pos, self.vel, self.euler, self.gbias, self.abias = (np.empty((n, 3)) for _ in range(5))
        self.inputs = np.empty((n if intermediates else 0, 12))
        self.kept = intermediates
        self.still = np.empty(n, dtype=np.bool_)


def _literal_static_mean(run: object, cal_hi: int) -> FloatArray:
    """Alg. 2's mu_0 of the world acceleration: its mean over the static period (a first pass)."""
    out = run(cal_hi)  # type: ignore[operator]
    return np.asarray(out.inputs[:, 3:6].mean(axis=0), dtype=np.float64)


def _offline(
    log: ImuLog, calib: Calibration, m: Method, s: NavSettings, cal_hi: int, intermediates: bool
) -> Trajectory:
    """Passes A (detector), B (per sample) and C (detrending) over the whole log."""
    t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    n = t.size
    w = window_samples(t, s.stationary.window_s)
    min_len = min_run_samples(t, s.stationary)
    raw = np.empty(n, dtype=np.bool_)
    detect_kernel(gyro, accel, detector_params(calib, s.stationary, w), detector_state(w), raw)  # pass A
    still = np.empty(n, dtype=np.bool_)
    centre_mask_kernel(raw, w, min_len, cal_hi, still)
    del raw
    offline_zvc = m.zvc and m.detrend and s.zvc.detrend
    knot_t, knot_b = np.empty(0), np.empty((0, 3))
    extra: dict[str, object] = {}
    if offline_zvc:
        min_n = max(2, round(s.zvc.min_period_s * _rate(t)))
        knot_t, knot_b = bias_knots(t, gyro, still, min_n, w // 2)
        if s.zvc.pose_accel_bias:  # beyond the paper: accelerometer bias from rest poses
            accel, calib, extra["pose_accel_bias"] = correct_accel_bias(
                t, gyro, accel, still, knot_t, knot_b, calib, min_n, w // 2
            )
    runs = run_bounds(still)
    tilts = run_tilts(np.ascontiguousarray(accel), runs)
    stops = np.ascontiguousarray(runs[:, 1])
    zvc_window = window_samples(t, s.zvc.window_s)
    token = method_token(m, s)

    def run(stop: int, mu0_w: FloatArray | None = None, keep: bool = intermediates) -> _Outputs:
        buf = _buffer(
            calib,
            m,
            s,
            window=w,
            min_len=min_len,
            cal_hi=cal_hi,
            rate_hz=_rate(t),
            zvc_window=zvc_window,
            mu0_w=mu0_w,
        )
        o = _Outputs(stop, keep)
        offline_kernel(
            token,
            buf,
            t[:stop],
            gyro[:stop],
            accel[:stop],
            still[:stop],
            knot_t,
            knot_b,
            stops,
            tilts,
            o.pos,
            o.vel,
            o.euler,
            o.gbias,
            o.abias,
            o.inputs,
        )
        return o

    mu0_w = None
    if m.zvc and s.zvc.mode == "literal":
        mu0_w = _literal_static_mean(lambda stop: run(stop, None, True), cal_hi)
    o = run(n, mu0_w)
    if offline_zvc and s.zvc.mode == "zupt":
        detrend_kernel(t, still, o.vel, o.pos)  # pass C
    o.still = still
    return _trajectory(log, calib, m, o, False, {**extra, "zvc_mode": s.zvc.mode})


def _rate(t_s: FloatArray) -> float:
    """Median sample rate, Hz."""
    return 1.0 / float(np.median(np.diff(t_s)))


def causal_buffer(
    log: ImuLog, calib: Calibration, method: Method, settings: NavSettings, cal_hi: int
) -> tuple[FloatArray, FloatArray]:
    """The method's token and causal navigation buffer before sample 0 of ``log``.

    Windows come from the static period's median step; ``log[:cal_hi]`` is the static period
    (known once calibration ends, as in the Navigator).
    """
    token = method_token(method, settings)
    s = settings
    dt = float(np.median(np.diff(log.t_s[: max(cal_hi, 2)])))
    w = max(2, round(s.stationary.window_s / dt))
    min_len = max(1, round(s.stationary.min_stationary_s / dt))
    zvc_window = max(2, round(s.zvc.window_s / dt))

    def buffer(mu0_w: FloatArray | None) -> FloatArray:
        return _buffer(
            calib,
            method,
            s,
            window=w,
            min_len=min_len,
            cal_hi=cal_hi,
            rate_hz=1.0 / dt,
            zvc_window=zvc_window,
            mu0_w=mu0_w,
        )

    if not (method.zvc and s.zvc.mode == "literal"):
        return token, buffer(None)

    def first_pass(stop: int) -> _Outputs:
        o = _Outputs(stop, True)
        causal_kernel(
            token,
            buffer(None),
            log.t_s[:stop],
            log.gyro_b_radps[:stop],
            log.accel_b_mps2[:stop],
            o.still,
            o.pos,
            o.vel,
            o.euler,
            o.gbias,
            o.abias,
            o.inputs,
        )
        return o

    return token, buffer(_literal_static_mean(first_pass, cal_hi))


def run_causal(
    token: FloatArray,
    buf: FloatArray,
    t_s: FloatArray,
    gyro_b: FloatArray,
    accel_b: FloatArray,
    intermediates: bool = False,
) -> _Outputs:
    """The causal kernel over one chunk, with ``buf`` carried on (in place)."""
    o = _Outputs(t_s.size, intermediates)
    causal_kernel(
        token, buf, t_s, gyro_b, accel_b, o.still, o.pos, o.vel, o.euler, o.gbias, o.abias, o.inputs
    )
    return o


def _trajectory(
    log: ImuLog, calib: Calibration, m: Method, o: _Outputs, causal: bool, extra: dict[str, object]
) -> Trajectory:
    rate = accel_w = None
    if o.kept:  # what the filters integrated, less their own bias states
        rate = hand_over(o.inputs[:, 0:3] - o.inputs[:, 6:9])
        accel_w = hand_over(o.inputs[:, 3:6] - o.inputs[:, 9:12])
    return Trajectory(
        t_s=log.t_s,
        pos_w_m=hand_over(o.pos),
        vel_w_mps=hand_over(o.vel),
        euler_rad=hand_over(o.euler),
        stationary=hand_over(o.still),
        method=m.name,
        gyro_bias_b_radps=hand_over(o.gbias),
        accel_bias_w_mps2=hand_over(o.abias) if m.kalman else None,
        compensated_rate_b_radps=rate,
        compensated_accel_w_mps2=accel_w,
        calibration=calib,
        meta={**log.meta, **extra, "method": m.name, "causal": causal},
    )


def _trim_to_static(log: ImuLog, calib: Calibration) -> tuple[ImuLog, int]:
    """Start navigation at the static period's start; return the log and the period's end index."""
    lo = int(np.searchsorted(log.t_s, calib.start_s))
    hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    if lo > 0:
        log = log.slice(lo).with_meta(trimmed_before_s=calib.start_s)
    return log, hi - lo


def navigate(
    log: ImuLog,
    method: str = DEFAULT_METHOD,
    settings: NavSettings | None = None,
    *,
    static: tuple[float, float] | None = None,
    causal: bool = False,
    calibration: Calibration | None = None,
    intermediates: bool = False,
) -> Trajectory:
    """Drift-compensated trajectory of an IMU log.

    Parameters
    ----------
    log : ImuLog
    method : {"raw", "lpf", "kf", "kf-zvc"}
        See :mod:`imunav.methods`.
    settings : NavSettings, optional
    static : (start_s, stop_s), optional
        The static period to calibrate from; found automatically at the start when omitted.
        Navigation starts at its beginning.
    causal : bool
        Use only past samples at every step (trailing windows, mu_0 as the gyro bias, no
        detrending): exactly what the streaming :class:`~imunav.streaming.Navigator` computes.
    calibration : Calibration, optional
        A calibration made before (skips the static-period search).
    intermediates : bool
        Also return the body rate and world acceleration the filters integrated, less their
        bias states (``Trajectory.compensated_*``; the paper's Fig. 3-4).
    """
    s = settings or NavSettings()
    m = get_method(method)
    calib = calibration or calibrate(log, static, s.static)
    log, cal_hi = _trim_to_static(log, calib)
    if not causal:
        return _offline(log, calib, m, s, cal_hi, intermediates)
    token, buf = causal_buffer(log, calib, m, s, cal_hi)
    o = run_causal(token, buf, log.t_s, log.gyro_b_radps, log.accel_b_mps2, intermediates)
    return _trajectory(log, calib, m, o, True, {"zvc_mode": s.zvc.mode})
