"""The numba filter kernels (eq. 4-11) against the plain numpy reference loop, and chunking."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imunav.errors import SettingsError
from imunav.kalman import (
    AccelKfSettings,
    GyroKfSettings,
    accel_filter,
    accel_noise,
    gyro_filter,
    gyro_noise,
    motion_gravity_counts,
)
from imunav.kalman.kernels import G_ANGLE, G_COS, G_HOVER_DEV_MPS2, G_SIN, TRIG_RESYNC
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


def test_the_angles_sines_follow_by_the_angle_sum_and_stay_libms() -> None:
    """The gyro step keeps the angles' sin and cos from one sample to the next by the angle sum
    (libm only every TRIG_RESYNC samples and after a step of 0.01 rad or more). Over 30 resync
    periods of a yaw at up to 6 rad/s at 100 Hz (steps of up to 0.06 rad: both paths), the yaw
    wrapping many times, stationary runs between, the angles match the numpy reference (libm
    every sample) to 1e-9 rad (measured 7e-13), and the kept sines and cosines are libm's of the
    final angles to 1e-13 (measured 6e-16)."""
    rng = np.random.default_rng(7)
    n = 30 * TRIG_RESYNC
    t = np.arange(n) / 100.0
    # a yaw of up to 6 rad/s with the body near level (Euler angles stay well conditioned)
    rate = np.column_stack([np.zeros(n), np.zeros(n), 6.0 * np.sin(0.05 * t) ** 2])
    rate += rng.normal(0.0, 0.01, (n, 3))
    still = (t % 40.0) < 2.0
    rate[still] = rng.normal(0.0, 0.002, (int(still.sum()), 3))
    tilt = rng.normal(0.0, 0.01, (n, 2))
    calib = dataclasses.replace(_calib(rng), euler0_rad=np.zeros(3))
    s = GyroKfSettings(gamma=1e-6)
    euler, bias, state = gyro_filter(t, rate, tilt, still, calib, s, use_updates=True)
    r_meas, P0 = gyro_noise(calib, s)
    euler_ref, bias_ref = gyro_kf_reference(
        t, rate, tilt, still, use_updates=True, tilt_from_gravity=True,
        gamma=s.gamma, r_meas=r_meas, angle0=calib.euler0_rad, P0=P0,
    )  # fmt: skip
    assert np.ptp(np.unwrap(euler_ref[:, 2])) > 20 * np.pi  # the yaw wrapped many times
    np.testing.assert_allclose(euler, euler_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bias, bias_ref, rtol=0, atol=1e-9)
    final = state[G_ANGLE : G_ANGLE + 3]
    np.testing.assert_allclose(state[G_SIN : G_SIN + 3], np.sin(final), rtol=0, atol=1e-13)
    np.testing.assert_allclose(state[G_COS : G_COS + 3], np.cos(final), rtol=0, atol=1e-13)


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


def test_a_state_given_by_hand_gets_its_sines_from_its_angles() -> None:
    """A state whose angles were changed after a run (a re-levelling, say) is taken with the sines
    of the new angles, so the next chunk equals a run started from them; a state of another size
    is refused."""
    calib, t, rate, tilt, still, _a = _random_case(5, 400, 0.0, 0.05)
    s = GyroKfSettings()
    _e, _b, st = gyro_filter(t[:200], rate[:200], tilt[:200], still[:200], calib, s, use_updates=True)
    edited = st.copy()
    edited[G_ANGLE : G_ANGLE + 3] += (0.2, -0.1, 0.3)
    fixed = edited.copy()
    fixed[G_SIN : G_SIN + 3] = np.sin(edited[G_ANGLE : G_ANGLE + 3])
    fixed[G_COS : G_COS + 3] = np.cos(edited[G_ANGLE : G_ANGLE + 3])
    part = (t[200:], rate[200:], tilt[200:], still[200:], calib, s)
    got, _b, _ = gyro_filter(*part, use_updates=True, state=edited)
    want, _b, _ = gyro_filter(*part, use_updates=True, state=fixed)
    np.testing.assert_array_equal(got, want)
    with pytest.raises(SettingsError, match="holds"):
        gyro_filter(*part, use_updates=True, state=st[:24])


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


def _tilted_forces(rng: np.random.Generator, n: int, spread_mps2: float) -> np.ndarray:
    """Specific forces near gravity (9.81 m/s^2, tilted up to ~0.3 rad) plus noise of ``spread_mps2``."""
    roll = 0.2 * np.sin(np.linspace(0.0, 6.0, n)) + rng.normal(0, 0.05)
    pitch = 0.15 * np.cos(np.linspace(0.0, 4.0, n)) + rng.normal(0, 0.05)
    up_b = np.stack([-np.sin(pitch), np.sin(roll) * np.cos(pitch), np.cos(roll) * np.cos(pitch)], axis=1)
    return 9.81 * up_b + rng.normal(0.0, spread_mps2, (n, 3))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 300),
    jitter=st.floats(0.0, 0.5),
    p_switch=st.floats(0.0, 0.3),
    spread=st.sampled_from([0.02, 0.3, 3.0]),
    reject=st.sampled_from([0.05, 0.3, 50.0]),
    tilt_std=st.sampled_from([0.023, 0.3]),
    gate_p=st.sampled_from([0.99, 0.3]),
    hover_tau=st.sampled_from([60.0, 0.05, np.inf]),
    hover_tilt=st.sampled_from([0.05, 1e-4, 1.0]),
    use_updates=st.booleans(),
)
def test_gravity_aiding_in_motion_matches_the_reference(
    seed: int,
    n: int,
    jitter: float,
    p_switch: float,
    spread: float,
    reject: float,
    tilt_std: float,
    gate_p: float,
    hover_tau: float,
    hover_tilt: float,
    use_updates: bool,
) -> None:
    """The kernel's rejection test, gate, update and hover reference against the numpy oracle.

    The drawn spreads, windows and gates make every branch happen (accepted, refused by the
    window, refused by the gate, the reference following or held); the comparison includes the
    reference itself and the counts, which the angles alone would not pin down."""
    calib, t, rate, tilt, still, _a = _random_case(seed, n, jitter, p_switch)
    rate *= 0.1
    f = _tilted_forces(np.random.default_rng(seed + 1), n, spread)
    s = GyroKfSettings(
        gamma=1e-6,
        motion_gravity=True,
        motion_tilt_std_rad=tilt_std,
        accel_rejection_mps2=reject,
        motion_gate_probability=gate_p,
        hover_tau_s=hover_tau,
        hover_tilt_std_rad=hover_tilt,
    )
    euler, bias, state = gyro_filter(t, rate, tilt, still, calib, s, use_updates=use_updates, accel_b=f)
    r_meas, P0 = gyro_noise(calib, s)
    diag: dict[str, float] = {}
    euler_ref, bias_ref = gyro_kf_reference(
        t, rate, tilt, still, use_updates=use_updates, tilt_from_gravity=True, gamma=s.gamma,
        r_meas=r_meas, angle0=calib.euler0_rad, P0=P0, accel_b=f, motion=s,
        force_mps2=calib.gravity_mps2, diag=diag,
    )  # fmt: skip
    np.testing.assert_allclose(euler, euler_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(bias, bias_ref, rtol=0, atol=1e-9)
    assert abs(state[G_HOVER_DEV_MPS2] - diag["hover_dev_mps2"]) <= 1e-9
    assert motion_gravity_counts(state) == {"accepted": diag["accepted"], "rejected": diag["rejected"]}


def test_gravity_aiding_in_motion_learns_the_bias_a_flight_never_rests_to_learn() -> None:
    """A level body, never at rest, whose rates keep an uncorrected bias (1 and -2 mrad/s on roll
    and pitch): without gravity aiding in motion the tilt drifts by bias x t (60 s: 0.06 and
    0.12 rad); with it the filters learn the bias (their bias states) and hold the tilt. Accel
    noise 0.02 m/s^2, 2 mrad of tilt per sample, 0.023 rad per second of looks: after 60 s the
    tilt is held to a few 1e-4 rad (measured 7e-5) and the bias is learnt to about 1 % (measured
    0.99 and 1.98 mrad/s); allowed 2 mrad and 10 %."""
    rng = np.random.default_rng(5)
    n, dt = 12_000, 0.005
    t = np.arange(n) * dt
    f = np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.02, (n, 3))
    calib = Calibration(
        start_s=0.0, stop_s=1.0, n_samples=200, gyro_bias_b_radps=np.zeros(3), gyro_var_b=np.full(3, 1e-6),
        accel_mean_b_mps2=np.array([0.0, 0.0, 9.81]), accel_var_b=np.full(3, 4e-4), gravity_mps2=9.81,
        euler0_rad=np.zeros(3),
    )  # fmt: skip
    still = np.zeros(n, dtype=bool)
    rate, tilt = np.zeros((n, 3)), np.zeros((n, 2))
    rate[:, 0], rate[:, 1] = 1e-3, -2e-3
    aided, bias, state = gyro_filter(
        t, rate, tilt, still, calib, GyroKfSettings(motion_gravity=True), use_updates=True, accel_b=f
    )
    free, _b, _s = gyro_filter(t, rate, tilt, still, calib, GyroKfSettings(), use_updates=True, accel_b=f)
    np.testing.assert_allclose(free[-1, :2], [0.06, -0.12], rtol=0.01)
    assert np.abs(aided[-1, :2]).max() < 2e-3
    np.testing.assert_allclose(bias[-1, :2], [1e-3, -2e-3], rtol=0.1)
    assert motion_gravity_counts(state) == {"accepted": n - 1, "rejected": 0}


def test_gravity_aiding_in_motion_needs_the_forces() -> None:
    calib, t, rate, tilt, still, _a = _random_case(1, 50, 0.0, 0.1)
    with pytest.raises(SettingsError, match="accel_b"):
        gyro_filter(t, rate, tilt, still, calib, GyroKfSettings(motion_gravity=True), use_updates=True)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("motion_tilt_std_rad", 0.0),
        ("motion_tilt_std_rad", np.nan),
        ("accel_rejection_mps2", -1.0),
        ("hover_tilt_std_rad", np.inf),
        ("hover_tau_s", 0.0),
        ("hover_tau_s", np.nan),
        ("motion_gate_probability", 1.0),
        ("motion_gate_probability", 0.0),
    ],
)
def test_gravity_aiding_settings_are_validated(field: str, value: float) -> None:
    with pytest.raises(SettingsError, match=field):
        GyroKfSettings(**{field: value})  # type: ignore[arg-type]


def test_gravity_aiding_in_motion_is_compiled_in_only_when_asked() -> None:
    """The method token carries the switch (S_MOTION): the default loop has no such code, and a
    method without the paper filters ignores the setting."""
    from dataclasses import replace

    from imunav.methods import get_method
    from imunav.navbuffer import S_MOTION, method_token
    from imunav.settings import NavSettings

    def code(method: str, settings: NavSettings) -> int:
        return method_token(get_method(method), settings).ndim - 1

    aided = replace(NavSettings(), gyro_kf=GyroKfSettings(motion_gravity=True))
    assert not code("kf-zvc", NavSettings()) & S_MOTION
    assert code("kf-zvc", aided) & S_MOTION
    assert code("kf", aided) & S_MOTION
    assert not code("raw", aided) & S_MOTION
