"""The generator: clean signals integrate back to the truth; rest, tilt and frame invariants.

Reference strapdowns used here (state at t_0 taken from the truth, samples 1..n-1 integrated):

``increment`` scheme (matches ``sampling="increment"`` exactly)
    rot_k = rot_{k-1} exp(w_k dt);  v_k = v_{k-1} + (rot_{k-1} exp(w_k dt / 2) f_k + g_w) dt;
    p_k = p_{k-1} + (v_{k-1} + v_k) dt / 2.
    Rotation and velocity are exact by construction of the increments; the trapezoid's error
    sums to dt^2 / 12 (a_end - a_start) = 0 for rest-to-rest motions. Tolerance: rounding (1e-6).

``two-sample`` scheme (for ``sampling="average"``: boxcar-averaged rate and specific force)
    dth_k = w_k dt, dv_k = f_k dt;  rot_k = rot_{k-1} exp(dth_k + dth_{k-1} x dth_k / 12) (coning);
    v_k = v_{k-1} + rot_{k-1} [exp(dth_k / 2) (dv_k - dth_k x (dth_k x dv_k) / 24)
                                + (dth_{k-1} x dv_k + dv_{k-1} x dth_k) / 12] + g_w dt  (sculling);
    trapezoidal position. Its error is O(dt^2) (checked by halving dt): about 0.2 mm and 1e-6 deg
    at 100 Hz over these scenarios, so the brief's bounds (1 mm, 0.01 deg) hold with a 5x margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, level_from_specific_force
from imunav.records import GroundTruth, ImuLog
from imunav.sim import Motion, Ramp, SensorErrors, clean_signals, get_scenario, sample_times, simulate
from imunav.sim.motion import interval_stationary

G = STANDARD_GRAVITY_MPS2
CLEAN = SensorErrors.clean()
MOVING_SCENARIOS = ["paper-translation", "paper-roll", "quad-legs", "yaw-turn", "quad-translation", "roll"]


def _rot(q_wxyz: NDArray[np.float64]) -> Rotation:
    return Rotation.from_quat(np.roll(q_wxyz, -1, axis=-1))


def strapdown(log: ImuLog, truth: GroundTruth, *, scheme: str) -> tuple[NDArray[np.float64], Rotation]:
    """Positions (n, 3) and attitudes of the reference strapdowns in the module docstring."""
    assert truth.quat_wxyz is not None
    assert truth.vel_w_mps is not None
    dt = np.diff(log.t_s)[:, None]
    dth = np.array(log.gyro_b_radps[1:]) * dt
    dv = np.array(log.accel_b_mps2[1:]) * dt
    first = np.array(log.gyro_b_radps[:1]) * dt[0], np.array(log.accel_b_mps2[:1]) * dt[0]
    dth_prev, dv_prev = np.vstack([first[0], dth[:-1]]), np.vstack([first[1], dv[:-1]])
    if scheme == "increment":
        phi, dv_start = dth, Rotation.from_rotvec(0.5 * dth).apply(dv)
    else:
        phi = dth + np.cross(dth_prev, dth) / 12.0
        body = Rotation.from_rotvec(0.5 * dth).apply(dv - np.cross(dth, np.cross(dth, dv)) / 24.0)
        dv_start = body + (np.cross(dth_prev, dv) + np.cross(dv_prev, dth)) / 12.0
    increments = Rotation.from_rotvec(phi)
    rot = _rot(truth.quat_wxyz[0])
    quats = [rot.as_quat()]
    for k in range(len(increments)):
        rot = rot * increments[k]
        quats.append(rot.as_quat())
    rots = Rotation.from_quat(np.array(quats))
    dv_w = rots[:-1].apply(dv_start) + np.array([0.0, 0.0, -G]) * dt
    vel = truth.vel_w_mps[0] + np.vstack([np.zeros(3), np.cumsum(dv_w, axis=0)])
    steps = 0.5 * (vel[1:] + vel[:-1]) * dt
    pos = truth.pos_w_m[0] + np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    return pos, rots


def _errors(log: ImuLog, truth: GroundTruth, scheme: str) -> tuple[float, float, float]:
    """(end position error m, max position error m, end attitude error deg)."""
    pos, rot = strapdown(log, truth, scheme=scheme)
    assert truth.quat_wxyz is not None
    att = (_rot(truth.quat_wxyz[-1]).inv() * rot[-1]).magnitude()
    err = np.linalg.norm(pos - truth.pos_w_m, axis=1)
    return float(err[-1]), float(err.max()), math.degrees(float(att))


@pytest.mark.parametrize("name", MOVING_SCENARIOS)
def test_clean_average_integrates_back_to_truth(name: str) -> None:
    log, truth = simulate(name, errors=CLEAN)
    end, worst, att_deg = _errors(log, truth, "two-sample")
    assert end < 1e-3, f"end point off by {end * 1e3:.3f} mm"
    assert worst < 1e-3, f"trajectory off by up to {worst * 1e3:.3f} mm"
    assert att_deg < 0.01, f"attitude off by {att_deg:.2e} deg"
    assert np.linalg.norm(truth.pos_w_m[-1]) > 0.5 or name in {"paper-roll", "yaw-turn", "roll"}


def test_average_residual_is_second_order_in_dt() -> None:
    # The residual of the average mode is the reference integrator's O(dt^2) discretisation, not a
    # generator error: halving dt must divide it by about 4 (an O(1) generator bug would not shrink).
    worst = {}
    for rate in (100.0, 200.0):
        log, truth = simulate("quad-legs", errors=CLEAN, rate_hz=rate)
        worst[rate] = _errors(log, truth, "two-sample")[1]
    assert worst[100.0] > 1e-6
    assert worst[200.0] < 0.35 * worst[100.0], worst


def _trapezoid_bound(name: str, dt: float) -> float:
    """Bound of the trapezoid's position error mid-motion: dt^2 / 12 max|a_w| (+ rounding)."""
    accel = get_scenario(name).acceleration(np.linspace(0.0, 20.0, 20001))
    return dt**2 / 12.0 * float(np.linalg.norm(accel, axis=1).max()) * 1.01 + 1e-9


@pytest.mark.parametrize("name", MOVING_SCENARIOS)
def test_clean_increments_integrate_exactly(name: str) -> None:
    log, truth = simulate(name, errors=CLEAN, sampling="increment")
    end, worst, att_deg = _errors(log, truth, "increment")
    assert end < 1e-8  # rest to rest: the trapezoid's error telescopes to 0
    assert worst < _trapezoid_bound(name, 0.01)
    assert att_deg < 1e-8


def test_increments_with_jitter_integrate_exactly() -> None:
    log, truth = simulate("quad-legs", errors=CLEAN, sampling="increment", jitter_std_s=0.002, seed=4)
    steps = np.diff(log.t_s)
    assert steps.std() > 1e-3  # really uneven
    _end, worst, att_deg = _errors(log, truth, "increment")
    # uneven steps: the trapezoid's error no longer telescopes; it is bounded by the largest step's
    assert worst < _trapezoid_bound("quad-legs", float(steps.max()))
    assert att_deg < 1e-8


def test_modes_differ_only_by_coning_and_sculling() -> None:
    # The two modes differ by the coning / sculling terms: dt^2 |w x w'| / 12 (~3e-6 rad/s) and
    # dt^2 |w|^2 g / 24 (~1e-4 m/s^2) for these rates; bounds with a 3-10x margin.
    for name in ("quad-legs", "roll"):
        avg, _ = simulate(name, errors=CLEAN)
        inc, _ = simulate(name, errors=CLEAN, sampling="increment")
        assert np.abs(avg.gyro_b_radps - inc.gyro_b_radps).max() < 1e-5
        assert np.abs(avg.accel_b_mps2 - inc.accel_b_mps2).max() < 1e-3
    # single-axis rotation has no coning: the average rate is the increment
    avg, _ = simulate("yaw-turn", errors=CLEAN)
    inc, _ = simulate("yaw-turn", errors=CLEAN, sampling="increment")
    np.testing.assert_allclose(avg.gyro_b_radps, inc.gyro_b_radps, atol=1e-12)


def test_rest_level_reads_exactly_gravity_and_zero_rate() -> None:
    log, truth = simulate("paper-static", errors=CLEAN)
    assert np.all(log.gyro_b_radps == 0.0)
    assert np.all(log.accel_b_mps2 == np.array([0.0, 0.0, G]))
    assert np.all(truth.meta["stationary"])
    log, _ = simulate("paper-static", errors=CLEAN, gravity_mps2=9.812)
    assert np.all(log.accel_b_mps2 == np.array([0.0, 0.0, 9.812]))


@pytest.mark.parametrize("name", MOVING_SCENARIOS)
def test_stationary_samples_are_exact_rest_readings(name: str) -> None:
    log, truth = simulate(name, errors=CLEAN)
    rest = np.asarray(truth.meta["stationary"])
    assert rest[: int(2.0 * 100) + 1].all()  # >= 2 s at rest first
    assert not rest.all()
    assert truth.quat_wxyz is not None
    expect = _rot(truth.quat_wxyz[rest]).inv().apply(np.tile([0.0, 0.0, G], (int(rest.sum()), 1)))
    np.testing.assert_array_equal(log.gyro_b_radps[rest], 0.0)
    np.testing.assert_allclose(log.accel_b_mps2[rest], expect, atol=1e-12)
    assert truth.vel_w_mps is not None
    assert np.all(truth.vel_w_mps[rest] == 0.0)
    # moving samples really move: rate or specific force off its rest value
    moving = ~rest
    off = np.linalg.norm(log.gyro_b_radps[moving], axis=1) + np.abs(
        np.linalg.norm(log.accel_b_mps2[moving], axis=1) - G
    )
    assert np.all(off > 0.0)


def test_stationary_mask_is_read_only_and_matches_the_intervals() -> None:
    log, truth = simulate("quad-legs", errors=CLEAN)
    mask = truth.meta["stationary"]
    assert mask.dtype == np.bool_
    assert mask.shape == (len(log),)
    assert not mask.flags.writeable
    motion = get_scenario("quad-legs")
    t_prev = np.concatenate([[-0.01], log.t_s[:-1]])
    np.testing.assert_array_equal(mask, interval_stationary(motion, t_prev, log.t_s))
    # the sample-interval mask is stricter than the instantaneous one by at most one sample per stop
    instant = motion.stationary(log.t_s)
    assert np.all(instant[mask])
    assert (instant & ~mask).sum() <= len(motion.moving_intervals())


def test_tilted_rest_reads_rotated_gravity() -> None:
    log, truth = simulate("hover-still", errors=CLEAN, duration_s=5.0, roll_deg=10.0, pitch_deg=-5.0)
    np.testing.assert_allclose(np.linalg.norm(log.accel_b_mps2, axis=1), G, rtol=1e-15)
    euler = level_from_specific_force(log.accel_b_mps2[0])
    np.testing.assert_allclose(np.degrees(euler), [10.0, -5.0, 0.0], atol=1e-12)
    assert truth.euler_rad is not None
    np.testing.assert_allclose(
        np.degrees(truth.euler_rad), np.tile([10.0, -5.0, 0.0], (len(log), 1)), atol=1e-12
    )


def test_quadrotor_thrust_is_along_body_z_and_tilts_to_accelerate() -> None:
    log, truth = simulate("quad-translation", errors=CLEAN, distance_m=3.0, move_s=4.0)
    # f_b = (0, 0, |thrust|) at every instant, so its averages have no x, y part; what is left is
    # the 0.5 ms sub-step quadrature (O(h^2), ~2e-7 m/s^2 here, 1e5 below the accelerometer noise)
    assert np.abs(log.accel_b_mps2[:, :2]).max() < 1e-6
    assert truth.euler_rad is not None
    a_max = 3.0 * 7.513 / 4.0**2  # septic ramp: max s'' = 7.513 (at tau = 0.276)
    pitch_max = float(np.max(np.abs(truth.euler_rad[:, 1])))
    assert pitch_max == pytest.approx(math.atan(a_max / G), rel=1e-3)
    # nose-down to accelerate forward (+x): positive pitch tilts body z towards +x
    k_accel = (
        int(np.argmax(np.linalg.norm(truth.vel_w_mps, axis=1) > 0.05)) if truth.vel_w_mps is not None else 0
    )
    assert truth.euler_rad[k_accel, 1] > 0.0


def test_body_rates_have_the_convention_signs() -> None:
    log, _ = simulate("roll", errors=CLEAN, roll_deg=45.0)
    dt = np.diff(log.t_s, prepend=log.t_s[0] - 0.01)
    assert math.degrees(float(np.sum(log.gyro_b_radps[:, 0] * dt))) == pytest.approx(45.0, abs=1e-9)
    assert np.abs(log.gyro_b_radps[:, 1:]).max() < 1e-12
    log, _ = simulate("yaw-turn", errors=CLEAN, yaw_deg=-60.0)
    assert math.degrees(float(np.sum(log.gyro_b_radps[:, 2] * 0.01))) == pytest.approx(-60.0, abs=1e-9)


def test_truth_is_rebased_to_origin_and_zero_initial_yaw() -> None:
    # The same body motion started at yaw 30 deg (moving along its own x axis) must give the same
    # IMU signals and the same truth as the one started at yaw 0: truth is in the IMU's own frame.
    heading = math.radians(30.0)
    common = {"duration_s": 6.0, "thrust_aligned": True}
    yawed = Motion(
        position_ramps=(Ramp(2.0, 3.0, (2.0 * math.cos(heading), 2.0 * math.sin(heading), 0.0)),),
        euler0_rad=(0.0, 0.0, heading),
        **common,  # type: ignore[arg-type]
    )
    plain = Motion(position_ramps=(Ramp(2.0, 3.0, (2.0, 0.0, 0.0)),), **common)  # type: ignore[arg-type]
    log_a, truth_a = simulate(yawed, errors=CLEAN)
    log_b, truth_b = simulate(plain, errors=CLEAN)
    np.testing.assert_allclose(log_a.gyro_b_radps, log_b.gyro_b_radps, atol=1e-12)
    np.testing.assert_allclose(log_a.accel_b_mps2, log_b.accel_b_mps2, atol=1e-9)
    np.testing.assert_allclose(truth_a.pos_w_m, truth_b.pos_w_m, atol=1e-12)
    assert truth_a.euler_rad is not None
    assert truth_a.euler_rad[0, 2] == pytest.approx(0.0, abs=1e-15)


def test_truth_quaternions_are_valid_rotations() -> None:
    _log, truth = simulate("quad-legs", errors=CLEAN)
    q = truth.quat_wxyz
    assert q is not None
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-15)
    assert np.all(q[:, 0] >= 0.0)
    mats = _rot(q).as_matrix()
    np.testing.assert_allclose(
        mats @ mats.transpose(0, 2, 1), np.broadcast_to(np.eye(3), mats.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(mats), 1.0, atol=1e-14)


@settings(max_examples=8, deadline=None)
@given(
    distance=st.floats(1.0, 4.0),
    heading=st.floats(-180.0, 180.0),
    climb=st.floats(-0.5, 0.5),
    move_s=st.floats(2.5, 5.0),
)
def test_any_quad_translation_integrates_back(
    distance: float, heading: float, climb: float, move_s: float
) -> None:
    log, truth = simulate(
        "quad-translation",
        errors=CLEAN,
        distance_m=distance,
        heading_deg=heading,
        climb_m=climb,
        move_s=move_s,
    )
    h = math.radians(heading)
    np.testing.assert_allclose(
        truth.pos_w_m[-1], [distance * math.cos(h), distance * math.sin(h), climb], atol=1e-12
    )
    _end, worst, att_deg = _errors(log, truth, "two-sample")
    assert worst < 1e-3
    assert att_deg < 0.01


def test_sample_times_and_jitter() -> None:
    t = sample_times(7.12, 100.0)
    assert t.size == 713
    assert t[0] == 0.0
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=1e-9)
    jittered = sample_times(7.12, 100.0, jitter_std_s=0.003, rng=np.random.default_rng(1))
    assert jittered[0] == 0.0
    assert np.all(np.diff(jittered) >= 0.2 * 0.01 - 1e-15)
    assert np.abs(jittered - t).max() <= 0.004 + 1e-15
    log_a, _ = simulate("roll", jitter_std_s=0.002, seed=5)
    log_b, _ = simulate("roll", jitter_std_s=0.002, seed=5)
    np.testing.assert_array_equal(log_a.t_s, log_b.t_s)


def test_bad_arguments_raise_settings_errors() -> None:
    with pytest.raises(SettingsError, match="unknown scenario"):
        simulate("loop-the-loop")
    with pytest.raises(SettingsError, match="need a scenario name"):
        simulate(Motion(3.0), roll_deg=3.0)
    with pytest.raises(SettingsError, match="sampling"):
        simulate("roll", sampling="nearest")  # type: ignore[arg-type]
    with pytest.raises(SettingsError, match="rate_hz"):
        simulate("roll", rate_hz=0.0)
    with pytest.raises(SettingsError, match="strictly increasing"):
        clean_signals(Motion(3.0), np.array([0.0, 0.0, 0.1]))
