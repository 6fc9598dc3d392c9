"""Calibrating on motion (issue 11.4): a log that starts turning has no static period -> exit 2."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import G, static_log
from imunav.calibrate import calibrate
from imunav.errors import CalibrationError
from imunav.records import ImuLog


def _turning_start(rate_radps: float = 0.1, turn_s: float = 6.0, seed: int = 0) -> ImuLog:
    """Rolls at ``rate_radps`` about body x from the first sample for ``turn_s``, then rests; MEMS noise."""
    rng = np.random.default_rng(seed)
    n = 2000
    t = np.arange(n) / 100.0
    rate = np.where(t < turn_s, rate_radps, 0.0)
    roll = np.concatenate(([0.0], np.cumsum(rate[1:] * np.diff(t))))
    gyro = np.column_stack([rate, np.zeros(n), np.zeros(n)]) + 0.002 * rng.standard_normal((n, 3))
    accel = np.column_stack([np.zeros(n), G * np.sin(roll), G * np.cos(roll)]) + 0.02 * rng.standard_normal(
        (n, 3)
    )
    return ImuLog(t, gyro, accel, {"source": "synthetic turning start"})


def test_turning_start_is_refused() -> None:
    """Before: accepted with a gyro 'bias' of +0.1 rad/s (the turn itself)."""
    with pytest.raises(
        CalibrationError, match=r"the sensor is turning, not at rest: the gyro reads 5\.7\d deg/s"
    ):
        calibrate(_turning_start())


def test_turning_inside_a_given_static_period_is_refused() -> None:
    with pytest.raises(CalibrationError, match=r"the given static period 0\.0:3\.0 s: the sensor is turning"):
        calibrate(_turning_start(), static=(0.0, 3.0))


@pytest.mark.parametrize("bias", [(0.08, 0.0, 0.0), (0.0, 0.06, 0.02), (0.0, 0.0, 0.1)])
def test_a_large_constant_bias_at_rest_is_still_a_bias(bias: tuple[float, float, float]) -> None:
    """EuRoC's ADIS16448 has ~0.08 rad/s of bias on one axis: that is no turn (gravity stays put)."""
    cal = calibrate(static_log(12.0, gyro_bias=bias, seed=3))
    np.testing.assert_allclose(cal.gyro_bias_b_radps, bias, atol=1e-3)  # 3 sigma of a 1000-sample mean: 2e-4


def test_low_rate_message_names_the_rate() -> None:
    log = static_log(30.0, rate_hz=4.0)  # 4 Hz: 2 samples in 0.5 s (a ms log read as s looks like this)
    with pytest.raises(CalibrationError, match=r"only 2 samples in the first 0.5 s \(median rate 4 Hz"):
        calibrate(log)


@pytest.mark.parametrize(
    ("origin", "expected", "absent"),
    [
        ("header", "the header says g: is the file right?", "--accel-units"),
        ("message", "the message format fixes m/s^2", "--accel-units"),
        ("user", "--accel-units m/s2|g", "header says"),
    ],
)
def test_gravity_hint_does_not_contradict_the_header(origin: str, expected: str, absent: str) -> None:
    """Issue 11.9: '--accel-units m/s2' was suggested for a header in g (and for bags, which reject it)."""
    log = static_log(5.0)
    scaled = ImuLog(
        log.t_s,
        log.gyro_b_radps,
        log.accel_b_mps2 / 9.80665 * 0.5,
        {"units": {"accel": "g"}, "units_source": {"accel": origin}},
    )
    with pytest.raises(CalibrationError) as info:
        calibrate(scaled)
    assert expected in str(info.value)
    assert absent not in str(info.value)


def test_seconds_read_as_milliseconds_is_named_as_a_time_unit_mistake() -> None:
    """Issue 11.9: 'log too short to calibrate' alone hid the cause (a 1000x time scale)."""
    log = static_log(18.5)
    squeezed = ImuLog(log.t_s / 1000.0, log.gyro_b_radps, log.accel_b_mps2, {})
    with pytest.raises(
        CalibrationError, match=r"log too short .*1e\+05 Hz is faster than any IMU: is the time unit"
    ):
        calibrate(squeezed)
