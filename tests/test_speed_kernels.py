"""The fused kernels of imunav.fastpath against the staged numpy/scipy stages they replace."""

from __future__ import annotations

import numpy as np
import pytest

from fastlogs import rest_motion_log
from imunav import fastpath
from imunav.calibrate import calibrate
from imunav.frames import level_from_specific_force
from imunav.kalman import accel_filter, gyro_filter
from imunav.methods import get_method
from imunav.pipeline import NavSettings, navigate, navigate_staged
from imunav.records import ImuLog
from imunav.stationary import (
    StationarySettings,
    detect_stationary,
    rolling_mean_var,
    stationary_runs,
    steps_from_median,
    thresholds,
)
from imunav.strapdown import world_acceleration
from imunav.zvc import ZvcSettings

LOGS = {
    "1kHz": lambda: rest_motion_log(40_000, seed=1),
    "1kHz-jitter": lambda: rest_motion_log(40_000, seed=2, jitter=0.2),
    "100Hz": lambda: rest_motion_log(6_000, 100.0, seed=3),
}


@pytest.mark.parametrize("big", [False, True])
def test_world_acceleration_kernel_matches_scipy(big: bool) -> None:
    rng = np.random.default_rng(4)
    n = 5000
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, n))
    euler = rng.uniform(-np.pi, np.pi, (n, 3)) * np.array([1.0, 0.45, 1.0])
    rate = rng.normal(0.0, 300.0 if big else 1.0, (n, 3))  # big: the exact (non-series) branch
    accel = rng.normal(0.0, 10.0, (n, 3))
    want = world_acceleration(t, euler, rate, accel, 9.81)
    got = np.empty((n, 3))
    fastpath.world_acceleration_kernel(t, euler, rate, accel, 9.81, got)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * 10)


def test_level_kernel_matches_numpy() -> None:
    f = np.random.default_rng(5).normal(0.0, 5.0, (1000, 3))
    want = level_from_specific_force(f)
    got = np.array([fastpath.level_roll_pitch(*row) for row in f])
    np.testing.assert_allclose(got, want[:, :2], rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", list(LOGS))
def test_detector_kernel_equals_detect_stationary(name: str) -> None:
    log = LOGS[name]()
    calib = calibrate(log)
    s = NavSettings()
    t = log.t_s
    w = fastpath.window_samples(t, s.stationary.window_s)
    min_len = max(1, round(s.stationary.min_stationary_s / float(np.median(np.diff(t)))))
    st = fastpath.make_state(
        calib, s, window=w, min_len=min_len, cal_hi=0, use_updates=True, zero_velocity=True
    )
    raw = np.empty(t.size, dtype=bool)
    fastpath.detect_kernel(log.gyro_b_radps, log.accel_b_mps2, st, raw)
    # trailing test of Alg. 1 from rolling_mean_var, as detect_stationary computes it
    sig = np.empty((t.size, 7))
    sig[:, :3] = log.gyro_b_radps - calib.gyro_bias_b_radps
    sig[:, 3:6] = log.accel_b_mps2 - calib.accel_mean_b_mps2
    sig[:, 6] = np.linalg.norm(log.accel_b_mps2, axis=1) - calib.gravity_mps2
    mean, var = rolling_mean_var(sig, w)
    th = thresholds(calib, s.stationary)
    std = np.sqrt(var)
    want = np.all(std[:, :3] < th.gyro_std_radps, axis=1) & np.all(std[:, 3:6] < th.accel_std_mps2, axis=1)
    want &= np.all(np.abs(mean[:, :3]) < th.gyro_mean_radps, axis=1) & (
        np.abs(mean[:, 6]) < th.accel_norm_mps2
    )
    np.testing.assert_array_equal(raw, want)
    assert 0.2 < raw.mean() < 0.8  # the log has both
    # the offline mask
    centred = np.empty(t.size, dtype=bool)
    fastpath.centre_mask_kernel(raw, w, min_len, 0, centred)
    np.testing.assert_array_equal(centred, detect_stationary(t, log.gyro_b_radps, log.accel_b_mps2, calib))


@pytest.mark.parametrize(
    "t",
    [
        np.arange(100_000) * 1e-3,
        np.arange(50_000) * 0.01 + 1e4,
        np.cumsum(np.random.default_rng(6).uniform(0.5e-3, 1.5e-3, 100_000)),
        np.cumsum(np.random.default_rng(7).exponential(1e-3, 20_000)),
        np.arange(100) * 0.002,
    ],
)
@pytest.mark.parametrize("window_s", [0.3, 0.2, 0.0015, 0.5])
def test_steps_from_median_is_the_rounded_median(t: np.ndarray, window_s: float) -> None:
    want = round(window_s / float(np.median(np.diff(t))))
    assert steps_from_median(t, lambda dt: round(window_s / dt)) == want


@pytest.mark.parametrize("name", list(LOGS))
@pytest.mark.parametrize("method", ["kf-zvc", "kf"])
def test_fused_navigate_equals_the_staged_pipeline(name: str, method: str) -> None:
    """Regression: the fused offline path gives the staged pipeline's numbers (1e-9)."""
    log = LOGS[name]()
    fast = navigate(log, method)
    ref = navigate_staged(log, method)
    np.testing.assert_array_equal(fast.stationary, ref.stationary)
    for field in ("pos_w_m", "vel_w_mps", "euler_rad", "gyro_bias_b_radps", "accel_bias_w_mps2"):
        np.testing.assert_allclose(
            getattr(fast, field), getattr(ref, field), rtol=0, atol=1e-9, err_msg=field
        )
    assert fast.path_length_m > 1.0


@pytest.mark.parametrize(
    "settings",
    [
        NavSettings(zvc=ZvcSettings(detrend=False)),
        NavSettings(stationary=StationarySettings(detector="std")),
    ],
)
def test_fused_navigate_equals_the_staged_pipeline_for_other_settings(settings: NavSettings) -> None:
    log = LOGS["1kHz"]()
    fast = navigate(log, settings=settings)
    ref = navigate_staged(log, settings=settings)
    np.testing.assert_array_equal(fast.stationary, ref.stationary)
    np.testing.assert_allclose(fast.pos_w_m, ref.pos_w_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fast.euler_rad, ref.euler_rad, rtol=0, atol=1e-9)


def _causal_oracle(log: ImuLog, method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The causal rules of imunav.fastpath written with the staged numpy/scipy functions."""
    s = NavSettings()
    m = get_method(method)
    calib = calibrate(log)
    t, gyro, accel = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    cal_hi = int(np.searchsorted(t, calib.stop_s, side="right"))
    dt = float(np.median(np.diff(t[:cal_hi])))
    w = max(2, round(s.stationary.window_s / dt))
    min_len = max(1, round(s.stationary.min_stationary_s / dt))
    sig = np.empty((t.size, 7))
    sig[:, :3] = gyro - calib.gyro_bias_b_radps
    sig[:, 3:6] = accel - calib.accel_mean_b_mps2
    sig[:, 6] = np.linalg.norm(accel, axis=1) - calib.gravity_mps2
    mean, var = rolling_mean_var(sig, w)
    th = thresholds(calib, s.stationary)
    std = np.sqrt(var)
    raw = np.all(std[:, :3] < th.gyro_std_radps, axis=1) & np.all(std[:, 3:6] < th.accel_std_mps2, axis=1)
    raw &= np.all(np.abs(mean[:, :3]) < th.gyro_mean_radps, axis=1) & (
        np.abs(mean[:, 6]) < th.accel_norm_mps2
    )
    still = np.zeros(t.size, dtype=bool)
    run = 0
    for k in range(t.size):
        rest = k < cal_hi or raw[k]
        run = run + 1 if rest else 0
        still[k] = k < cal_hi or (raw[k] and run >= min_len)
    rate = gyro - calib.gyro_bias_b_radps
    run_mean = np.zeros((t.size, 3))  # the specific force's mean over the stationary run so far
    for a, b in stationary_runs(still):
        run_mean[a:b] = np.cumsum(accel[a:b], axis=0) / np.arange(1, b - a + 1)[:, None]
    tilt = level_from_specific_force(run_mean)[:, :2]
    euler, gbias, _ = gyro_filter(t, rate, tilt, still, calib, s.gyro_kf, use_updates=m.zvc)
    acc_w = world_acceleration(t, euler, rate - gbias, accel, calib.gravity_mps2)
    pos, vel, _ab, _ = accel_filter(t, acc_w, still, calib, s.accel_kf, use_updates=m.zvc)
    if m.zvc:
        vel = vel.copy()
        vel[still] = 0.0
    return still, euler, pos, vel


@pytest.mark.parametrize("name", list(LOGS))
@pytest.mark.parametrize("method", ["kf-zvc", "kf"])
def test_fused_causal_navigate_equals_its_stage_wise_oracle(name: str, method: str) -> None:
    log = LOGS[name]()
    still, euler, pos, vel = _causal_oracle(log, method)
    got = navigate(log, method, causal=True)
    np.testing.assert_array_equal(got.stationary, still)
    np.testing.assert_allclose(got.euler_rad, euler, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.pos_w_m, pos, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got.vel_w_mps, vel, rtol=0, atol=1e-9)


def test_causal_kernel_chunks_equal_one_call_exactly() -> None:
    log = LOGS["1kHz-jitter"]()
    calib = calibrate(log)
    cal_hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    m = get_method("kf-zvc")
    outs = []
    for cuts in ([log.t_s.size], [1, 2, 4097, 4100, 12_345, 30_000, log.t_s.size]):
        st = fastpath.causal_state(log, calib, m, NavSettings(), cal_hi)
        parts = []
        lo = 0
        for hi in cuts:
            n = hi - lo
            arrays = [np.empty(n, dtype=bool)] + [np.empty((n, 3)) for _ in range(5)]
            fastpath.causal_kernel(
                st, log.t_s[lo:hi], log.gyro_b_radps[lo:hi], log.accel_b_mps2[lo:hi], *arrays
            )
            parts.append(arrays)
            lo = hi
        outs.append([np.concatenate(x) for x in zip(*parts, strict=True)])
    for a, b in zip(*outs, strict=True):
        np.testing.assert_array_equal(a, b)
