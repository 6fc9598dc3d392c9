"""Static calibration: bias mu_0, noise covariances, levelling, the static period's end."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import G, static_log
from imunav import CalibrationError, ImuLog
from imunav.calibrate import calibrate, find_static_period
from imunav.frames import euler_to_matrix


def test_constant_bias_and_noise_recovered() -> None:
    log = static_log(10.0, gyro_noise=0.002, accel_noise=0.02, seed=3)
    cal = calibrate(log)
    n = cal.n_samples
    assert n == len(log)  # the whole log is at rest (capped at max_duration_s = 10 s)
    # the mean of n samples of white noise sigma is within 4 sigma / sqrt(n) of the bias
    np.testing.assert_allclose(cal.gyro_bias_b_radps, [0.004, -0.003, 0.002], atol=4 * 0.002 / np.sqrt(n))
    # sample variance of n normal samples: relative std sqrt(2 / (n - 1)); allow 4 of them
    rel = 4 * np.sqrt(2 / (n - 1))
    np.testing.assert_allclose(cal.gyro_var_b, 0.002**2, rtol=rel)
    np.testing.assert_allclose(cal.accel_var_b, 0.02**2, rtol=rel)
    # gravity absorbs the z bias; levelling absorbs the horizontal bias as a tilt
    g_expect = np.linalg.norm([0.04, -0.03, G + 0.02])
    assert cal.gravity_mps2 == pytest.approx(g_expect, abs=4 * 0.02 / np.sqrt(n))
    f0 = euler_to_matrix(cal.euler0_rad) @ cal.accel_mean_b_mps2
    np.testing.assert_allclose(f0, [0, 0, cal.gravity_mps2], atol=1e-9)
    assert cal.euler0_rad[2] == 0.0


def test_static_period_ends_where_motion_starts() -> None:
    log = static_log(6.0, seed=1)
    gyro = np.array(log.gyro_b_radps)
    start = 300  # 3.0 s at 100 Hz: a 0.5 rad/s rotation about z begins
    gyro[start:, 2] += 0.5
    moving = ImuLog(log.t_s, gyro, log.accel_b_mps2)
    lo, hi = find_static_period(moving)
    assert lo == 0
    # the detector sees the step within one sample; one window (0.3 s = 30 samples) is dropped
    assert start - 31 <= hi <= start
    cal = calibrate(moving)
    # no moving sample leaks into mu_0: it is the mean of the untouched samples before hi
    np.testing.assert_allclose(cal.gyro_bias_b_radps, np.mean(log.gyro_b_radps[:hi], axis=0), rtol=1e-12)


def test_moving_from_the_start_is_a_clear_error() -> None:
    log = static_log(4.0)
    gyro = np.array(log.gyro_b_radps)
    gyro[:, 0] += np.sin(np.arange(len(log)) * 0.3)  # oscillating from the first sample
    with pytest.raises(CalibrationError, match=r"no static period.*--static START:END"):
        calibrate(ImuLog(log.t_s, gyro, log.accel_b_mps2))


def test_wrong_accel_units_are_caught() -> None:
    log = static_log(3.0)
    in_g = ImuLog(log.t_s, log.gyro_b_radps, np.asarray(log.accel_b_mps2) / G)
    with pytest.raises(CalibrationError, match=r"not gravity.*--accel-units"):
        calibrate(in_g)


def test_too_short_and_given_static_period() -> None:
    with pytest.raises(CalibrationError, match="too short to calibrate"):
        calibrate(static_log(0.3))
    log = static_log(5.0)
    cal = calibrate(log, static=(1.0, 2.0))
    assert cal.start_s == pytest.approx(1.0)
    assert cal.n_samples == 101
    with pytest.raises(CalibrationError, match="holds 0 samples"):
        calibrate(log, static=(10.0, 11.0))
