"""navigate(): the stage order of the paper's pipeline, in one place.

calibrate (§2.2-2.3)  ->  stationary detection (Alg. 1)  ->  gyro bias (mu_0, or its trend)
->  [low-pass]  ->  gyro filters (eq. 4-7) / strapdown  ->  body-to-world + gravity (eq. 1-3)
->  [Alg. 2 literal]  ->  accelerometer filters (eq. 8-11) / integration
->  ZVC on velocity  ->  linear detrending (§2.3, offline)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imunav import fastpath
from imunav.calibrate import StaticSettings, calibrate
from imunav.frames import level_from_specific_force
from imunav.kalman import AccelKfSettings, GyroKfSettings, accel_filter, gyro_filter
from imunav.methods import DEFAULT_METHOD, get_method
from imunav.poses import correct_accel_bias
from imunav.records import Calibration, ImuLog, Trajectory
from imunav.stationary import (
    StationarySettings,
    detect_stationary,
    run_means,
    window_samples,
)
from imunav.strapdown import (
    LpfSettings,
    integrate_acceleration,
    integrate_attitude,
    lowpass,
    world_acceleration,
)
from imunav.zvc import (
    ZvcSettings,
    alg2_literal,
    bias_knots,
    detrend_velocity,
    integrate_velocity,
    literal_velocity_deadband,
    trend_from_knots,
)


@dataclass(frozen=True)
class NavSettings:
    """All stage settings, with the paper's defaults where it gives them."""

    static: StaticSettings = field(default_factory=StaticSettings)
    stationary: StationarySettings = field(default_factory=StationarySettings)
    gyro_kf: GyroKfSettings = field(default_factory=GyroKfSettings)
    accel_kf: AccelKfSettings = field(default_factory=AccelKfSettings)
    zvc: ZvcSettings = field(default_factory=ZvcSettings)
    lpf: LpfSettings = field(default_factory=LpfSettings)


def _trim_to_static(log: ImuLog, calib: Calibration) -> tuple[ImuLog, int, int]:
    """Start navigation at the static period's start; return the log and the period's index range."""
    lo = int(np.searchsorted(log.t_s, calib.start_s))
    hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    if lo > 0:
        log = log.slice(lo).with_meta(trimmed_before_s=calib.start_s)
    return log, 0, hi - lo


def navigate(
    log: ImuLog,
    method: str = DEFAULT_METHOD,
    settings: NavSettings | None = None,
    *,
    static: tuple[float, float] | None = None,
    causal: bool = False,
    calibration: Calibration | None = None,
) -> Trajectory:
    """Drift-compensated trajectory of an IMU log.

    The kf methods (ZVC mode "zupt", no low-pass) run the same stages fused in numba
    (:mod:`imunav.fastpath`); :func:`navigate_staged` is the stage-by-stage oracle they are
    tested against. Parameters as :func:`navigate_staged`.
    """
    s = settings or NavSettings()
    m = get_method(method)
    if m.kalman and not m.lowpass and s.zvc.mode == "zupt":
        calib = calibration or calibrate(log, static, s.static)
        log, _cal_lo, cal_hi = _trim_to_static(log, calib)
        if causal:
            return fastpath.navigate_causal(log, calib, m, s, cal_hi)
        return fastpath.navigate_offline(log, calib, m, s, cal_hi)
    return navigate_staged(log, method, settings, static=static, causal=causal, calibration=calibration)


def navigate_staged(
    log: ImuLog,
    method: str = DEFAULT_METHOD,
    settings: NavSettings | None = None,
    *,
    static: tuple[float, float] | None = None,
    causal: bool = False,
    calibration: Calibration | None = None,
) -> Trajectory:
    """Drift-compensated trajectory of an IMU log, one stage at a time over whole arrays.

    Parameters
    ----------
    log : ImuLog
    method : {"raw", "lpf", "kf", "kf-zvc"}
    settings : NavSettings, optional
    static : (start_s, stop_s), optional
        The static period to calibrate from; found automatically at the start when omitted.
        Navigation starts at its beginning.
    causal : bool
        Use only past samples at every step (trailing windows, constant bias, no detrending).
        For the kf methods :func:`navigate` then computes exactly what the streaming
        :class:`~imunav.streaming.Navigator` does (rules in :mod:`imunav.fastpath`); this staged
        version sizes windows with the whole log's median step and delays onsets per run.
    calibration : Calibration, optional
        A calibration made before (skips the static-period search).
    """
    s = settings or NavSettings()
    m = get_method(method)
    calib = calibration or calibrate(log, static, s.static)
    log, cal_lo, cal_hi = _trim_to_static(log, calib)
    t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2

    # Alg. 1: where is the body at rest? (always computed: it is reported for every method)
    still = detect_stationary(t, gyro, accel, calib, s.stationary, centered=not causal).copy()
    still[cal_lo:cal_hi] = True

    # gyro bias: mu_0, or (offline, detrend) its linear trend between stationary periods
    offline_zvc = m.zvc and m.detrend and s.zvc.detrend and not causal
    min_n = max(2, round(s.zvc.min_period_s * log.rate_hz))
    margin = window_samples(t, s.stationary.window_s) // 2  # run edges a centred window may blur
    if offline_zvc:
        knot_t, knot_b = bias_knots(t, gyro, still, min_n, margin)
        bias_b = trend_from_knots(t, knot_t, knot_b, calib.gyro_bias_b_radps)
    else:
        bias_b = np.broadcast_to(calib.gyro_bias_b_radps, gyro.shape)
    rate_b = gyro - bias_b
    extra: dict[str, object] = {}
    if offline_zvc and s.zvc.pose_accel_bias:  # beyond the paper: bias from poses (imunav.poses)
        accel, calib, extra["pose_accel_bias"] = correct_accel_bias(
            t, gyro, accel, still, knot_t, knot_b, calib, min_n, margin
        )

    if m.lowpass:
        rate_b = lowpass(t, rate_b, s.lpf)
        accel = lowpass(t, accel, s.lpf)
    literal = m.zvc and s.zvc.mode == "literal"
    zvc_window = window_samples(t, s.zvc.window_s)
    if literal:
        th = s.zvc.threshold_factor * np.sqrt(calib.gyro_var_b)
        rate_b = alg2_literal(rate_b, calib.gyro_bias_b_radps, th, zvc_window)

    # attitude: gyro filters (eq. 4-7) or plain strapdown
    gyro_bias_state = np.zeros_like(rate_b)
    if m.kalman:
        tilt = level_from_specific_force(run_means(accel, still, causal=causal))[:, :2]
        euler, gyro_bias_state, _st = gyro_filter(t, rate_b, tilt, still, calib, s.gyro_kf, use_updates=m.zvc)
    else:
        euler = integrate_attitude(t, rate_b, calib.euler0_rad)

    # eq. (1)-(3): specific force to world, gravity removed
    acc_w = world_acceleration(t, euler, rate_b - gyro_bias_state, accel, calib.gravity_mps2)
    if literal:
        mu0_w = acc_w[cal_lo:cal_hi].mean(axis=0)
        th_w = s.zvc.threshold_factor * np.sqrt(calib.accel_var_b)
        acc_w = alg2_literal(acc_w, mu0_w, th_w, zvc_window)

    # position and velocity: accelerometer filters (eq. 8-11) or plain integration
    accel_bias_w = None
    if m.kalman:
        pos, vel, accel_bias_w, _st = accel_filter(t, acc_w, still, calib, s.accel_kf, use_updates=m.zvc)
    else:
        vel, pos = integrate_acceleration(t, acc_w)

    if m.zvc:
        if literal:
            vel = literal_velocity_deadband(vel, s.zvc.velocity_threshold_mps)
            pos = integrate_velocity(t, vel)
        elif m.detrend and s.zvc.detrend and not causal:
            vel = detrend_velocity(t, vel, still)
            pos = integrate_velocity(t, vel)
        else:
            vel = vel.copy()
            vel[still] = 0.0

    return Trajectory(
        t_s=t,
        pos_w_m=pos,
        vel_w_mps=vel,
        euler_rad=euler,
        stationary=still,
        method=m.name,
        gyro_bias_b_radps=bias_b + gyro_bias_state,
        accel_bias_w_mps2=accel_bias_w,
        calibration=calib,
        meta={**log.meta, **extra, "method": m.name, "causal": causal, "zvc_mode": s.zvc.mode},
    )
