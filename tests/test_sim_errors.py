"""Sensor errors: the generated errors have the statistics of their settings, and seeds reproduce.

Tolerances come from the sampling spread of the estimate: for N independent normal samples the
sample std has relative std 1/sqrt(2 N) (chi-square with N - 1 degrees of freedom), a sample
mean has std sigma / sqrt(N), a least-squares slope has std sigma / sqrt(sum (t - mean t)^2).
Each bound is 4-6 of those spreads (a false failure is below 1e-4 per check).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from imunav.errors import SettingsError
from imunav.frames import euler_to_matrix
from imunav.records import GroundTruth, ImuLog
from imunav.sim import SensorErrors, TriadErrors, simulate
from imunav.sim.errors import realise

CLEAN = SensorErrors.clean()


def _gyro_only(**kwargs: object) -> SensorErrors:
    return SensorErrors(gyro=TriadErrors(**kwargs), accel=TriadErrors.clean(), mounting_max_rad=0.0)  # type: ignore[arg-type]


def _accel_only(**kwargs: object) -> SensorErrors:
    return SensorErrors(gyro=TriadErrors.clean(), accel=TriadErrors(**kwargs), mounting_max_rad=0.0)  # type: ignore[arg-type]


def _sim(errors: SensorErrors, name: str = "hover-still", **kwargs: object) -> tuple[ImuLog, GroundTruth]:
    return simulate(name, errors=errors, **kwargs)  # type: ignore[arg-type]


def test_white_noise_std_per_axis_matches_the_setting() -> None:
    # 60 s at 1 kHz: N = 60001 samples per axis, relative spread of the std 1/sqrt(2N) = 0.29 %;
    # bound 1.5 % = 5 spreads. Lag-1 autocorrelation of white noise: std 1/sqrt(N) = 0.4 %; bound 2 %.
    errors = SensorErrors.paper()
    clean, _ = _sim(CLEAN, rate_hz=1000.0)
    log, truth = _sim(errors, rate_hz=1000.0, seed=11)
    n = len(log)
    for reading, base, bias, std in (
        (log.gyro_b_radps, clean.gyro_b_radps, truth.gyro_bias_b_radps, errors.gyro.noise_std),
        (log.accel_b_mps2, clean.accel_b_mps2, truth.accel_bias_b_mps2, errors.accel.noise_std),
    ):
        assert bias is not None
        noise = reading - base - bias
        np.testing.assert_allclose(noise.std(axis=0, ddof=1), std, rtol=5.0 / math.sqrt(2 * n))
        assert np.all(np.abs(noise.mean(axis=0)) < 5.0 * np.asarray(std) / math.sqrt(n))
        lag1 = np.sum(noise[1:] * noise[:-1], axis=0) / np.sum(noise * noise, axis=0)
        assert np.all(np.abs(lag1) < 5.0 / math.sqrt(n))


def test_paper_gyro_noise_spans_the_papers_static_ranges() -> None:
    # paper §3.1: static gyro ranges -0.0020..0.0026, -0.0067..0.0061, -0.0060..0.0069 rad/s.
    # The range of 1001 normal samples is 6.47 +- 0.49 sigma; its mean over 40 seeds has a
    # relative spread of 1.2 %: bound 6 % (5 spreads) around the paper's ranges.
    ranges, centres = [], []
    for seed in range(40):
        log, _ = _sim(SensorErrors.paper(), "paper-static", seed=seed)
        lo, hi = log.gyro_b_radps.min(axis=0), log.gyro_b_radps.max(axis=0)
        ranges.append(hi - lo)
        centres.append(log.gyro_b_radps.mean(axis=0))
    np.testing.assert_allclose(np.mean(ranges, axis=0), [0.0046, 0.0128, 0.0129], rtol=0.06)
    # mean of 40 x 1001 samples: spread 0.002 / sqrt(40040) = 1e-5; bound 5 spreads
    np.testing.assert_allclose(np.mean(centres, axis=0), [0.0003, -0.0003, 0.00045], atol=5e-5)


def test_constant_bias_equals_the_drawn_value() -> None:
    errors = _gyro_only(bias=(0.001, 0.0, -0.002), bias_sigma=0.004)
    clean, _ = _sim(CLEAN, "quad-legs")
    log, truth = _sim(errors, "quad-legs", seed=3)
    drawn = np.array(truth.meta["drawn"]["gyro"]["bias0"])
    assert truth.gyro_bias_b_radps is not None
    np.testing.assert_array_equal(truth.gyro_bias_b_radps, np.broadcast_to(drawn, (len(log), 3)))
    np.testing.assert_allclose(log.gyro_b_radps - clean.gyro_b_radps, truth.gyro_bias_b_radps, atol=1e-17)
    assert np.all(drawn != np.array([0.001, 0.0, -0.002]))  # a random part was drawn
    np.testing.assert_array_equal(log.accel_b_mps2, clean.accel_b_mps2)


def test_drawn_constants_have_their_sigmas() -> None:
    # 3000 seeds x 3 axes = 9000 draws: relative spread of the std 0.75 %, bound 4 % (5 spreads)
    t = np.array([0.0, 0.01])
    errors = TriadErrors(
        bias_sigma=(0.004,) * 3,
        drift_sigma_per_s=(1e-5,) * 3,
        scale_sigma=(0.002,) * 3,
        misalignment_max_rad=0.01,
    )
    draws = [realise(errors, t, np.random.default_rng(seed))[0] for seed in range(3000)]
    bias = np.array([d.bias0 for d in draws])
    drift = np.array([d.drift_per_s for d in draws])
    scale = np.array([d.scale_factor for d in draws])
    offdiag = np.array([d.misalignment[~np.eye(3, dtype=bool)] for d in draws])
    rtol = 5.0 / math.sqrt(2 * bias.size)
    assert bias.std() == pytest.approx(0.004, rel=rtol)
    assert drift.std() == pytest.approx(1e-5, rel=rtol)
    assert scale.std() == pytest.approx(0.002, rel=rtol)
    # uniform in +-0.01 rad: std 0.01 / sqrt(3); bounded, diagonal exactly 1
    assert offdiag.std() == pytest.approx(0.01 / math.sqrt(3.0), rel=rtol)
    assert np.abs(offdiag).max() <= 0.01
    assert all(np.all(np.diag(d.misalignment) == 1.0) for d in draws[:50])


def test_linear_drift_slope_is_recovered() -> None:
    # noise 0.002 rad/s over 60 s at 100 Hz: slope spread 0.002 / sqrt(sum (t - mean)^2) = 1.5e-6; bound 5x
    drift = (1e-4, -2e-4, 5e-5)
    errors = _gyro_only(bias=(0.003, 0.0, 0.0), drift_per_s=drift, noise_std=0.002)
    log, truth = _sim(errors, seed=2)
    t = log.t_s
    slope = np.polyfit(t, log.gyro_b_radps, 1)[0]
    spread = 0.002 / math.sqrt(float(np.sum((t - t.mean()) ** 2)))
    np.testing.assert_allclose(slope, drift, atol=5.0 * spread)
    # the truth carries the drifting bias sample by sample
    assert truth.gyro_bias_b_radps is not None
    np.testing.assert_allclose(
        truth.gyro_bias_b_radps, np.array([0.003, 0, 0]) + np.outer(t, drift), atol=1e-15
    )


def test_bias_random_walk_increments_have_the_density() -> None:
    # increments of b are N(0, q^2 dt): 6000 x 3 increments, spread of their std 0.53 %, bound 3 %
    q = 2e-4
    log, truth = _sim(_accel_only(random_walk_per_sqrt_s=q), seed=8)
    assert truth.accel_bias_b_mps2 is not None
    assert np.all(truth.accel_bias_b_mps2[0] == 0.0)
    steps = np.diff(truth.accel_bias_b_mps2, axis=0)
    assert steps.std() == pytest.approx(q * math.sqrt(0.01), rel=5.0 / math.sqrt(2 * steps.size))
    clean, _ = _sim(CLEAN)
    np.testing.assert_allclose(log.accel_b_mps2 - clean.accel_b_mps2, truth.accel_bias_b_mps2, atol=1e-15)


def test_scale_factor_and_misalignment_act_on_the_true_signal() -> None:
    errors = _gyro_only(scale_factor=(0.003, -0.001, 0.002), misalignment_max_rad=math.radians(1.0))
    clean, _ = _sim(CLEAN, "quad-legs")
    log, truth = _sim(errors, "quad-legs", seed=6)
    m = np.array(truth.meta["drawn"]["gyro"]["misalignment"])
    sensor = (1.0 + np.array([0.003, -0.001, 0.002]))[:, None] * m
    np.testing.assert_allclose(log.gyro_b_radps, clean.gyro_b_radps @ sensor.T, atol=1e-15)
    off = m[~np.eye(3, dtype=bool)]
    assert np.all(np.abs(off) <= math.radians(1.0))
    assert np.abs(off).max() > math.radians(0.1)  # a real non-orthogonality was drawn
    assert not np.allclose(m, m.T)  # non-orthogonal, not a rotation


def test_quantisation_and_saturation() -> None:
    lsb = 1.0 / 16384.0 * 9.80665  # a +-2 g accelerometer's LSB
    log, _ = _sim(_accel_only(noise_std=0.02, lsb=lsb), "quad-translation", seed=1)
    counts = log.accel_b_mps2 / lsb
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    log, _ = _sim(_gyro_only(range=0.2), "yaw-turn", seed=1)  # peak yaw rate 0.92 rad/s
    assert log.gyro_b_radps[:, 2].max() == 0.2
    clean, _ = _sim(CLEAN, "yaw-turn")
    assert clean.gyro_b_radps[:, 2].max() > 0.5


def test_same_seed_identical_different_seed_different() -> None:
    a_log, a_truth = simulate("quad-legs", seed=42)
    b_log, b_truth = simulate("quad-legs", seed=42)
    c_log, c_truth = simulate("quad-legs", seed=43)
    for a, b, c in (
        (a_log.gyro_b_radps, b_log.gyro_b_radps, c_log.gyro_b_radps),
        (a_log.accel_b_mps2, b_log.accel_b_mps2, c_log.accel_b_mps2),
        (a_truth.gyro_bias_b_radps, b_truth.gyro_bias_b_radps, c_truth.gyro_bias_b_radps),
        (a_truth.accel_bias_b_mps2, b_truth.accel_bias_b_mps2, c_truth.accel_bias_b_mps2),
    ):
        np.testing.assert_array_equal(a, b)
        assert not np.any(a == c)
    # the body's motion does not depend on the seed; the sensor's mounting (drawn per seed) only
    # re-bases the truth's initial yaw, which leaves distances from the start unchanged
    np.testing.assert_allclose(
        np.linalg.norm(a_truth.pos_w_m, axis=1), np.linalg.norm(c_truth.pos_w_m, axis=1), atol=1e-12
    )


def test_turning_one_error_off_keeps_the_others_realisation() -> None:
    full = SensorErrors()
    no_bias = SensorErrors(
        gyro=TriadErrors(
            noise_std=full.gyro.noise_std,
            random_walk_per_sqrt_s=full.gyro.random_walk_per_sqrt_s,
            drift_sigma_per_s=full.gyro.drift_sigma_per_s,
            scale_sigma=full.gyro.scale_sigma,
            misalignment_max_rad=full.gyro.misalignment_max_rad,
            range=full.gyro.range,
        ),
        accel=full.accel,
    )
    a_log, a_truth = simulate("roll", errors=full, seed=9)
    b_log, b_truth = simulate("roll", errors=no_bias, seed=9)
    assert a_truth.gyro_bias_b_radps is not None
    assert b_truth.gyro_bias_b_radps is not None
    bias0 = np.array(a_truth.meta["drawn"]["gyro"]["bias0"])
    np.testing.assert_allclose(a_truth.gyro_bias_b_radps - bias0, b_truth.gyro_bias_b_radps, atol=1e-15)
    np.testing.assert_allclose(a_log.gyro_b_radps - bias0, b_log.gyro_b_radps, atol=1e-15)
    np.testing.assert_array_equal(a_log.accel_b_mps2, b_log.accel_b_mps2)


def test_presets() -> None:
    default = SensorErrors()
    assert default.gyro.bias_sigma == (0.004, 0.004, 0.004)
    assert default.gyro.noise_std == (0.002, 0.002, 0.002)
    assert default.accel.bias_sigma == (0.04, 0.04, 0.04)
    assert default.accel.noise_std == (0.02, 0.02, 0.02)
    assert default.gyro.misalignment_max_rad == pytest.approx(math.radians(0.1))
    assert default.mounting_max_rad == pytest.approx(math.radians(1.0))
    assert 0.001 <= default.gyro.scale_sigma[0] <= 0.003
    assert SensorErrors.mems() == default
    assert SensorErrors.clean().gyro.is_clean
    assert SensorErrors.clean().accel.is_clean
    assert not default.gyro.is_clean
    paper = SensorErrors.paper()
    assert paper.gyro.noise_std == (0.0007, 0.002, 0.002)
    assert paper.gyro.scale_sigma == (0.0, 0.0, 0.0)
    assert paper.gyro.misalignment_max_rad == 0.0


def test_clean_errors_leave_the_signal_untouched() -> None:
    a, _ = simulate("quad-legs", errors=CLEAN, seed=1)
    b, _ = simulate("quad-legs", errors=CLEAN, seed=2)
    np.testing.assert_array_equal(a.gyro_b_radps, b.gyro_b_radps)
    np.testing.assert_array_equal(a.accel_b_mps2, b.accel_b_mps2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"noise_std": -0.1}, "noise_std"),
        ({"bias": (1.0, 2.0)}, "bias"),
        ({"misalignment_max_rad": 0.5}, "misalignment"),
        ({"lsb": -1.0}, "lsb"),
        ({"range": 0.0}, "range"),
        ({"scale_sigma": float("nan")}, "scale_sigma"),
    ],
)
def test_bad_settings_raise(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(SettingsError, match=match):
        TriadErrors(**kwargs)  # type: ignore[arg-type]


def test_scalar_settings_broadcast_to_three_axes() -> None:
    assert TriadErrors(noise_std=0.01).noise_std == (0.01, 0.01, 0.01)  # type: ignore[arg-type]


def test_mounting_misalignment_keeps_truth_in_the_sensor_frame() -> None:
    """With only a mounting rotation, readings and truth agree in the sensor's own frame."""
    errors = SensorErrors(
        gyro=TriadErrors.clean(), accel=TriadErrors.clean(), mounting_max_rad=math.radians(1.0)
    )
    log, truth = simulate("quad-translation", errors=errors, seed=4)
    mount = np.array(truth.meta["drawn"]["mounting_rotvec_rad"])
    assert 0 < np.max(np.abs(mount)) <= math.radians(1.0)
    euler = truth.euler_rad
    assert euler is not None
    assert euler[0, 2] == pytest.approx(0.0, abs=1e-12)  # initial yaw of the sensor is 0
    assert np.max(np.abs(euler[0, :2])) > 1e-4  # the sensor is not level on a level body
    # at rest the clean accelerometer reads gravity in the sensor frame of the truth attitude
    f0 = euler_to_matrix(euler[0]).T @ np.array([0.0, 0.0, 9.80665])
    np.testing.assert_allclose(log.accel_b_mps2[0], f0, atol=1e-12)
    # thrust along the body z reads ~0 on a body-aligned sensor's x and y (the averaging over a
    # sample interval leaves ~1e-7 m/s^2), and leaks into a mounted sensor's x and y
    clean_log, _ = simulate("quad-translation", errors=SensorErrors.clean(), seed=4)
    assert np.max(np.abs(clean_log.accel_b_mps2[:, :2])) < 1e-6
    assert np.max(np.abs(log.accel_b_mps2[:, :2])) > 1e-3
