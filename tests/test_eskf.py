"""The error-state filter: kernel vs the numpy oracle, invariants, chunking, behaviour on simulations."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import imunav
from imunav.calibrate import calibrate
from imunav.drag import DragModel
from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.kalman.eskf import (
    EskfSettings,
    eskf_filter,
    eskf_smooth,
    gravity_of,
    initial_state,
    settings_from_calibration,
    settings_from_kalibr,
)
from imunav.kalman.eskf_kernels import C_P, N_BA, N_HOVER_DEV_MPS2, N_QUAT, X_BA
from imunav.records import ASSUMED_CALIBRATION_SAMPLES, Calibration
from imunav.sim.errors import TriadErrors
from oracles.eskf_reference import eskf_reference

G = 9.8


def _calib(rng: np.random.Generator) -> Calibration:
    return Calibration(
        start_s=0.0,
        stop_s=1.0,
        n_samples=int(rng.integers(50, 500)),
        gyro_bias_b_radps=rng.normal(0, 0.01, 3),
        gyro_var_b=rng.uniform(1e-7, 1e-4, 3),
        accel_mean_b_mps2=np.array([0.0, 0.0, G]),
        accel_var_b=rng.uniform(1e-5, 1e-2, 3),
        gravity_mps2=G,
        euler0_rad=np.array([rng.normal(0, 0.2), rng.normal(0, 0.2), 0.0]),
    )


def _random_log(seed: int, n: int, motion: float, p_switch: float) -> tuple:
    """Random readings (motion scales rates and accelerations; 0: a noisy rest) and Markov rest codes
    (0 moving, 1 still, 2 turning in place)."""
    rng = np.random.default_rng(seed)
    calib = _calib(rng)
    dt = 1.0 / rng.choice([100.0, 200.0, 400.0])
    t = np.cumsum(dt * (1.0 + 0.3 * rng.uniform(-1, 1, n)))
    rot0 = Rotation.from_euler("ZYX", calib.euler0_rad[::-1])
    gyro = calib.gyro_bias_b_radps + rng.normal(0, 1e-3 + motion, (n, 3))
    accel = rot0.inv().apply([0.0, 0.0, G]) + rng.normal(0, 0.01 + 2.0 * motion, (n, 3))
    rest = np.empty(n, dtype=np.int8)
    state = int(rng.integers(3))
    for k in range(n):
        if rng.uniform() < p_switch:
            state = int(rng.integers(3))
        rest[k] = state
    return calib, t, gyro, accel, rest


#: A rotor-drag model with every part non-trivial (tilted rotor frame, lever arm on every axis).
_DRAG = DragModel(
    drag_per_s=np.array([0.2, 0.12]),
    rotor_axes_b=Rotation.from_rotvec([0.1, 0.3, -0.2]).as_matrix(),
    lever_arm_b_m=np.array([0.02, -0.03, 0.1]),
    drag_std_mps2=0.1,
)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(2, 250),
    motion=st.sampled_from([0.0, 0.01, 0.5]),
    p_switch=st.floats(0.0, 0.1),
    cov_period_s=st.sampled_from([0.0, 0.01, 0.037]),
    hold=st.booleans(),
    motion_gravity=st.booleans(),
    zero_rate=st.booleans(),
    force_after_s=st.sampled_from([0.0, 0.2, np.inf]),
    still_test=st.booleans(),
    gyro_scale_std=st.sampled_from([0.0, 0.01]),
    flight=st.sampled_from(["off", "drag", "vertical", "drag+vertical"]),
    ground_switch_s=st.sampled_from([0.02, 0.1]),
    as_bool=st.booleans(),
    hover_tau_s=st.sampled_from([60.0, 0.05, np.inf]),
    hover_tilt_std_rad=st.sampled_from([0.05, 0.001, 1.0]),
)
def test_kernel_matches_numpy_oracle(
    seed: int,
    n: int,
    motion: float,
    p_switch: float,
    cov_period_s: float,
    hold: bool,
    motion_gravity: bool,
    zero_rate: bool,
    force_after_s: float,
    still_test: bool,
    gyro_scale_std: float,
    flight: str,
    ground_switch_s: float,
    as_bool: bool,
    hover_tau_s: float,
    hover_tilt_std_rad: float,
) -> None:
    calib, t, gyro, accel, rest = _random_log(seed, n, motion, p_switch)
    if as_bool:  # a bool mask (the API before the turn codes): True is CAND_STILL
        rest = rest > 0
    s = EskfSettings(
        still_test=still_test,
        gyro_scale_std=gyro_scale_std,
        cov_period_s=cov_period_s,
        position_hold=hold,
        motion_gravity=motion_gravity,
        zero_rate=zero_rate,
        rest_force_after_s=force_after_s,
        accel_rejection_mps2=0.5,
        drag=_DRAG if "drag" in flight else None,
        vertical_prior_mps=0.3 if "vertical" in flight else None,
        ground_switch_s=ground_switch_s,
        hover_tau_s=hover_tau_s,  # 0.05 s: the reference moves by the block within 250 samples
        hover_tilt_std_rad=hover_tilt_std_rad,  # 0.001: it never follows; 1.0: it always does
    )
    ref = eskf_reference(
        t, gyro, accel, rest, initial_state(calib, s), s, gravity_of(calib, s), calib.gravity_mps2
    )
    out = eskf_filter(t, gyro, accel, rest, calib, s)
    rot = Rotation.from_euler("ZYX", out.euler_rad[:, ::-1]).as_matrix()
    # tolerance: rounding of different but equivalent operation orders over <= 250 samples
    tol = {"rtol": 1e-9, "atol": 1e-9}
    np.testing.assert_array_equal(out.rest_flag, ref["flag"])
    np.testing.assert_allclose(out.pos_w_m, ref["pos"], **tol)
    np.testing.assert_allclose(out.vel_w_mps, ref["vel"], **tol)
    np.testing.assert_allclose(rot, ref["rot"], **tol)
    np.testing.assert_allclose(out.gyro_bias_b_radps, ref["bg"], **tol)
    np.testing.assert_allclose(out.accel_bias_b_mps2, ref["ba"], **tol)
    np.testing.assert_allclose(out.pos_std_m, ref["pos_std"], **tol)
    np.testing.assert_allclose(out.vel_std_mps, ref["vel_std"], **tol)
    np.testing.assert_allclose(out.state.cov[C_P], ref["P"][-1], rtol=1e-8, atol=1e-15)
    c = out.state.counters()
    got = [c[k] for k in ("rest_accepted", "rest_rejected", "rest_forced", "aux_rejected")]
    got += [
        c["motion_gravity_accepted"],
        c["motion_gravity_rejected"],
        c["still_rejected"],
        c["turn_accepted"],
    ]
    np.testing.assert_array_equal(got, ref["counts"])
    keys = ("takeoffs", "landings", "drag_accepted", "drag_rejected", "vertical_prior_updates")
    np.testing.assert_array_equal([c[k] for k in keys], ref["flight"])
    np.testing.assert_allclose(out.state.nom[N_HOVER_DEV_MPS2], ref["hover_dev_mps2"], rtol=1e-9, atol=1e-12)
    # invariants: P symmetric positive semi-definite, unit quaternion
    P = out.state.cov[C_P]
    np.testing.assert_array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > -1e-12 * np.abs(P).max()
    assert abs(np.linalg.norm(out.state.nom[N_QUAT : N_QUAT + 4]) - 1.0) < 1e-12


def test_chunked_equals_one_call() -> None:
    calib, t, gyro, accel, rest = _random_log(7, 3000, 0.01, 0.01)
    s = EskfSettings(cov_period_s=0.03, position_hold=True, motion_gravity=True)
    whole = eskf_filter(t, gyro, accel, rest, calib, s)
    state = None
    parts = []
    for lo, hi in ((0, 1), (1, 17), (17, 1500), (1500, 1501), (1501, 3000)):
        part = eskf_filter(t[lo:hi], gyro[lo:hi], accel[lo:hi], rest[lo:hi], calib, s, state=state)
        state = part.state
        parts.append(part)
    for i, name in enumerate(whole._fields[:-1]):
        np.testing.assert_array_equal(
            np.concatenate([p[i] for p in parts]), getattr(whole, name), err_msg=name
        )
    np.testing.assert_array_equal(state.nom if state else None, whole.state.nom)
    np.testing.assert_array_equal(state.cov if state else None, whole.state.cov)


def test_settings_from_calibration_and_kalibr() -> None:
    log, _truth = imunav.simulate("paper-static", seed=3)
    calib = calibrate(log)
    s = settings_from_calibration(calib)
    # the simulator's noise is 0.002 rad/s and 0.02 m/s^2 per sample at 100 Hz -> density / sqrt(100)
    assert s.gyro_noise_radps_per_sqrt_hz == pytest.approx(0.0002, rel=0.1)
    assert s.accel_noise_mps2_per_sqrt_hz == pytest.approx(0.002, rel=0.1)
    kalibr = {
        "gyroscope_noise_density": 1.7e-4,
        "gyroscope_random_walk": 2e-5,
        "accelerometer_noise_density": 2e-3,
        "accelerometer_random_walk": 3e-3,
        "rostopic": "/imu0",
    }
    k = settings_from_kalibr(kalibr)
    assert (k.gyro_noise_radps_per_sqrt_hz, k.accel_bias_rw_mps2_per_sqrt_s) == (1.7e-4, 3e-3)
    with pytest.raises(SettingsError, match="accelerometer_random_walk"):
        settings_from_kalibr({key: v for key, v in kalibr.items() if key != "accelerometer_random_walk"})
    with pytest.raises(SettingsError, match="zupt_std_mps"):
        EskfSettings(zupt_std_mps=0.0)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(SettingsError, match="hover_tau_s"):
            EskfSettings(hover_tau_s=bad)
    assert EskfSettings(hover_tau_s=np.inf).hover_tau_s == np.inf  # inf: the fixed reference
    for bad in (0.0, np.inf, float("nan")):
        with pytest.raises(SettingsError, match="hover_tilt_std_rad"):
            EskfSettings(hover_tilt_std_rad=bad)


def _run_sim(name: str, seed: int, s: EskfSettings | None = None, **kwargs: object) -> tuple:
    log, truth = imunav.simulate(name, seed=seed, **kwargs)
    calib = calibrate(log)
    s = settings_from_calibration(calib, s if s is not None else EskfSettings())
    rest = np.asarray(truth.meta["stationary"])
    return log, truth, calib, s, rest


def test_static_log_bias_converges_and_position_stays() -> None:
    # constant bias + isotropic white noise (the paper's model with the filter's isotropic noise;
    # the filter's bias walk is made tiny): the estimate converges to the truth
    errors = imunav.SensorErrors(
        gyro=TriadErrors(bias=(0.0003, -0.0003, 0.00045), noise_std=(0.002, 0.002, 0.002)),
        accel=TriadErrors(bias_sigma=(0.04, 0.04, 0.04), noise_std=(0.02, 0.02, 0.02)),
        mounting_max_rad=0.0,
    )
    base = EskfSettings(gyro_bias_rw_radps_per_sqrt_s=1e-7)
    log, truth, calib, s, rest = _run_sim("hover-still", 2, base, errors=errors, duration_s=20.0)
    out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
    err = np.abs(out.gyro_bias_b_radps[-1] - truth.gyro_bias_b_radps[-1])
    std = np.sqrt(np.diag(out.state.cov[C_P])[9:12])
    # the best estimate of a constant bias from these readings, their mean, has std 0.002 / sqrt(n)
    best = 0.002 / np.sqrt(log.t_s.size)
    assert np.all(err < 3.0 * best), (err, best)
    # the filter's own std is ~best / sqrt(2): the same gyro noise is the attitude's process noise and
    # the zero-rate update's measurement noise, and the gravity update counts it once more (known)
    assert np.all((std > 0.5 * best) & (std < 1.2 * best)), (std, best)
    assert np.abs(out.pos_w_m).max() < 0.003  # "a few mm"
    assert out.state.counters()["rest_rejected"] == 0


def test_roll_from_rest_final_roll_error() -> None:
    errs, errs_level = [], []
    for seed in range(5):
        log, truth, calib, s, rest = _run_sim("roll", seed, roll_deg=45.0)
        out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
        errs.append(abs(np.degrees(out.euler_rad[-1, 0] - truth.euler_rad[-1, 0])))
        errs_level.append(abs(np.degrees(calib.euler0_rad[0] - truth.euler_rad[0, 0])))
    # target 0.05 deg (issue 9); 10 seeds in bench/eskf.py: median 0.047 deg, p90 0.10 deg with the
    # MEMS model, whose accelerometer misalignment (0.1 deg) and scale errors (0.2 %) alone tilt the
    # gravity reference by ~0.05 deg
    assert np.median(errs) < 0.08, errs
    # levelling hides the accelerometer bias in the tilt (~0.2 deg); rolling makes it observable
    assert np.median(errs) < 0.5 * np.median(errs_level), (errs, errs_level)


def test_standard_gravity_reads_the_bias_along_the_static_vertical() -> None:
    """Accelerometer bias N(0, 0.04 m/s^2) per axis and white noise, nothing else; a 45 deg roll.
    With g from the static |f| (``gravity_mps2=None``) the bias along the static vertical hides in
    g, and after the roll the two rests disagree by b_u (1 - cos 45 deg) that the filter can only
    share between tilt and bias. With standard gravity (the default, and the simulator's) |f| - g
    reads b_u. Measured over 20 seeds (``acceptance --checks roll`` with these errors): median
    0.059 deg against 0.012; the floor of this model (noise and biases known to their priors,
    :mod:`imunav.report.bound`) is 0.008 deg. Here 6 seeds: the median at most 0.03 deg and at most
    half the one with g from the static period."""
    errors = imunav.SensorErrors(
        gyro=TriadErrors(noise_std=(0.002, 0.002, 0.002)),
        accel=TriadErrors(bias_sigma=(0.04, 0.04, 0.04), noise_std=(0.02, 0.02, 0.02)),
        mounting_max_rad=0.0,
    )
    errs: dict[float | None, list[float]] = {None: [], EskfSettings().gravity_mps2: []}
    for seed, g in itertools.product(range(6), errs):
        log, truth, calib, s, rest = _run_sim("roll", seed, EskfSettings(gravity_mps2=g), errors=errors)
        out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
        errs[g].append(abs(np.degrees(out.euler_rad[-1, 0] - truth.euler_rad[-1, 0])))
    median = {g: float(np.median(e)) for g, e in errs.items()}
    assert median[EskfSettings().gravity_mps2] < 0.03, errs
    assert median[EskfSettings().gravity_mps2] < 0.5 * median[None], errs


def test_initial_bias_along_the_static_vertical_is_one_scalar_kalman_update() -> None:
    """A tilted static period reading |mean f| = 9.80665 + 0.03 m/s^2: the bias along its vertical
    u starts at k r, r = 0.03, k = s_b^2 / (s_b^2 + s_g^2 + var/n); its variance along u is
    (1 - k) s_b^2 and across u stays s_b^2 (to rounding); with g from the static period (None),
    and for an assumed calibration (``--no-static``: 2 samples, nothing read), nothing changes."""
    up_b = np.array([0.3, -0.2, 0.93])
    up_b /= np.linalg.norm(up_b)
    std_g = STANDARD_GRAVITY_MPS2
    calib = Calibration(
        start_s=0.0,
        stop_s=2.0,
        n_samples=400,
        gyro_bias_b_radps=np.zeros(3),
        gyro_var_b=np.full(3, 1e-6),
        accel_mean_b_mps2=(std_g + 0.03) * up_b,
        accel_var_b=np.full(3, 4e-4),
        gravity_mps2=std_g + 0.03,
        euler0_rad=np.zeros(3),
    )
    s = EskfSettings()
    k = s.accel_bias_std_mps2**2 / (s.accel_bias_std_mps2**2 + s.gravity_std_mps2**2 + 4e-4 / 400)
    st = initial_state(calib, s)
    np.testing.assert_allclose(st.nom[N_BA : N_BA + 3], k * 0.03 * up_b, rtol=1e-12)
    p_ba = st.cov[C_P, X_BA : X_BA + 3, X_BA : X_BA + 3]
    across = np.cross(up_b, [1.0, 0.0, 0.0])
    across /= np.linalg.norm(across)
    assert up_b @ p_ba @ up_b == pytest.approx((1.0 - k) * s.accel_bias_std_mps2**2, rel=1e-12)
    assert across @ p_ba @ across == pytest.approx(s.accel_bias_std_mps2**2, rel=1e-12)
    assert np.all(np.linalg.eigvalsh(p_ba) > 0.0)
    for other in (
        initial_state(calib, EskfSettings(gravity_mps2=None)),
        initial_state(replace(calib, n_samples=ASSUMED_CALIBRATION_SAMPLES), s),
    ):
        np.testing.assert_array_equal(other.nom[N_BA : N_BA + 3], 0.0)
        np.testing.assert_array_equal(
            other.cov[C_P, X_BA : X_BA + 3, X_BA : X_BA + 3], np.eye(3) * s.accel_bias_std_mps2**2
        )


def test_roll_with_the_papers_errors_meets_the_target() -> None:
    # accelerometer error = bias + noise only (the paper's model); with the true gravity magnitude
    # (standard gravity: the default, and the simulator's) the bias along gravity is no longer
    # hidden in g: 10 seeds in bench/eskf.py, median 0.015 deg
    errs = []
    for seed in range(5):
        log, truth, calib, s, rest = _run_sim(
            "roll",
            seed,
            EskfSettings(),
            errors=imunav.SensorErrors.paper(),
            roll_deg=45.0,
        )
        out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
        errs.append(abs(np.degrees(out.euler_rad[-1, 0] - truth.euler_rad[-1, 0])))
    assert np.median(errs) < 0.05, errs


def test_translation_end_error_small() -> None:
    log, truth, calib, s, rest = _run_sim("paper-translation", 1)
    out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
    path = float(np.sum(np.linalg.norm(np.diff(truth.pos_w_m, axis=0), axis=1)))
    err = float(np.linalg.norm(out.pos_w_m[-1] - truth.pos_w_m[-1]))
    assert err / path < 0.02, (err, path)
    assert out.state.counters()["rest_rejected"] == 0


def test_false_rest_in_motion_is_rejected_by_the_gate() -> None:
    log, truth, calib, s, rest = _run_sim("paper-translation", 1)
    fake = rest.copy()
    mid = (log.t_s > 3.65) & (log.t_s <= 3.85)  # 0.2 s at the peak speed (~1.4 m/s)
    assert np.all(np.linalg.norm(truth.vel_w_mps[mid], axis=1) > 1.0)
    fake[mid] = True
    gated = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, fake, calib, s)
    assert np.all(gated.rest_flag[mid] != 1)  # never accepted
    assert np.any(gated.rest_flag[mid] == 2)  # rejected, and counted
    assert gated.state.counters()["rest_rejected"] >= 3
    # the old ungated update (accept at once) zeroes the velocity mid-move
    ungated = eskf_filter(
        log.t_s,
        log.gyro_b_radps,
        log.accel_b_mps2,
        fake,
        calib,
        replace(s, rest_force_after_s=0.0, still_test=False),
    )
    end = truth.pos_w_m[-1]
    err_gated = float(np.linalg.norm(gated.pos_w_m[-1] - end))
    err_ungated = float(np.linalg.norm(ungated.pos_w_m[-1] - end))
    assert err_gated < 0.05, err_gated
    assert err_ungated > 0.2, err_ungated


def test_smoother_reduces_error_in_motion() -> None:
    log, truth, calib, s, rest = _run_sim("quad-legs", 4)
    out = eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
    sm = eskf_smooth(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
    np.testing.assert_array_equal(sm.filtered.pos_w_m, out.pos_w_m)
    e_f = np.linalg.norm(out.pos_w_m - truth.pos_w_m, axis=1)
    e_s = np.linalg.norm(sm.pos_w_m - truth.pos_w_m, axis=1)
    assert np.sqrt(np.mean(e_s**2)) < 0.7 * np.sqrt(np.mean(e_f**2)), (e_s.max(), e_f.max())
    # at the epochs the smoothed covariance is at most the filtered one
    k = sm.epoch_sample
    assert k.size > 100
    assert np.all(sm.pos_std_m[k] <= out.pos_std_m[k] * (1.0 + 1e-9))
    assert np.mean(sm.pos_std_m[k]) < 0.8 * np.mean(out.pos_std_m[k])


def test_rts_backward_matches_numpy() -> None:
    from imunav.kalman.eskf import _run, _store_capacity, params_array
    from imunav.kalman.eskf_batch import eskf_rts_backward
    from imunav.kalman.eskf_kernels import N_EPOCHS

    calib, t, gyro, accel, rest = _random_log(11, 400, 0.01, 0.02)
    s = EskfSettings(cov_period_s=0.02)
    st = initial_state(calib, s)
    _out, (ks, phi, pp, pf, dx) = _run(
        t, gyro, accel, rest, params_array(s, calib), st, _store_capacity(t, 0.02)
    )
    m = int(st.nom[N_EPOCHS]) + 1
    corr, std = np.zeros((m, 15)), np.zeros((m, 15))
    eskf_rts_backward(phi, pp, pf, dx, m, corr, std)
    # textbook RTS in matrix form; rtol 1e-6: P_p holds variances from 1e-12 (position at the start)
    # to 1e-3, so solve() and inv() differ by ~cond * eps
    c_ref = np.zeros((m, 15))
    ps = pf[m - 1]
    std_ref = np.zeros((m, 15))
    std_ref[m - 1] = np.sqrt(np.diag(ps))
    for e in range(m - 2, -1, -1):
        C = pf[e] @ phi[e + 1].T @ np.linalg.inv(pp[e + 1])
        c_ref[e] = C @ (c_ref[e + 1] + dx[e + 1])
        ps = pf[e] + C @ (ps - pp[e + 1]) @ C.T
        std_ref[e] = np.sqrt(np.diag(ps))
    np.testing.assert_allclose(corr, c_ref, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(std, std_ref, rtol=1e-6, atol=1e-12)
    assert ks[0] == 0
    assert np.all(np.diff(ks[:m]) > 0)


def test_steady_tilted_acceleration_is_not_taken_for_rest() -> None:
    # issue 9: on a minimum-jerk move the detector (Alg. 1) flags the acceleration peaks as rest
    # (jerk 0, |f| ~ g); the velocity gate alone accepts one at 0.2 m/s because 6 s of
    # integration grew the velocity std to 0.06 m/s. The stillness test (rate = bias, specific
    # force = gravity through the current attitude, covariance-gated) rejects it. Seed 0 of the
    # acceptance harness: 33.8 % of the path without the test, 0.9 % with it.
    from imunav import NavSettings
    from imunav.report.acceptance import FLIGHT_CHECKS, simulate_case

    check = FLIGHT_CHECKS["quad-minjerk"]
    log, truth = simulate_case(check, 0)
    base = NavSettings()
    with_test = check.score(imunav.navigate(log, "eskf", base), truth)
    without = check.score(
        imunav.navigate(log, "eskf", replace(base, eskf=replace(base.eskf, still_test=False))), truth
    )
    assert without > 10.0, without  # the failure this test guards against
    # target median 0.7 %, p90 2 % of path (issue 9); the floor's median (report.bound) is 0.62 %
    assert with_test < 2.0, with_test
