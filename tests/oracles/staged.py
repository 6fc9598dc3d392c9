"""The staged oracle: the whole pipeline one stage at a time over whole arrays, with numpy and scipy.

Plain, obviously-correct, slow on purpose: the fused numba path (:func:`imunav.pipeline.navigate`
and the streaming :class:`~imunav.streaming.Navigator`) must give these numbers to ~1e-9 for every
method, setting and rule (offline and causal). It uses from ``src/`` only what is not part of the
fused loop: settings, calibration, the bias knots and the rest-pose accelerometer bias (imunav.bias),
the window sizes, and the thresholds and noise values the settings give.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal
from scipy.spatial.transform import Rotation

from imunav._types import BoolArray, FloatArray
from imunav.bias import bias_knots, correct_accel_bias
from imunav.calibrate import calibrate
from imunav.frames import euler_to_rotation, level_from_specific_force, rotation_to_euler
from imunav.kalman import accel_noise, gyro_noise
from imunav.methods import get_method
from imunav.records import Calibration, ImuLog
from imunav.settings import NavSettings
from imunav.stationary import min_run_samples, thresholds, window_samples
from oracles.kalman import accel_kf_reference, gyro_kf_reference


@dataclass
class OracleResult:
    """What the oracle computes (arrays over the navigated samples)."""

    t_s: FloatArray
    stationary: BoolArray
    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    euler_rad: FloatArray
    gyro_bias_b_radps: FloatArray
    accel_bias_w_mps2: FloatArray | None
    calibration: Calibration


# ---- stage by stage ----------------------------------------------------------------------------


def trailing_mean_var(x: FloatArray, window: int) -> tuple[FloatArray, FloatArray]:
    """Mean and population variance of each column over the min(k + 1, window) samples up to k."""
    n = x.shape[0]
    c1 = np.vstack((np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)))
    c2 = np.vstack((np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)))
    k = np.arange(n)
    lo = np.maximum(0, k - window + 1)
    cnt = (k + 1 - lo)[:, None].astype(np.float64)
    mean = (c1[k + 1] - c1[lo]) / cnt
    var = np.maximum((c2[k + 1] - c2[lo]) / cnt - mean * mean, 0.0)
    return mean, var


def trailing_detector(log: ImuLog, calib: Calibration, s: NavSettings, window: int) -> BoolArray:
    """Paper Alg. 1 (+ the window means of ``detector="std+mean"``), or SHOE/ARED/MAG/MBGTD, trailing."""
    g, f = log.gyro_b_radps, log.accel_b_mps2
    sig = np.column_stack(
        (
            g - calib.gyro_bias_b_radps,
            f - calib.accel_mean_b_mps2,
            np.linalg.norm(f, axis=1) - calib.gravity_mps2,
        )
    )
    mean, var = trailing_mean_var(sig, window)
    th = thresholds(calib, s.stationary)
    detector = s.stationary.detector
    # Skog et al. 2010's statistics, normalised by the same thresholds (imunav.stationary)
    rate_energy = np.sum((var[:, :3] + mean[:, :3] ** 2) / th.gyro_std_radps**2, axis=1)
    if detector == "ared":
        return np.asarray(rate_energy < 3.0, dtype=bool)
    if detector == "mag":
        return np.asarray((var[:, 6] + mean[:, 6] ** 2) / th.accel_norm_mps2**2 < 1.0, dtype=bool)
    if detector == "mbgtd":
        return graph_detector(f / th.accel_std_mps2, window)
    if detector == "shoe":
        force_var = np.sum(var[:, 3:6] / th.accel_std_mps2**2, axis=1)
        gap = np.linalg.norm(mean[:, 3:6] + calib.accel_mean_b_mps2, axis=1) - calib.gravity_mps2
        shoe = rate_energy + force_var + gap**2 / np.mean(th.accel_std_mps2**2)
        return np.asarray(shoe < 6.0, dtype=bool)
    std = np.sqrt(var)
    still = np.all(std[:, :3] < th.gyro_std_radps, axis=1) & np.all(std[:, 3:6] < th.accel_std_mps2, axis=1)
    if detector == "std+mean":
        still &= np.all(np.abs(mean[:, :3]) < th.gyro_mean_radps, axis=1)
        still &= np.abs(mean[:, 6]) < th.accel_norm_mps2
    return np.asarray(still, dtype=bool)


def graph_detector(f_th: FloatArray, window: int) -> BoolArray:
    """MBGTD (imunav.graph_detector): per trailing window of the specific force in thresholds, the
    largest mean distance between the samples before and after a split (each part >= n // 4)."""
    still = np.empty(f_th.shape[0], dtype=bool)
    for k in range(f_th.shape[0]):
        x = f_th[max(0, k - window + 1) : k + 1]
        n = x.shape[0]
        q = max(1, n // 4)
        if n < 2:
            still[k] = True
            continue
        d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
        c = d.cumsum(axis=0).cumsum(axis=1)  # c[i, j] = sum of d[:i + 1, :j + 1]
        split = np.arange(q, n - q + 1)
        cross = (c[split - 1, n - 1] - c[split - 1, split - 1]) / (split * (n - split))  # d[:s, s:]
        still[k] = cross.max() < 1.5
    return still


def runs_of(mask: BoolArray) -> list[tuple[int, int]]:
    """(start, stop) of the True runs."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def centred_mask(raw: BoolArray, window: int, min_len: int, cal_hi: int) -> BoolArray:
    """Offline: first windows take the first full one, moved back by w // 2, short runs removed."""
    n = raw.size
    still = raw.copy()
    still[: window - 1] = raw[window - 1] if n >= window else False
    shift = window // 2
    still = np.concatenate((still[shift:], np.repeat(still[-1:], shift)))[:n]
    for a, b in runs_of(still):
        if b - a < min_len:
            still[a:b] = False
    still[:cal_hi] = True
    return still


def onset_mask(raw: BoolArray, min_len: int, cal_hi: int) -> BoolArray:
    """Causal: at rest once the last ``min_len`` samples all were (the static period counts)."""
    still = np.zeros(raw.size, dtype=bool)
    run = 0
    for k in range(raw.size):
        rest = k < cal_hi or bool(raw[k])
        run = run + 1 if rest else 0
        still[k] = k < cal_hi or (bool(raw[k]) and run >= min_len)
    return still


def run_means(x: FloatArray, still: BoolArray, *, causal: bool) -> FloatArray:
    """Mean of x over each stationary run: the whole run (offline) or the run so far (causal)."""
    out = np.zeros_like(x)
    for a, b in runs_of(still):
        if causal:
            out[a:b] = np.cumsum(x[a:b], axis=0) / np.arange(1, b - a + 1)[:, None]
        else:
            out[a:b] = x[a:b].mean(axis=0)
    return out


def lowpass(x: FloatArray, rate_hz: float, s: NavSettings) -> FloatArray:
    """Causal Butterworth, started in steady state on the first sample (scipy)."""
    cutoff = min(s.lpf.cutoff_hz, 0.45 * rate_hz)
    sos = signal.butter(s.lpf.order, cutoff, fs=rate_hz, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None] * x[0][None, None, :]
    y, _ = signal.sosfilt(sos, x, axis=0, zi=zi)
    return np.asarray(y, dtype=np.float64)


def alg2_literal(x: FloatArray, mu0: FloatArray, threshold: FloatArray, window: int) -> FloatArray:
    """Paper Alg. 2 as printed: moving mean of the previous samples, +-|mu_0| by its sign, dead band."""
    padded = np.vstack((np.zeros((1, x.shape[1])), x[:-1]))
    mean, _ = trailing_mean_var(padded, window)
    out = x - np.sign(mean) * np.abs(mu0)
    out[np.abs(out) < threshold] = 0.0
    return out


def integrate_attitude(t_s: FloatArray, rate_b: FloatArray, euler0: FloatArray) -> FloatArray:
    """Exact rotation increments: rot_k = rot_{k-1} exp(rate_k dt_k)."""
    rot = euler_to_rotation(euler0)
    out = np.empty((t_s.size, 3))
    out[0] = rotation_to_euler(rot)
    for k in range(1, t_s.size):
        rot = rot * Rotation.from_rotvec(rate_b[k] * (t_s[k] - t_s[k - 1]))
        out[k] = rotation_to_euler(rot)
    return out


def world_acceleration(
    t_s: FloatArray, euler: FloatArray, rate_b: FloatArray, accel_b: FloatArray, g: float
) -> FloatArray:
    """rot_wb(euler_{k-1}) exp(rate_k dt_k / 2) f_k - [0, 0, g] (eq. 1, 3); sample 0: its own attitude."""
    dt = np.diff(t_s)
    mid = euler_to_rotation(euler[:-1]) * Rotation.from_rotvec(0.5 * rate_b[1:] * dt[:, None])
    rot = Rotation.concatenate([euler_to_rotation(euler[:1]), mid])
    acc = np.asarray(rot.apply(np.array(accel_b)), dtype=np.float64)
    acc[:, 2] -= g
    return acc


def integrate_velocity(t_s: FloatArray, vel: FloatArray) -> FloatArray:
    """Trapezoid rule from the origin."""
    pos = np.zeros_like(vel)
    pos[1:] = np.cumsum(0.5 * np.diff(t_s)[:, None] * (vel[1:] + vel[:-1]), axis=0)
    return pos


def integrate_acceleration(t_s: FloatArray, acc_w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """v_k = v_{k-1} + a_k dt_k from rest, then the trapezoid rule."""
    vel = np.zeros_like(acc_w)
    vel[1:] = np.cumsum(acc_w[1:] * np.diff(t_s)[:, None], axis=0)
    return vel, integrate_velocity(t_s, vel)


def detrend_velocity(t_s: FloatArray, vel: FloatArray, still: BoolArray, max_s: float) -> FloatArray:
    """Per moving segment ending at rest and at most ``max_s`` long: remove its end velocity as a
    ramp from the last rest sample."""
    out = vel.copy()
    n = t_s.size
    for a, b in runs_of(~still):
        if b >= n:
            continue
        t0 = t_s[a - 1] if a > 0 else t_s[0]
        t1 = t_s[b - 1]
        if 0 < t1 - t0 <= max_s:
            out[a:b] -= ((t_s[a:b] - t0) / (t1 - t0))[:, None] * out[b - 1]
    out[still] = 0.0
    return out


# ---- the pipeline ------------------------------------------------------------------------------


def navigate_oracle(
    log: ImuLog,
    method: str = "kf-zvc",
    settings: NavSettings | None = None,
    *,
    static: tuple[float, float] | None = None,
    causal: bool = False,
    calibration: Calibration | None = None,
) -> OracleResult:
    """What ``imunav.navigate`` must return, computed one stage at a time."""
    s = settings or NavSettings()
    m = get_method(method)
    calib = calibration or calibrate(log, static, s.static)
    lo = int(np.searchsorted(log.t_s, calib.start_s))
    hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    log = log.slice(lo) if lo > 0 else log
    cal_hi = hi - lo
    t, gyro, accel = log.t_s, np.array(log.gyro_b_radps), np.array(log.accel_b_mps2)
    if causal:  # windows from the static period's median step
        dt = float(np.median(np.diff(t[: max(cal_hi, 2)])))
        w = max(2, round(s.stationary.window_s / dt))
        min_len = max(1, round(s.stationary.min_stationary_s / dt))
        zvc_window = max(2, round(s.zvc.window_s / dt))
    else:
        dt = float(np.median(np.diff(t)))
        w = window_samples(t, s.stationary.window_s)
        min_len = min_run_samples(t, s.stationary)
        zvc_window = window_samples(t, s.zvc.window_s)
    raw = trailing_detector(log, calib, s, w)
    still = onset_mask(raw, min_len, cal_hi) if causal else centred_mask(raw, w, min_len, cal_hi)

    bias_b = np.broadcast_to(calib.gyro_bias_b_radps, gyro.shape).copy()
    offline_zvc = m.zvc and m.detrend and s.zvc.detrend and not causal
    if offline_zvc:
        min_n = max(2, round(s.zvc.min_period_s * (1.0 / dt)))
        knot_t, knot_b = bias_knots(t, gyro, still, min_n, w // 2)
        if knot_t.size:
            bias_b = np.column_stack([np.interp(t, knot_t, knot_b[:, i]) for i in range(3)])
        if s.zvc.pose_accel_bias:
            accel, calib, _ = correct_accel_bias(t, gyro, accel, still, knot_t, knot_b, calib, min_n, w // 2)
    rate_b = gyro - bias_b
    if m.lowpass:
        rate_b = lowpass(rate_b, 1.0 / dt, s)
        accel = lowpass(accel, 1.0 / dt, s)
    literal = m.zvc and s.zvc.mode == "literal"
    if literal:
        rate_b = alg2_literal(
            rate_b, calib.gyro_bias_b_radps, s.zvc.threshold_factor * np.sqrt(calib.gyro_var_b), zvc_window
        )

    gbias_state = np.zeros_like(rate_b)
    if m.kalman:  # paper eq. (4)-(7)
        tilt = level_from_specific_force(run_means(accel, still, causal=causal))
        r_meas, P0 = gyro_noise(calib, s.gyro_kf)
        euler, gbias_state = gyro_kf_reference(
            t,
            rate_b,
            tilt,
            still,
            use_updates=m.zvc,
            tilt_from_gravity=s.gyro_kf.tilt_source == "gravity",
            gamma=s.gyro_kf.gamma,
            r_meas=r_meas,
            angle0=calib.euler0_rad,
            P0=P0,
            accel_b=accel,
            motion=s.gyro_kf,
            force_mps2=calib.gravity_mps2,
        )
    else:
        euler = integrate_attitude(t, rate_b, calib.euler0_rad)
    acc_w = world_acceleration(t, euler, rate_b - gbias_state, accel, calib.gravity_mps2)
    if literal:
        mu0_w = acc_w[:cal_hi].mean(axis=0)
        acc_w = alg2_literal(acc_w, mu0_w, s.zvc.threshold_factor * np.sqrt(calib.accel_var_b), zvc_window)
    abias = None
    if m.kalman:  # paper eq. (8)-(11)
        r_pos, P0a = accel_noise(calib, s.accel_kf)
        pos, vel, abias = accel_kf_reference(
            t,
            acc_w,
            still,
            use_updates=m.zvc,
            beta=s.accel_kf.beta,
            r_pos=r_pos,
            r_zupt=s.accel_kf.zupt_std_mps**2,
            P0=P0a,
        )
    else:
        vel, pos = integrate_acceleration(t, acc_w)
    if literal:
        vel = np.where(np.abs(vel) < s.zvc.velocity_threshold_mps, 0.0, vel)
        pos = integrate_velocity(t, vel)
    elif m.zvc and offline_zvc:
        vel = detrend_velocity(t, vel, still, s.zvc.max_detrend_s)
        pos = integrate_velocity(t, vel)
    elif m.zvc:
        vel = vel.copy()
        vel[still] = 0.0
    return OracleResult(t, still, pos, vel, euler, bias_b + gbias_state, abias, calib)
