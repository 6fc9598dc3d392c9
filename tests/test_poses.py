"""Accelerometer bias from stationary poses: observable directions recovered, the rest left at zero."""

from __future__ import annotations

import numpy as np

from imunav.bias import bias_knots, correct_accel_bias
from imunav.calibrate import calibrate
from imunav.pipeline import navigate
from imunav.sim import SensorErrors, TriadErrors, simulate
from imunav.stationary import detect_stationary

BIAS = (0.05, -0.04, 0.03)
ONLY_BIAS = SensorErrors(
    gyro=TriadErrors(noise_std=(0.002,) * 3),
    accel=TriadErrors(bias=BIAS, noise_std=(0.02,) * 3),
    mounting_max_rad=0.0,
)


def _estimate(scenario: str, **kwargs: object) -> np.ndarray:
    log, _truth = simulate(scenario, errors=ONLY_BIAS, seed=1, **kwargs)
    cal = calibrate(log)
    still = detect_stationary(log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal)
    min_n = 50
    knot_t, knot_b = bias_knots(log.t_s, log.gyro_b_radps, still, min_n)
    _acc, _cal, found = correct_accel_bias(
        log.t_s, log.gyro_b_radps, log.accel_b_mps2, still, knot_t, knot_b, cal, min_n
    )
    return np.asarray(found["accel_bias_b_mps2"])


def test_yawing_between_stops_reveals_the_horizontal_bias() -> None:
    """Rotations about z observe x and y; z (along every rotation axis) stays at the prior, 0.

    Tolerance 10 mm/s^2: the gyro's white noise (0.002 rad/s per sample at 100 Hz) tilts each
    Q_j by about 0.002 * 0.01 * sqrt(350) = 3.7e-4 rad over a 3.5 s leg, i.e. 3.6 mm/s^2 of
    gravity, amplified by up to 1 / |I - Q| ~ 1.4 for 90 deg turns, with a 2-sigma margin;
    pose means of >= 200 samples add 1.4 mm/s^2."""
    b = _estimate("quad-legs")
    np.testing.assert_allclose(b[:2], BIAS[:2], atol=1e-2)
    assert abs(b[2]) < 1e-2


def test_rolling_reveals_y_and_z() -> None:
    b = _estimate("roll", roll_deg=60.0, hold_s=3.0)
    np.testing.assert_allclose(b[1:], BIAS[1:], atol=1e-2)  # as above, |I - Q| = 1 for 60 deg
    assert abs(b[0]) < 1e-2


def test_one_attitude_estimates_nothing() -> None:
    b = _estimate("paper-translation")
    np.testing.assert_array_equal(b, 0.0)


def test_correction_removes_the_roll_error_a_bias_leaves() -> None:
    """With a 0.04 m/s^2 y bias the levelled roll is off by b / g = 0.23 deg; poses fix it."""
    log, truth = simulate("roll", errors=ONLY_BIAS, seed=2, roll_deg=45.0, hold_s=3.0)
    assert truth.euler_rad is not None
    traj = navigate(log, "kf-zvc")
    err = abs(np.degrees(traj.euler_rad[-1, 0] - truth.euler_rad[-1, 0]))
    assert err < 0.05  # without the correction: ~0.2 deg
    from imunav.settings import NavSettings
    from imunav.zvc import ZvcSettings

    plain = navigate(log, "kf-zvc", NavSettings(zvc=ZvcSettings(pose_accel_bias=False)))
    err_plain = abs(np.degrees(plain.euler_rad[-1, 0] - truth.euler_rad[-1, 0]))
    assert err_plain > 3 * err
