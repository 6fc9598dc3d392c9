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
(zvc.detrend, §2.3, segments up to max_detrend_s). Causal (``causal=True`` and the streaming
Navigator): one pass of :func:`_causal_sample` = detector step -> onset rule -> :func:`_sample`.

Every stage owns its parameters and state (small float64 arrays, layouts in its module). They
travel together in one buffer (:class:`Blocks`: a header of (start, stop) offsets, then each
block), so a log can be cut into chunks (or single samples) anywhere with identical numbers and
one streaming call passes a single array. Causal rules: windows are sized with the median step of
the static period; the detector at sample k uses the min(k + 1, w) samples up to k; samples of the
static period are at rest; roll and pitch are measured against the mean specific force of the
stationary run so far; the gyro bias is mu_0; no detrending.
"""

from __future__ import annotations

import warnings

import numpy as np

from imunav._types import BoolArray, FloatArray
from imunav.bias import bias_knots, correct_accel_bias
from imunav.calibrate import calibrate
from imunav.candidates import detector_windows, rest_candidates
from imunav.errors import ImuNavWarning
from imunav.gaps import end_at_gap
from imunav.kalman import (
    accel_params,
    gyro_params,
    initial_accel_state,
    initial_gyro_state,
    motion_gravity_counts,
)
from imunav.kalman.kernels import GYRO_STATE_SIZE
from imunav.methods import DEFAULT_METHOD, Method, get_method, resolve_method
from imunav.navbuffer import (
    B_GS,
    N_CALHI,
    N_DB_TH,
    N_GRAV,
    N_LITERAL_ACCEL,
    N_MINLEN,
    N_MU0,
    NAV_SIZE,
    Blocks,
    block,
    method_token,
)
from imunav.navloop import causal_kernel, offline_kernel
from imunav.plausibility import plausibility_warnings
from imunav.records import Calibration, ImuLog, Trajectory, hand_over
from imunav.runs import longest_run_s, run_bounds, run_tilts
from imunav.settings import NavSettings, aiding_text
from imunav.stationary import (
    detector_params,
    detector_state,
    steps_from_median,
    window_samples,
)
from imunav.strapdown import lowpass_params, lowpass_state, strapdown_state
from imunav.validity import validity_kernel, validity_params, validity_state
from imunav.zvc import alg2_params, alg2_state, detrend

__all__ = ["NavSettings", "causal_buffer", "navigate", "run_causal"]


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
        "validity_p": validity_params(calib, s.validity),
        "validity_s": validity_state(),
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
        self.pos_w, self.vel_w, self.euler_rad, self.gyro_bias_b, self.accel_bias_w = (
            np.empty((n, 3)) for _ in range(5)
        )
        self.inputs = np.empty((n if intermediates else 0, 12))
        self.kept = intermediates
        self.still = np.empty(n, dtype=np.bool_)
        self.unaided_s = np.empty(n)
        self.pos_std_w = np.empty((n, 3))
        self.gyro_s = np.zeros(GYRO_STATE_SIZE)  # the gyro filters' state after the pass

    def per_sample(self) -> tuple[FloatArray, ...]:
        """The output arrays in the order the kernels take them (after their inputs)."""
        return (
            self.pos_w,
            self.vel_w,
            self.euler_rad,
            self.gyro_bias_b,
            self.accel_bias_w,
            self.inputs,
            self.unaided_s,
            self.pos_std_w,
        )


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
    w, min_len = detector_windows(t, s, cal_hi, causal=False)
    still = rest_candidates(log, calib, s, cal_hi, causal=False)  # pass A
    offline_zvc = m.zvc and m.detrend and s.zvc.detrend
    knot_t, knot_b = np.empty(0), np.empty((0, 3))
    extra: dict[str, object] = {}
    if offline_zvc:
        min_n = max(2, steps_from_median(t, lambda dt: round(s.zvc.min_period_s * (1.0 / dt))))
        knot_t, knot_b = bias_knots(t, gyro, still, min_n, w // 2)
        if s.zvc.pose_accel_bias:  # beyond the paper: accelerometer bias from rest poses
            accel, calib, extra["pose_accel_bias"] = correct_accel_bias(
                t, gyro, accel, still, knot_t, knot_b, calib, min_n, w // 2
            )
    runs = run_bounds(still)
    tilts = run_tilts(np.ascontiguousarray(accel), runs)
    stops = np.ascontiguousarray(runs[:, 1])
    literal = m.zvc and s.zvc.mode == "literal"
    zvc_window = window_samples(t, s.zvc.window_s) if literal else 2  # (a full median costs ~20 ns/sample)
    rate_hz = _rate(t) if m.lowpass else 0.0
    token = method_token(m, s, detector=False)  # (pass B gets the mask)

    def run(stop: int, mu0_w: FloatArray | None = None, keep: bool = intermediates) -> _Outputs:
        buf = _buffer(
            calib,
            m,
            s,
            window=w,
            min_len=min_len,
            cal_hi=cal_hi,
            rate_hz=rate_hz,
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
            *o.per_sample(),
        )
        o.gyro_s = block(buf, B_GS).copy()
        return o

    mu0_w = None
    if m.zvc and s.zvc.mode == "literal":
        mu0_w = _literal_static_mean(lambda stop: run(stop, None, True), cal_hi)
    o = run(n, mu0_w)
    if offline_zvc and s.zvc.mode == "zupt":
        extra["detrending"] = detrend(t, still, o.vel_w, o.pos_w, s.zvc)  # pass C
    o.still = still
    return _trajectory(log, calib, m, s, o, False, {**extra, "zvc_mode": s.zvc.mode})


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
    w, min_len = detector_windows(log.t_s, s, cal_hi, causal=True)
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
        return run_causal(
            token, buffer(None), log.t_s[:stop], log.gyro_b_radps[:stop], log.accel_b_mps2[:stop], True
        )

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
    causal_kernel(token, buf, t_s, gyro_b, accel_b, o.still, *o.per_sample())
    o.gyro_s = block(buf, B_GS).copy()
    return o


def _trajectory(
    log: ImuLog,
    calib: Calibration,
    m: Method,
    s: NavSettings,
    o: _Outputs,
    causal: bool,
    extra: dict[str, object],
) -> Trajectory:
    rate = accel_w = None
    aided = m.kalman and s.gyro_kf.motion_gravity
    motion = {"motion_gravity": motion_gravity_counts(o.gyro_s)} if aided else {}
    if o.kept:  # what the filters integrated, less their own bias states
        rate = hand_over(o.inputs[:, 0:3] - o.inputs[:, 6:9])
        accel_w = hand_over(o.inputs[:, 3:6] - o.inputs[:, 9:12])
    return Trajectory(
        t_s=log.t_s,
        pos_w_m=hand_over(o.pos_w),
        vel_w_mps=hand_over(o.vel_w),
        euler_rad=hand_over(o.euler_rad),
        stationary=hand_over(o.still),
        method=m.name,
        gyro_bias_b_radps=hand_over(o.gyro_bias_b),
        accel_bias_w_mps2=hand_over(o.accel_bias_w) if m.kalman else None,
        compensated_rate_b_radps=rate,
        compensated_accel_w_mps2=accel_w,
        pos_std_m=hand_over(o.pos_std_w),
        unaided_s=hand_over(o.unaided_s),
        valid=s.validity.valid(o.unaided_s),
        calibration=calib,
        meta={**log.meta, **extra, "method": m.name, "causal": causal, "aiding": aiding_text(m, s), **motion},
    )


def _unaided(
    t_s: FloatArray, rested: BoolArray, calib: Calibration, s: NavSettings
) -> tuple[FloatArray, FloatArray]:
    """(unaided_s, pos_std_m of the error budget) for accepted rest updates ``rested``."""
    unaided, pos_std = np.empty(t_s.size), np.empty((t_s.size, 3))
    validity_kernel(validity_params(calib, s.validity), 0, validity_state(), 0, t_s, rested, unaided, pos_std)
    return unaided, pos_std


def _eskf(
    log: ImuLog, calib: Calibration, m: Method, s: NavSettings, cal_hi: int, causal: bool, intermediates: bool
) -> Trajectory:
    """The error-state filter on the detector's rest candidates (RTS-smoothed offline).

    ``intermediates``: the body rate and world acceleration less the filter's bias estimates
    (rate - bg; rot_wb (f - ba) - g), as the paper filters give theirs."""
    from imunav.candidates import rest_codes
    from imunav.frames import specific_force_to_world_accel
    from imunav.kalman.eskf import (
        EskfOutput,
        eskf_filter,
        eskf_smooth,
        gravity_of,
        rest_and_aided,
        settings_from_calibration,
    )
    from imunav.kalman.eskf_kernels import (
        CAND_STILL,
        CAND_TURN,
        REST_ACCEPTED,
        REST_FORCED,
        REST_REJECTED,
        REST_TURN,
    )

    es = s.eskf if s.eskf_noise == "given" else settings_from_calibration(calib, s.eskf)
    turning = rest_candidates(log, calib, s, cal_hi, causal, turn=True) if es.turn_rest else None
    candidates = rest_codes(rest_candidates(log, calib, s, cal_hi, causal), turning)
    args = (log.t_s, log.gyro_b_radps, log.accel_b_mps2, candidates, calib, es)
    res = eskf_filter(*args) if causal else eskf_smooth(*args)
    es_g = gravity_of(calib, es)
    flags = res.rest_flag if isinstance(res, EskfOutput) else res.filtered.rest_flag
    accepted, aided = rest_and_aided(flags)
    counts: dict[str, float] = {
        "candidates": int(np.count_nonzero(candidates)),
        "turn_candidates": int(np.count_nonzero(candidates == CAND_TURN)),
        "turn_accepted": int(np.count_nonzero(flags == REST_TURN)),
        "accepted": int(np.count_nonzero(flags == REST_ACCEPTED)),
        "forced": int(np.count_nonzero(flags == REST_FORCED)),
        "rejected": int(np.count_nonzero(flags == REST_REJECTED)),
    }
    # a long run the detector calls rest and the filter refuses: a rest its attitude disagrees
    # with, or a steady motion (plausibility check 5 says so); turns in place are not rests
    refused_s, refused_start_s = longest_run_s(log.t_s, (candidates == CAND_STILL) & (flags == REST_REJECTED))
    counts |= {"longest_refused_s": refused_s, "longest_refused_start_s": refused_start_s}
    state = res.state if isinstance(res, EskfOutput) else res.filtered.state
    # in the air with drag aiding, the solution is aided as at rest: the filter's std says how well
    unaided, _budget = _unaided(log.t_s, aided, calib, s)
    # the filter's and smoother's outputs are fresh arrays nothing else holds: no copies
    return Trajectory(
        t_s=log.t_s,
        pos_w_m=hand_over(res.pos_w_m),
        vel_w_mps=hand_over(res.vel_w_mps),
        euler_rad=hand_over(res.euler_rad),
        stationary=hand_over(accepted),
        method=m.name,
        gyro_bias_b_radps=hand_over(res.gyro_bias_b_radps),
        compensated_rate_b_radps=log.gyro_b_radps - res.gyro_bias_b_radps if intermediates else None,
        compensated_accel_w_mps2=(
            specific_force_to_world_accel(res.euler_rad, log.accel_b_mps2 - res.accel_bias_b_mps2, es_g)
            if intermediates
            else None
        ),
        pos_std_m=hand_over(res.pos_std_m),
        vel_std_mps=hand_over(res.vel_std_mps),
        unaided_s=hand_over(unaided),
        valid=hand_over(s.validity.valid(unaided)),
        calibration=calib,
        meta={
            **log.meta,
            "method": m.name,
            "causal": causal,
            "aiding": aiding_text(m, s),
            "rest_samples": counts,
            "eskf_updates": state.counters(),
            "final_accel_bias_b_mps2": res.accel_bias_b_mps2[-1].tolist(),  # checked by plausibility
            "smoother": "filter only (causal)" if causal else "RTS smoother over the error-state filter",
        },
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
    method : {"auto", "raw", "lpf", "kf", "kf-zvc", "eskf"}
        See :mod:`imunav.methods`; ``"auto"``: ``settings.default_method`` (eskf).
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

    A gap in the sample times after the static period (a step longer than
    ``settings.max_gap_periods`` median periods) is never integrated across: the trajectory ends
    at the first one, with an :class:`~imunav.errors.ImuNavWarning` (also in ``meta["warnings"]``).
    So is each finding of :func:`imunav.plausibility.plausibility_warnings` (``settings.plausibility``).
    """
    s = settings or NavSettings()
    m = get_method(resolve_method(method, s.default_method))
    calib = calibration or calibrate(log, static, s.static)
    whole = log
    log, cal_hi = _trim_to_static(log, calib)
    log = end_at_gap(log, cal_hi, s.max_gap_periods)
    if m.eskf:
        traj = _eskf(log, calib, m, s, cal_hi, causal, intermediates)
    elif not causal:
        traj = _offline(log, calib, m, s, cal_hi, intermediates)
    else:
        token, buf = causal_buffer(log, calib, m, s, cal_hi)
        o = run_causal(token, buf, log.t_s, log.gyro_b_radps, log.accel_b_mps2, intermediates)
        traj = _trajectory(log, calib, m, s, o, True, {"zvc_mode": s.zvc.mode})
    return _checked(whole, traj, calib, s)


def _checked(log: ImuLog, traj: Trajectory, calib: Calibration, s: NavSettings) -> Trajectory:
    """``traj`` with its plausibility warnings announced (:mod:`imunav.plausibility`); they and the
    rest detector's name go in its meta, in place (nobody else holds ``traj``; a dataclasses.replace
    would validate every array again: ~15 ms per 10^6 samples)."""
    source = log.meta.get("source", "the log")
    found = [f"{source}: {m}" for m in plausibility_warnings(log, traj, s.plausibility, calibration=calib)]
    for message in found:
        warnings.warn(message, ImuNavWarning, stacklevel=3)
    warned = {"warnings": [*traj.meta.get("warnings", []), *found]} if found else {}
    object.__setattr__(traj, "meta", {**traj.meta, "detector": s.stationary.detector, **warned})
    return traj
