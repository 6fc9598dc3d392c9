"""Rest candidates of a log: the rest detector's mask and the turn-in-place mask.

:func:`rest_candidates` runs the rest detector (:mod:`imunav.stationary`, paper Alg. 1 or the
selected detector) over a log: centred windows and the short-run rule offline, trailing windows
and the onset rule causally. With ``turn=True`` it runs the turn-in-place test below.

**Turning in place: zero velocity while the body yaws** (a quadrotor's yaw at hover).

A yaw at hover or on the ground is a zero-velocity interval that Alg. 1 calls motion: the gyro
reads the yaw rate. The error-state filter can still use it: its velocity is zero and its
specific force is gravity, only its rate is not the gyro bias. That matters, because a zero-velocity
update while the body yaws is what makes the horizontal accelerometer bias observable (it turns
with the body in the world frame, so the velocity it would build up differs from the one it built
at the previous rest); without it the bias, hidden in the levelled tilt, shows up after every yaw
as a horizontal acceleration, and the next rest decision is made on a wrong velocity.

The test is the rest detector itself (:mod:`imunav.stationary`, same window, thresholds, centring
or onset rule) on the gyro rotated into the level frame of the static period
(``rot_lb = rot_wb(roll0, pitch0, 0)``), with the vertical axis free: no threshold on its std or
mean. So a window is a turn in place when the rates about the static period's horizontal axes are
the bias, the specific force has the noise of rest and its magnitude is g. A body whose attitude
is that of the static period up to a yaw (a quadrotor hovering at its trim) is caught; one tilted
from it by delta leaks its yaw rate into the horizontal axes (about delta x rate; the
accelerometer bias hidden in the levelling, b/g, and the gyro's misalignment count as delta) and
is caught only where that stays under the threshold, which errs on the side of motion. For Skog's
statistics (``shoe``, ``ared``) the free axis leaves the others the whole budget; ``std`` and
``mag`` already call a pure turn rest, so there it arrives as CAND_STILL and the filter's
stillness test rejects it. What the window cannot tell from a turn in place, a yaw at constant
velocity, is left to the filter's velocity gate, as for a rest candidate
(:func:`imunav.kalman.eskf_batch.eskf_epoch_updates`).

The filter's input is one code per sample (:data:`~imunav.kalman.eskf_kernels.CAND_STILL` where
the rest detector says rest, :data:`~imunav.kalman.eskf_kernels.CAND_TURN` where only this one
does): :func:`rest_codes`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import BoolArray, FloatArray
from imunav.frames import euler_to_matrix
from imunav.kalman.eskf_kernels import CAND_NONE, CAND_STILL, CAND_TURN
from imunav.records import Calibration, ImuLog
from imunav.runs import centre_mask_kernel, onset_mask_kernel
from imunav.settings import NavSettings
from imunav.stationary import (
    DP_TH,
    DP_TH2HI,
    DP_TH2LO,
    DP_THMEAN,
    StationarySettings,
    detect_kernel,
    detect_step,
    detector_params,
    detector_state,
    detector_token,
    min_run_samples,
    window_samples,
)

__all__ = [
    "detector_windows",
    "level_rotation",
    "rest_candidates",
    "rest_codes",
    "turn_detect_kernel",
    "turn_detector_params",
]


def detector_windows(t_s: FloatArray, s: NavSettings, cal_hi: int, causal: bool) -> tuple[int, int]:
    """Detector window and shortest rest run, samples: from the log's median step (offline) or the
    static period's (causal: known when calibration ends, as in the Navigator)."""
    if causal:
        dt = float(np.median(np.diff(t_s[: max(cal_hi, 2)])))
        return max(2, round(s.stationary.window_s / dt)), max(1, round(s.stationary.min_stationary_s / dt))
    return window_samples(t_s, s.stationary.window_s), min_run_samples(t_s, s.stationary)


def rest_candidates(
    log: ImuLog, calib: Calibration, s: NavSettings, cal_hi: int, causal: bool, turn: bool = False
) -> BoolArray:
    """Pass A, the detector's rest mask (paper Alg. 1): centred offline, trailing + onset rule causally.

    ``turn``: the turn-in-place mask instead (the same test on level-frame rates, vertical free)."""
    w, min_len = detector_windows(log.t_s, s, cal_hi, causal)
    raw = np.empty(log.t_s.size, dtype=np.bool_)
    token, ds = detector_token(s.stationary), detector_state(w)
    if turn:
        dp = turn_detector_params(calib, s.stationary, w)
        turn_detect_kernel(token, log.gyro_b_radps, log.accel_b_mps2, level_rotation(calib), dp, ds, raw)
    else:
        dp = detector_params(calib, s.stationary, w)
        detect_kernel(token, log.gyro_b_radps, log.accel_b_mps2, dp, ds, raw)
    out = np.empty(log.t_s.size, dtype=np.bool_)
    if causal:
        onset_mask_kernel(raw, min_len, cal_hi, out)
    else:
        centre_mask_kernel(raw, w, min_len, cal_hi, out)
    return out


def level_rotation(calib: Calibration) -> FloatArray:
    """``rot_lb``: body to the static period's level frame (its roll and pitch, yaw 0; z up)."""
    return euler_to_matrix(calib.euler0_rad)


@kernel
def turn_detect_kernel(
    token: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    rot_lb: NDArray[np.float64],
    dp: NDArray[np.float64],
    ds: NDArray[np.float64],
    raw_out: NDArray[np.bool_],
) -> None:
    """:func:`imunav.stationary.detect_kernel` on the level-frame rates ``rot_lb @ gyro_b[k]``
    (``dp``: :func:`turn_detector_params`), rotated per sample: no copy of the log."""
    r00, r01, r02 = rot_lb[0, 0], rot_lb[0, 1], rot_lb[0, 2]
    r10, r11, r12 = rot_lb[1, 0], rot_lb[1, 1], rot_lb[1, 2]
    r20, r21, r22 = rot_lb[2, 0], rot_lb[2, 1], rot_lb[2, 2]
    for k in range(gyro_b.shape[0]):
        gx, gy, gz = gyro_b[k, 0], gyro_b[k, 1], gyro_b[k, 2]
        raw_out[k] = detect_step(
            token,
            dp,
            0,
            ds,
            0,
            r00 * gx + r01 * gy + r02 * gz,
            r10 * gx + r11 * gy + r12 * gz,
            r20 * gx + r21 * gy + r22 * gz,
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
        )


def turn_detector_params(calib: Calibration, settings: StationarySettings, window: int) -> FloatArray:
    """The rest detector's parameters for level-frame rates (:func:`turn_detect_kernel`), vertical free.

    The gyro bias and per-axis noise variances are rotated into the level frame (the variances as
    independent axes: ``var_l = rot_lb**2 @ var_b``), so the thresholds are the rest detector's
    rule applied there; the vertical axis gets no std or mean threshold.
    """
    rot_lb = level_rotation(calib)
    level = dataclasses.replace(
        calib,
        gyro_bias_b_radps=rot_lb @ calib.gyro_bias_b_radps,
        gyro_var_b=(rot_lb * rot_lb) @ calib.gyro_var_b,
    )
    dp = detector_params(level, settings, window)
    z = 2  # the free axis
    dp[DP_TH + z] = np.inf
    dp[DP_TH2LO + z] = np.inf
    dp[DP_TH2HI + z] = np.inf
    dp[DP_THMEAN + z] = np.inf
    return dp


def rest_codes(still: BoolArray, turn: BoolArray | None) -> NDArray[np.int8]:
    """The filter's per-sample codes: CAND_STILL where ``still``, else CAND_TURN where ``turn``."""
    codes = np.where(still, CAND_STILL, CAND_NONE).astype(np.int8)
    if turn is not None:
        codes[turn & ~still] = CAND_TURN
    return codes
