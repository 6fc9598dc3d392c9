"""Quadrotor flights (issue 9): minimum-jerk calculus, thrust attitude, drag, lever arm, per-seed draws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.sim import SCENARIOS, SensorErrors, get_scenario, simulate
from imunav.sim.flights import quad_drag_flight, quad_legs_minjerk, quad_minjerk
from imunav.sim.motion import Motion, Ramp, minimum_jerk_ramp
from imunav.sim.quad import Quadrotor, SinesPath
from test_sim_generate import _errors

G = STANDARD_GRAVITY_MPS2
CLEAN = SensorErrors.clean()
GRAVITY_W = np.array([0.0, 0.0, -G])
FLIGHTS = ["quad-minjerk", "quad-yaw-translate", "quad-legs-minjerk", "quad-long-flight", "quad-drag-flight"]
SHORT = {"quad-long-flight": {"duration_s": 40.0}, "quad-drag-flight": {"duration_s": 30.0}}


def test_minimum_jerk_ramp_end_points_and_derivatives() -> None:
    s, ds, dds = minimum_jerk_ramp(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(s, [0.0, 1.0])
    np.testing.assert_array_equal(ds, [0.0, 0.0])
    np.testing.assert_array_equal(dds, [0.0, 0.0])
    tau, h = np.linspace(0.01, 0.99, 99), 1e-6
    plus, minus = minimum_jerk_ramp(tau + h), minimum_jerk_ramp(tau - h)
    np.testing.assert_allclose((plus[0] - minus[0]) / (2 * h), minimum_jerk_ramp(tau)[1], atol=1e-7)
    np.testing.assert_allclose((plus[1] - minus[1]) / (2 * h), minimum_jerk_ramp(tau)[2], atol=1e-6)
    # acceleration peaks at 1/2 -+ sqrt(3)/6 with |s''| = 10 sqrt(3) / 3 (the jerk is zero there)
    peak = 0.5 - math.sqrt(3.0) / 6.0
    assert minimum_jerk_ramp(np.array([peak]))[2][0] == pytest.approx(10 * math.sqrt(3) / 3, rel=1e-12)
    assert np.all(np.diff(minimum_jerk_ramp(tau)[0]) > 0)
    with pytest.raises(SettingsError, match="profile"):
        Ramp(0.0, 1.0, (1.0, 0.0, 0.0), "cubic")


@pytest.mark.parametrize("seed", range(8))
def test_quad_minjerk_draws_and_ends_at_rest_at_the_target(seed: int) -> None:
    motion = quad_minjerk(seed=seed)
    p = motion.params
    assert 1.0 <= p["distance_m"] <= 4.0
    assert 4.0 <= p["move_s"] <= 8.0
    ((start, stop),) = motion.moving_intervals()
    assert start == 2.0
    assert stop == pytest.approx(2.0 + p["move_s"])
    h = math.radians(p["heading_deg"])
    ends = np.array([start, stop, motion.duration_s])
    np.testing.assert_allclose(
        motion.position(ends)[1:],
        [[p["distance_m"] * math.cos(h), p["distance_m"] * math.sin(h), 0.0]] * 2,
        atol=1e-12,
    )
    np.testing.assert_array_equal(motion.velocity(ends), np.zeros((3, 3)))
    np.testing.assert_array_equal(motion.acceleration(ends), np.zeros((3, 3)))
    # the peak acceleration of a minimum-jerk move: 10 sqrt(3)/3 D / T^2
    tau = 0.5 - math.sqrt(3.0) / 6.0
    a = motion.acceleration(np.array([start + tau * p["move_s"]]))
    assert np.linalg.norm(a) == pytest.approx(10 * math.sqrt(3) / 3 * p["distance_m"] / p["move_s"] ** 2)
    assert quad_minjerk(seed=seed).params == p  # reproducible
    assert quad_minjerk(seed=seed + 100).params != p


def test_simulate_passes_its_seed_to_the_flight_and_records_the_draw() -> None:
    log_a, truth_a = simulate("quad-minjerk", errors=CLEAN, seed=3)
    _log_b, truth_b = simulate("quad-minjerk", errors=CLEAN, seed=4)
    assert truth_a.meta["motion"]["params"] == quad_minjerk(seed=3).params
    assert truth_a.meta["motion"]["params"] != truth_b.meta["motion"]["params"]
    _, truth_c = simulate("quad-minjerk", errors=CLEAN, seed=3, distance_m=2.5)
    assert truth_c.meta["motion"]["params"]["distance_m"] == 2.5
    np.testing.assert_allclose(np.linalg.norm(truth_c.pos_w_m[-1]), 2.5, atol=1e-9)
    assert len(log_a) == len(truth_a)


def _path_m(truth: object) -> float:
    pos = truth.pos_w_m  # type: ignore[attr-defined]
    return float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))


@pytest.mark.parametrize("name", FLIGHTS)
def test_clean_flights_integrate_back_to_truth(name: str) -> None:
    # Same reference strapdown as tests/test_sim_generate.py. Its O(dt^2) error grows with the
    # path: ~1 mm on the short moves (bound 1 mm, as there), ~1.3e-5 of the path on the
    # fast never-stopping flights (8 m/s, 25 deg tilt; bound 2e-5 of the path; the next test
    # shows it is the integrator's dt^2, not the generator's).
    log, truth = simulate(name, errors=CLEAN, seed=5, **SHORT.get(name, {}))
    end, worst, att_deg = _errors(log, truth, "two-sample")
    bound = 1e-3 if name not in SHORT else 2e-5 * _path_m(truth)
    assert worst < bound, f"trajectory off by up to {worst * 1e3:.3f} mm"
    assert att_deg < 0.01, f"attitude off by {att_deg:.2e} deg"
    assert end <= worst
    assert np.linalg.norm(truth.pos_w_m[-1]) > 0.3


def test_long_flight_residual_is_second_order_in_dt() -> None:
    worst = {}
    for rate in (100.0, 200.0):
        log, truth = simulate("quad-long-flight", errors=CLEAN, seed=5, rate_hz=rate, duration_s=30.0)
        worst[rate] = _errors(log, truth, "two-sample")[1]
    assert worst[100.0] > 1e-5
    assert worst[200.0] < 0.3 * worst[100.0], worst


@pytest.mark.parametrize("name", FLIGHTS)
def test_flights_increments_integrate_exactly(name: str) -> None:
    log, truth = simulate(name, errors=CLEAN, seed=6, sampling="increment", **SHORT.get(name, {}))
    _end, worst, att_deg = _errors(log, truth, "increment")
    # the trapezoid's position error: dt^2 / 12 max|a| per step, summed; 1 mm is a wide bound
    assert worst < 1e-3
    assert att_deg < 1e-7


def _rot_rotor(motion: Quadrotor, t: np.ndarray) -> Rotation:
    return motion.rotor_rotation(t)


def test_thrust_direction_is_the_specific_force_direction() -> None:
    motion = quad_legs_minjerk(seed=2)
    t = np.linspace(0.0, motion.duration_s, 3001)
    force_w = motion.acceleration(t) - GRAVITY_W
    z_b = motion.rotation(t).apply([0.0, 0.0, 1.0])
    np.testing.assert_allclose(np.cross(z_b, force_w), 0.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", z_b, force_w) > 0.0)
    # yaw is the path's: the body x axis projected on the horizontal points along the yaw
    yaw = motion.path.yaw_rad(t)
    x_b = motion.rotation(t).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(np.arctan2(x_b[:, 1], x_b[:, 0]), np.angle(np.exp(1j * yaw)), atol=1e-9)


def test_drag_term_is_minus_mu_v_in_rotor_axes() -> None:
    motion = quad_drag_flight(seed=1, duration_s=60.0, lever_arm_m=(0.0, 0.0, 0.0))
    mu = np.array([*motion.drag_per_s, 0.0])
    assert 0.1 <= mu[0] <= 0.3
    assert 0.1 <= mu[1] <= 0.3
    t = np.linspace(5.0, 60.0, 2001)
    rot_wb = motion.rotation(t)
    f_b = rot_wb.inv().apply(motion.acceleration(t) - GRAVITY_W)  # what the accelerometer reads
    f_r = motion.rot_br.inv().apply(f_b)  # in rotor axes
    v_r = motion.rotor_rotation(t).inv().apply(motion.velocity(t))
    speed = np.linalg.norm(v_r[:, :2], axis=1)
    assert speed.max() > 1.0
    np.testing.assert_allclose(f_r[:, :2], -mu[:2] * v_r[:, :2], atol=1e-9)  # fixed point to rounding
    assert np.all(f_r[:, 2] > 0.5 * G)
    # the rotor frame really is rotated from the IMU's: the IMU's own x/y see the thrust too
    assert np.abs(f_b[:, :2]).max() > 0.05
    # and without drag the same path has no rotor-plane force
    still = Quadrotor(motion.path, rotor_rotvec_rad=motion.rotor_rotvec_rad)
    f0 = still.rot_br.inv().apply(still.rotation(t).inv().apply(motion.acceleration(t) - GRAVITY_W))
    np.testing.assert_allclose(f0[:, :2], 0.0, atol=1e-9)


def test_lever_arm_adds_alpha_cross_r_plus_centripetal() -> None:
    # Same path and attitude with and without a lever arm; the readings differ by
    # alpha x r + omega x (omega x r). The increment samples are interval means: omega, alpha
    # and the lever term are taken at mid-interval from the gyro (omega_k, central differences
    # for alpha), exact to O(dt^2 |d^2/dt^2 (lever term)|) ~ 1e-5 m/s^2 at 200 Hz here.
    arm = (0.08, -0.05, 0.1)
    kw = {"duration_s": 30.0, "drag_per_s": (0.2, 0.15), "rotor_rotvec_rad": (0.01, -0.02, 0.005)}
    with_arm, truth = simulate(
        "quad-drag-flight", errors=CLEAN, seed=2, rate_hz=200.0, sampling="increment", lever_arm_m=arm, **kw
    )
    no_arm, _ = simulate(
        "quad-drag-flight",
        errors=CLEAN,
        seed=2,
        rate_hz=200.0,
        sampling="increment",
        lever_arm_m=(0, 0, 0),
        **kw,
    )
    np.testing.assert_allclose(with_arm.gyro_b_radps, no_arm.gyro_b_radps, atol=1e-9)
    assert truth.meta["motion"]["lever_arm_m"] == list(arm)
    dt = 1.0 / 200.0
    w = np.asarray(with_arm.gyro_b_radps)
    alpha = (w[2:] - w[:-2]) / (2 * dt)
    r = np.asarray(arm)
    expected = np.cross(alpha, r) + np.cross(w[1:-1], np.cross(w[1:-1], r))
    diff = np.asarray(with_arm.accel_b_mps2 - no_arm.accel_b_mps2)[1:-1]
    assert np.abs(expected).max() > 0.02  # the term is there
    # alpha steps where the envelope's snap does (leaving rest, end of the fade-in): skip those
    t_mid = with_arm.t_s[1:-1]
    smooth = (np.abs(t_mid - 3.0) > 0.05) & (np.abs(t_mid - 8.0) > 0.05)  # leaves rest; fade-in ends
    np.testing.assert_allclose(diff[smooth], expected[smooth], atol=2e-4)


def test_long_flight_never_rests_and_tilts_up_to_the_target() -> None:
    log, truth = simulate("quad-long-flight", errors=CLEAN, seed=3, duration_s=300.0, sampling="increment")
    assert truth.euler_rad is not None
    tilt = np.degrees(np.arccos(np.cos(truth.euler_rad[:, 0]) * np.cos(truth.euler_rad[:, 1])))
    assert 24.0 < tilt.max() <= 25.0 + 0.1  # scaled on a 20 Hz grid to 25 deg
    moving = log.t_s > 3.0 + 5.0  # after the rest and the fade-in
    speed = np.linalg.norm(truth.vel_w_mps, axis=1)[moving]  # type: ignore[arg-type]
    rate = np.linalg.norm(log.gyro_b_radps, axis=1)[moving]
    # never near rest: in every 1 s window the body moves or turns noticeably
    win = 100
    n = speed.size // win * win
    busiest = np.maximum(
        speed[:n].reshape(-1, win).max(axis=1) / 0.2, rate[:n].reshape(-1, win).max(axis=1) / 0.1
    )
    assert busiest.min() > 1.0
    assert not np.any(truth.meta["stationary"][log.t_s > 3.01])


def test_every_flight_is_registered_and_starts_level_at_rest() -> None:
    for name in FLIGHTS:
        assert name in SCENARIOS
        motion = get_scenario(name, seed=0, **SHORT.get(name, {}))
        assert isinstance(motion, Quadrotor)
        assert motion.moving_intervals()[0][0] >= 2.0
        lever = motion.rotation([0.0]).apply(motion.lever_arm_m)  # type: ignore[attr-defined]
        np.testing.assert_allclose(motion.position([0.0]), lever.reshape(1, 3), atol=1e-15)  # CoM at 0
        # the rotor frame is level (the IMU is rotated from it by rot_br in the drag flight)
        np.testing.assert_allclose(motion.rotor_rotation([0.0]).magnitude(), 0.0, atol=1e-15)


def test_bad_flight_arguments() -> None:
    with pytest.raises(SettingsError, match="drag_per_s"):
        Quadrotor(Motion(5.0), drag_per_s=(-0.1, 0.1))
    with pytest.raises(SettingsError, match="lever_arm_m"):
        Quadrotor(Motion(5.0), lever_arm_m=(0.1, 0.2))
    with pytest.raises(SettingsError, match="rest_before_s"):
        quad_minjerk(rest_before_s=0.5)
    with pytest.raises(SettingsError, match="legs"):
        quad_legs_minjerk(legs=0)
    with pytest.raises(SettingsError, match="SinesPath"):
        SinesPath(10.0, np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))


def test_minjerk_acceleration_peaks_look_like_rest_to_the_sensors() -> None:
    # The failure mode: at the acceleration peaks the jerk is zero, so the tilt is
    # constant (gyro reads ~0) and |f| = sqrt(g^2 + a^2) stays within ~1 % of g.
    log, _truth = simulate("quad-minjerk", errors=CLEAN, seed=0, rate_hz=200.0)
    motion = quad_minjerk(seed=0)
    p = motion.params
    peak_t = 2.0 + (0.5 - math.sqrt(3.0) / 6.0) * p["move_s"]
    k = int(np.argmin(np.abs(log.t_s - peak_t)))
    rate = np.linalg.norm(log.gyro_b_radps, axis=1)
    assert rate[k] < 0.02 * rate.max()
    a_peak = 10 * math.sqrt(3) / 3 * p["distance_m"] / p["move_s"] ** 2
    f = float(np.linalg.norm(log.accel_b_mps2[k]))
    assert f == pytest.approx(math.hypot(G, a_peak), rel=1e-4)
    assert abs(f - G) / G < 0.015
