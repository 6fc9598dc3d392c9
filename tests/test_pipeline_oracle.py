"""The fused pipeline and the Navigator against the staged numpy/scipy oracle, over the settings space.

Tolerance 1e-9 (m, m/s, rad): the two compute the same sums in a different order (running sums
and series against cumulative sums and scipy rotations), so they agree to round-off (~1e-12 over
these few-thousand-sample logs); 1e-9 leaves room for that and still fails on any real change of
a rule (a wrong sample, window or sign moves the outputs by more than the sensor noise, 1e-3).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fastlogs import rest_motion_log
from imunav.calibrate import calibrate
from imunav.kalman import GyroKfSettings
from imunav.methods import METHODS
from imunav.pipeline import navigate
from imunav.presets import PRESETS
from imunav.records import ImuLog
from imunav.settings import NavSettings
from imunav.stationary import DETECTORS, StationarySettings, steps_from_median
from imunav.streaming import NavChunk, Navigator
from imunav.zvc import ZvcSettings
from oracles.staged import OracleResult, navigate_oracle

ATOL = 1e-9
#: The methods of the fused loop (the error-state filter has its own oracle: tests/test_eskf.py).
PAPER_METHODS = sorted(m for m, spec in METHODS.items() if not spec.eskf)
LOGS = {
    "500Hz": lambda: rest_motion_log(9_000, 500.0, seed=1),
    "200Hz-jitter": lambda: rest_motion_log(4_000, 200.0, seed=2, jitter=0.2),
    "100Hz": lambda: rest_motion_log(2_500, 100.0, seed=3),
}
_CACHE: dict[str, ImuLog] = {}


def _log(name: str) -> ImuLog:
    if name not in _CACHE:
        _CACHE[name] = LOGS[name]()
    return _CACHE[name]


def _compare(got: object, want: OracleResult) -> None:
    np.testing.assert_array_equal(got.stationary, want.stationary)  # type: ignore[attr-defined]
    for field in ("pos_w_m", "vel_w_mps", "euler_rad", "gyro_bias_b_radps"):
        np.testing.assert_allclose(
            getattr(got, field), getattr(want, field), rtol=0, atol=ATOL, err_msg=field
        )
    if want.accel_bias_w_mps2 is not None:
        np.testing.assert_allclose(got.accel_bias_w_mps2, want.accel_bias_w_mps2, rtol=0, atol=ATOL)  # type: ignore[attr-defined]


@st.composite
def nav_settings(draw: st.DrawFn) -> NavSettings:
    base = draw(st.sampled_from(sorted(PRESETS)))
    s = PRESETS[base]
    stationary = replace(
        s.stationary,
        detector=draw(st.sampled_from(DETECTORS)),
        std_factor=draw(st.sampled_from([s.stationary.std_factor, 2.0, 6.0])),
    )
    if draw(st.booleans()):  # explicit thresholds instead of the derived ones
        stationary = replace(stationary, gyro_threshold_radps=0.02, accel_threshold_mps2=0.08)
    zvc = ZvcSettings(
        mode=draw(st.sampled_from(["zupt", "literal"])),
        detrend=draw(st.booleans()),
        max_detrend_s=draw(st.sampled_from([20.0, 1.5, math.inf])),
        pose_accel_bias=draw(st.booleans()),
    )
    gyro_kf = GyroKfSettings(
        tilt_source=draw(st.sampled_from(["gravity", "hold"])),
        motion_gravity=draw(st.booleans()),
        accel_rejection_mps2=draw(st.sampled_from([0.1, 3.0])),  # (3: most moving samples pass)
        hover_tau_s=draw(st.sampled_from([60.0, 0.05])),
    )
    return replace(s, stationary=stationary, zvc=zvc, gyro_kf=gyro_kf)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(sorted(LOGS)),
    method=st.sampled_from(PAPER_METHODS),
    s=nav_settings(),
    causal=st.booleans(),
    given_calibration=st.booleans(),
)
def test_navigate_equals_the_staged_oracle(
    name: str, method: str, s: NavSettings, causal: bool, given_calibration: bool
) -> None:
    log = _log(name)
    calib = calibrate(log, None, s.static) if given_calibration else None
    want = navigate_oracle(log, method, s, causal=causal, calibration=calib)
    got = navigate(log, method, s, causal=causal, calibration=calib)
    _compare(got, want)


@pytest.mark.parametrize("name", sorted(LOGS))
@pytest.mark.parametrize("method", ["kf-zvc", "raw"])
def test_given_static_period_equals_the_oracle(name: str, method: str) -> None:
    log = _log(name)
    static = (float(log.t_s[10]), float(log.t_s[0]) + 2.0)
    _compare(navigate(log, method, static=static), navigate_oracle(log, method, static=static))


def _stream(nav: Navigator, log: ImuLog, seed: int) -> NavChunk:
    rng = np.random.default_rng(seed)
    chunks, lo = [], 0
    while lo < len(log):
        hi = min(len(log), lo + int(rng.integers(1, 700)))
        chunks.append(nav.update_many(log.t_s[lo:hi], log.gyro_b_radps[lo:hi], log.accel_b_mps2[lo:hi]))
        lo = hi
    return NavChunk(*(np.concatenate(parts) for parts in zip(*chunks, strict=True)))


@pytest.mark.parametrize(
    ("method", "mode", "motion"),
    [(m, mode, False) for m in PAPER_METHODS for mode in ("zupt", "literal")]
    + [("kf-zvc", "zupt", True), ("kf", "zupt", True)],
)
def test_navigator_equals_the_causal_oracle(method: str, mode: str, motion: bool) -> None:
    """The Navigator against the oracle directly (not only against navigate(causal=True));
    ``motion``: with the gyro filters' gravity aiding in motion (a wide window, so it acts)."""
    log = _log("200Hz-jitter")
    gyro_kf = GyroKfSettings(motion_gravity=motion, accel_rejection_mps2=3.0)
    s = replace(NavSettings(), zvc=ZvcSettings(mode=mode), gyro_kf=gyro_kf)  # type: ignore[arg-type]
    nav = Navigator(method, s)
    out = _stream(nav, log, 7)
    n_uncal = int((~out.calibrated).sum())
    assert 0 < n_uncal < len(log) // 2
    back = nav.backfill()
    assert back is not None
    assert nav.calibration is not None
    want = navigate_oracle(log, method, s, causal=True, calibration=nav.calibration)
    np.testing.assert_array_equal(
        np.concatenate((back.stationary, out.stationary[n_uncal:])), want.stationary
    )
    for field in ("pos_w_m", "vel_w_mps", "euler_rad"):
        got = np.concatenate((getattr(back, field), getattr(out, field)[n_uncal:]))
        np.testing.assert_allclose(got, getattr(want, field), rtol=0, atol=ATOL, err_msg=field)
    # the Navigator reports the gravity looks it took in motion, as the batch meta does
    batch = navigate(log, method, s, causal=True, calibration=nav.calibration)
    assert nav.motion_gravity == batch.meta.get("motion_gravity")
    if motion:
        assert nav.motion_gravity is not None
        assert nav.motion_gravity["accepted"] > 0


def test_chunks_equal_one_call_bit_for_bit() -> None:
    log = rest_motion_log(40_000, seed=2, jitter=0.2)
    whole = navigate(log, "kf-zvc", causal=True)
    nav = Navigator("kf-zvc")
    out = _stream(nav, log, 3)
    n_uncal = int((~out.calibrated).sum())
    back = nav.backfill()
    assert back is not None
    for field in ("pos_w_m", "vel_w_mps", "euler_rad", "stationary"):
        got = np.concatenate((getattr(back, field), getattr(out, field)[n_uncal:]))
        np.testing.assert_array_equal(got, getattr(whole, field), err_msg=field)


def test_intermediates_are_what_the_filters_integrated() -> None:
    """Fig. 3-4's signals come from the run itself: zero gyro rate at rest once the bias is learnt."""
    log = _log("500Hz")
    traj = navigate(log, "kf-zvc", intermediates=True)
    assert traj.compensated_rate_b_radps is not None
    assert traj.compensated_accel_w_mps2 is not None
    rest = traj.stationary
    # at rest the compensated rate is the gyro noise (0.002 rad/s per sample) around zero
    assert np.abs(traj.compensated_rate_b_radps[rest].mean(axis=0)).max() < 1e-3
    moving_rms = np.sqrt(np.mean(traj.compensated_rate_b_radps[~rest] ** 2))
    assert moving_rms > 0.05
    assert navigate(log, "kf-zvc").compensated_rate_b_radps is None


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


def test_the_foot_preset_is_covered() -> None:
    """The settings strategy reaches every preset (the foot preset's short windows included)."""
    assert set(PRESETS) >= {"quad", "foot"}
    assert PRESETS["foot"].stationary != StationarySettings()
