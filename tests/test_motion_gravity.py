"""Gravity aiding in motion on a body that tilts with its thrust (``eskf``).

A multirotor accelerating horizontally at a tilts its thrust, so its accelerometer still reads
|f| = sqrt(g^2 + a^2) ~ g + a^2 / 2g: the |f| rejection test (0.1 m/s^2) lets accelerations up
to about 1.4 m/s^2 through, and each such block's specific force is off the gravity direction by
a. The measurement's std must cover that (``EskfSettings.gravity_motion_std_mps2``, 1.0 m/s^2).
With 0.5 m/s^2 the filter took those blocks as tilt looks accurate to 3 deg and grew confident in a
wrong tilt; on the MEMS legs check's seed 18 that tilt then failed every later rest's stillness
test (430 % of path).

The rejection window's reference moves with the accelerometer bias along the vertical
(``EskfSettings.hover_tau_s``): a fixed one ends gravity aiding once a warming accelerometer has
moved |f| out of it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.spatial.transform import Rotation

from imunav import navigate
from imunav.calibrate import calibrate
from imunav.kalman.eskf import EskfSettings, EskfState, eskf_filter
from imunav.kalman.eskf_kernels import C_P, N_GRAV_ACCEPTED, N_QUAT, X_ATT
from imunav.report.acceptance import (
    CHECKS,
    get_check,
    long_flight_check,
    run_check,
    simulate_case,
    tilt_rmse_deg,
)
from imunav.settings import NavSettings
from imunav.sim import SensorErrors


def test_no_seed_of_the_legs_check_diverges() -> None:
    """MEMS errors, 20 seeds: every seed within the core check's 2 % target, not only the median
    (measured: median 0.32 %, worst 0.72 %; with a 0.5 m/s^2 std seed 18 was 430 %)."""
    scores = run_check("legs", range(20), "eskf")
    assert scores.max() <= CHECKS["legs"].target, np.round(scores, 2)
    # the 0.5 m/s^2 std on the seed that diverged: the test tells the two apart
    log, truth = simulate_case(get_check("legs"), 18)
    tight = NavSettings(eskf=replace(EskfSettings(), gravity_motion_std_mps2=0.5, gyro_scale_std=0.0))
    assert get_check("legs").score(navigate(log, "eskf", tight), truth) > 10 * CHECKS["legs"].target


def test_velocity_after_each_move_is_within_the_filters_own_covariance() -> None:
    """The causal filter's velocity error at the last moving sample of each leg (MEMS legs check,
    20 seeds, 60 moves), normalised by its own per-axis std: a consistent filter gives about a
    chi2(3) NEES (90th percentile 6.25; about, as the axes' errors are correlated). Allowed: 1.5 x
    that, for the MEMS errors the filter does not model (misalignment, drift). Measured: p90 4.6;
    with the 0.5 m/s^2 std 19.9."""
    check = get_check("legs")
    nees = []
    for seed in range(20):
        log, truth = simulate_case(check, seed)
        traj = navigate(log, "eskf", causal=True)
        assert truth.vel_w_mps is not None
        assert traj.vel_std_mps is not None
        moving = np.flatnonzero(np.linalg.norm(truth.vel_w_mps, axis=1) > 0.0)
        ends = [*moving[np.flatnonzero(np.diff(moving) > 1)], moving[-1]]
        for k in ends:
            err = traj.vel_w_mps[k] - truth.vel_w_mps[k]
            nees.append(float(np.sum((err / traj.vel_std_mps[k]) ** 2)))
    assert len(nees) == 60
    assert np.percentile(nees, 90) <= 1.5 * 6.25, np.round(nees, 1)


def test_a_warming_accelerometer_does_not_end_gravity_aiding() -> None:
    """The rejection's reference follows the vertical accelerometer bias (``hover_tau_s``).

    600 s never-resting flight, MEMS errors plus a body-z accel drift of 6e-4 m/s^2/s (0.36 m/s^2 at
    the end: the 1 h MEMS flight's drift, 1e-4 m/s^2/s, reaches that in an hour, and there the
    fixed reference let 6 of 20 seeds diverge to 33-81 deg). Allowed tilt RMSE 2 deg: 1.5 x the
    MEMS 600 s check's p90 (1.32 deg). Measured on seeds 0-3: 0.69-1.31 deg; with the fixed
    reference 5.7-9.1 deg, as gravity aiding stops once |f| leaves the window (asserted > 4)."""
    mems = SensorErrors()
    warming = replace(mems, accel=replace(mems.accel, drift_per_s=(0.0, 0.0, 6e-4)))
    fixed = NavSettings(eskf=replace(EskfSettings(), hover_tau_s=np.inf))
    for seed in range(4):
        log, truth = simulate_case(long_flight_check(600.0), seed, warming)
        following = tilt_rmse_deg(np.asarray(navigate(log, "eskf").euler_rad), truth)
        stale = tilt_rmse_deg(np.asarray(navigate(log, "eskf", fixed).euler_rad), truth)
        assert following <= 2.0, (seed, following)
        assert stale > 4.0, (seed, stale)


def _up_b(euler_rad: np.ndarray) -> np.ndarray:
    """The world's up in the body frame, rot_wb^T e_z (rot_wb = Rz(yaw) Ry(pitch) Rx(roll))."""
    return np.asarray(Rotation.from_euler("ZYX", euler_rad[:, ::-1]).inv().apply([0.0, 0.0, 1.0]))


def test_an_unaided_wrong_tilt_does_not_move_the_reference_away() -> None:
    """The reference reads the vertical through the estimated attitude, so it follows only aided
    blocks: a tilt error phi reads (g + b) cos(phi), and following it while aiding is off would
    move the window away from |f| for good (review of the first version: a 15 deg roll error and
    120 s without gravity aiding left 0-1 gravity looks accepted in the next 280 s and a tilt RMSE
    of 9.6-21 deg over the last 200 s, seeds 0-2).

    600 s MEMS flight, causal, in three chunks: to 200 s; 200-320 s with a 15 deg roll error put
    into the state (its variance added) and gravity aiding off; then on again. Allowed over
    the last 200 s: tilt RMSE 3 deg (the fixed reference gives 1.2-2.5 deg here), and at least 100
    gravity looks accepted after the outage (fixed: 181-4427)."""
    roll_rad = np.radians(15.0)
    for seed in range(3):
        log, truth = simulate_case(long_flight_check(600.0), seed)
        assert truth.euler_rad is not None
        t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2
        calib = calibrate(log, (0.0, 2.5))
        rest = (t < 2.5).astype(np.int8)
        k1, k2 = np.searchsorted(t, 200.0), np.searchsorted(t, 320.0)
        s = EskfSettings()
        first = eskf_filter(t[:k1], gyro[:k1], accel[:k1], rest[:k1], calib, s)
        nom, cov = first.state.nom.copy(), first.state.cov.copy()
        w, x, y, z = nom[N_QUAT : N_QUAT + 4]
        rot = Rotation.from_quat([x, y, z, w]) * Rotation.from_rotvec([roll_rad, 0.0, 0.0])
        x, y, z, w = rot.as_quat()
        nom[N_QUAT : N_QUAT + 4] = (w, x, y, z)
        cov[C_P][X_ATT : X_ATT + 2, X_ATT : X_ATT + 2] += np.eye(2) * roll_rad**2
        off = replace(s, motion_gravity=False)
        chunk = slice(k1, k2)
        seeded = EskfState(nom, cov)
        outage = eskf_filter(t[chunk], gyro[chunk], accel[chunk], rest[chunk], calib, off, state=seeded)
        accepted_before = outage.state.nom[N_GRAV_ACCEPTED]
        after = eskf_filter(t[k2:], gyro[k2:], accel[k2:], rest[k2:], calib, s, state=outage.state)
        last = t[k2:] > 400.0
        cos = np.einsum("ij,ij->i", _up_b(after.euler_rad[last]), _up_b(truth.euler_rad[k2:][last]))
        tilt_deg = float(np.degrees(np.sqrt(np.mean(np.arccos(np.clip(cos, -1.0, 1.0)) ** 2))))
        assert tilt_deg <= 3.0, (seed, tilt_deg)
        assert after.state.nom[N_GRAV_ACCEPTED] - accepted_before >= 100, seed


def test_the_paper_filters_gravity_aiding_in_motion_bounds_a_flight_that_never_rests() -> None:
    """``GyroKfSettings.motion_gravity`` (opt-in): the 600 s never-resting flight, MEMS errors,
    seeds 0-3. Without it kf-zvc's tilt drifts with the gyro bias (measured 7.3-15.6 deg RMSE);
    with it 2.5-3.6 deg (imufusion's AHRS on the 20 seeds: 6.01 median). Allowed: 4.5 deg and at
    most half the unaided figure on every seed (the MEMS accelerometer's drift, which these
    filters do not model, goes into the tilt: 0.1 m/s^2 is 0.6 deg)."""
    check = long_flight_check(600.0)
    aided = replace(NavSettings(), gyro_kf=replace(NavSettings().gyro_kf, motion_gravity=True))
    for seed in range(4):
        log, truth = simulate_case(check, seed)
        with_looks = navigate(log, "kf-zvc", aided)
        free = check.score(navigate(log, "kf-zvc"), truth)
        score = check.score(with_looks, truth)
        assert score <= 4.5, (seed, score)
        assert score <= 0.5 * free, (seed, score, free)
        assert with_looks.meta["motion_gravity"]["accepted"] > 10_000
