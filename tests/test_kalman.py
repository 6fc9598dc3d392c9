"""The numba filter kernels (eq. 4-11) against the plain numpy reference loop, and chunking."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imunav.kalman import (
    AccelKfSettings,
    GyroKfSettings,
    accel_filter,
    accel_noise,
    gyro_filter,
    gyro_noise,
)
from imunav.records import Calibration
from oracles.kalman import accel_kf_reference, gyro_kf_reference


def _calib(rng: np.random.Generator) -> Calibration:
    return Calibration(
        start_s=0.0,
        stop_s=1.0,
        n_samples=int(rng.integers(50, 500)),
        gyro_bias_b_radps=rng.normal(0, 0.01, 3),
        gyro_var_b=rng.uniform(1e-7, 1e-4, 3),
        accel_mean_b_mps2=np.array([0.1, -0.2, 9.8]),
        accel_var_b=rng.uniform(1e-5, 1e-2, 3),
        gravity_mps2=9.81,
        euler0_rad=np.array([rng.normal(0, 0.2), rng.normal(0, 0.2), 0.0]),
    )


def _random_case(seed: int, n: int, jitter: float, p_switch: float) -> tuple:
    rng = np.random.default_rng(seed)
    dt = 1.0 / rng.choice([100.0, 200.0, 1000.0])
    t = np.cumsum(dt * (1.0 + jitter * rng.uniform(-1, 1, n)))
    # random stationary runs: a two-state Markov chain
    still = np.empty(n, dtype=bool)
    state = bool(rng.integers(2))
    for k in range(n):
        if rng.uniform() < p_switch:
            state = not state
        still[k] = state
    rate = rng.normal(0, 1.0, (n, 3))
    tilt = rng.normal(0, 0.3, (n, 2))
    accel_w = rng.normal(0, 2.0, (n, 3))
    return _calib(rng), t, rate, tilt, still, accel_w


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 300),
    jitter=st.floats(0.0, 0.5),
    p_switch=st.floats(0.0, 0.3),
    tilt_source=st.sampled_from(["gravity", "hold"]),
    use_updates=st.booleans(),
)
def test_gyro_kernel_matches_the_reference(
    seed: int, n: int, jitter: float, p_switch: float, tilt_source: str, use_updates: bool
) -> None:
    calib, t, rate, tilt, still, _a = _random_case(seed, n, jitter, p_switch)
    s = GyroKfSettings(gamma=1e-6, tilt_source=tilt_source)  # type: ignore[arg-type]
    euler, bias, _st = gyro_filter(t, rate, tilt, still, calib, s, use_updates=use_updates)
    r_meas, P0 = gyro_noise(calib, s)
    euler_ref, bias_ref = gyro_kf_reference(
        t, rate, tilt, still, use_updates=use_updates, tilt_from_gravity=tilt_source == "gravity",
        gamma=s.gamma, r_meas=r_meas, angle0=calib.euler0_rad, P0=P0,
    )  # fmt: skip
    np.testing.assert_allclose(euler, euler_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bias, bias_ref, rtol=0, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 300),
    jitter=st.floats(0.0, 0.5),
    p_switch=st.floats(0.0, 0.3),
    use_updates=st.booleans(),
)
def test_accel_kernel_matches_the_reference(
    seed: int, n: int, jitter: float, p_switch: float, use_updates: bool
) -> None:
    calib, t, _r, _tilt, still, accel_w = _random_case(seed, n, jitter, p_switch)
    s = AccelKfSettings()
    pos, vel, bias, _st = accel_filter(t, accel_w, still, calib, s, use_updates=use_updates)
    r_pos, P0 = accel_noise(calib, s)
    ref = accel_kf_reference(
        t, accel_w, still, use_updates=use_updates, beta=s.beta, r_pos=r_pos, r_zupt=s.zupt_std_mps**2, P0=P0
    )
    scale = max(1.0, float(np.max(np.abs(ref[0]))))
    for got, want in zip((pos, vel, bias), ref, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * scale)


def test_long_random_log_matches_the_reference() -> None:
    """20 000 samples with jitter and many stationary periods: errors do not accumulate."""
    calib, t, rate, tilt, still, accel_w = _random_case(7, 20_000, 0.3, 0.002)
    rate *= 0.2
    gs, as_ = GyroKfSettings(), AccelKfSettings()
    euler, bias, _ = gyro_filter(t, rate, tilt, still, calib, gs, use_updates=True)
    r_meas, P0 = gyro_noise(calib, gs)
    e_ref, b_ref = gyro_kf_reference(
        t, rate, tilt, still, use_updates=True, tilt_from_gravity=True, gamma=gs.gamma, r_meas=r_meas,
        angle0=calib.euler0_rad, P0=P0,
    )  # fmt: skip
    np.testing.assert_allclose(euler, e_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bias, b_ref, rtol=0, atol=1e-9)
    pos, vel, _b, _ = accel_filter(t, accel_w, still, calib, as_, use_updates=True)
    r_pos, P0a = accel_noise(calib, as_)
    p_ref, v_ref, _ = accel_kf_reference(
        t, accel_w, still, use_updates=True, beta=as_.beta, r_pos=r_pos, r_zupt=as_.zupt_std_mps**2, P0=P0a
    )
    np.testing.assert_allclose(vel, v_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(pos, p_ref, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("cuts", [[1], [5, 6, 100], [299]])
def test_chunked_runs_equal_one_run_exactly(cuts: list[int]) -> None:
    calib, t, rate, tilt, still, accel_w = _random_case(3, 300, 0.2, 0.05)
    gs, as_ = GyroKfSettings(), AccelKfSettings()
    e_all, _b, _ = gyro_filter(t, rate, tilt, still, calib, gs, use_updates=True)
    p_all, _v, _ab, _ = accel_filter(t, accel_w, still, calib, as_, use_updates=True)
    gst = ast = None
    e_parts, p_parts = [], []
    for lo, hi in zip([0, *cuts], [*cuts, 300], strict=True):
        e, _b, gst = gyro_filter(
            t[lo:hi], rate[lo:hi], tilt[lo:hi], still[lo:hi], calib, gs, use_updates=True, state=gst
        )
        p, _v, _ab, ast = accel_filter(
            t[lo:hi], accel_w[lo:hi], still[lo:hi], calib, as_, use_updates=True, state=ast
        )
        e_parts.append(e)
        p_parts.append(p)
    np.testing.assert_array_equal(np.concatenate(e_parts), e_all)
    np.testing.assert_array_equal(np.concatenate(p_parts), p_all)


def test_the_oracle_comparison_can_fail() -> None:
    """A changed setting changes the kernel's answer beyond the tolerance used above."""
    calib, t, rate, tilt, still, _a = _random_case(11, 200, 0.0, 0.05)
    a, _b, _ = gyro_filter(t, rate, tilt, still, calib, GyroKfSettings(), use_updates=True)
    b, _b, _ = gyro_filter(t, rate, tilt, still, calib, GyroKfSettings(r_factor=1.001), use_updates=True)
    assert np.max(np.abs(a - b)) > 1e-7


def _gyro_vs_reference(t, rate, tilt, still, calib, s):  # type: ignore[no-untyped-def]
    euler, bias, _st = gyro_filter(t, rate, tilt, still, calib, s, use_updates=True)
    r_meas, P0 = gyro_noise(calib, s)
    euler_ref, bias_ref = gyro_kf_reference(
        t, rate, tilt, still, use_updates=True, tilt_from_gravity=s.tilt_source == "gravity",
        gamma=s.gamma, r_meas=r_meas, angle0=calib.euler0_rad, P0=P0,
    )  # fmt: skip
    np.testing.assert_allclose(euler, euler_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bias, bias_ref, rtol=0, atol=1e-9)


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
@pytest.mark.parametrize("turn", [2.0, 6.0, 15.0])
@pytest.mark.parametrize("axis", [0, 2])
def test_large_steps_take_the_exact_sin_cos(rate_hz: float, turn: float, axis: int) -> None:
    """Fast roll or yaw spins (up to 0.2 rad per step), the angles wrapping many times."""
    rng = np.random.default_rng(int(turn) + axis)
    calib = _calib(rng)
    n = 4000
    t = np.cumsum(np.full(n, 1.0 / rate_hz) * (1.0 + 0.2 * rng.uniform(-1, 1, n)))
    rate = np.stack([0.2 * np.sin(3.0 * t), 0.2 * np.cos(2.0 * t), 0.1 * np.sin(t)], axis=1)
    rate[:, axis] += turn * (1.0 + 0.3 * np.sin(t))
    rate += rng.normal(0.0, 0.01, (n, 3))
    still = (t % 2.0) < 0.5
    tilt = rng.normal(0, 0.3, (n, 2))
    _gyro_vs_reference(t, rate, tilt, still, calib, GyroKfSettings())
