"""Validity per sample (unaided_s, pos_std_m, valid) and gaps that are never integrated across."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from fastlogs import rest_motion_log
from imunav.errors import ImuNavWarning
from imunav.pipeline import navigate
from imunav.records import ImuLog
from imunav.settings import NavSettings
from imunav.streaming import Navigator
from imunav.validity import ValiditySettings, validity_kernel, validity_state


def _budget_oracle(t: np.ndarray, rested: np.ndarray, vp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The error budget of imunav.validity written out in numpy: intervals between rest samples."""
    vrw2, ba2, arw2, bg2 = vp[:4] * [3, 4, 20, 36]  # the budget's densities from its coefficients
    rested = rested | (t <= vp[4])

    def grow(tau: float) -> tuple[float, float]:
        common = vrw2 * tau**3 / 3 + ba2 * tau**4 / 4
        return common + arw2 * tau**5 / 20 + bg2 * tau**6 / 36, common

    unaided, std = np.empty(t.size), np.empty((t.size, 3))
    t0, carried, tau_prev = t[0], np.zeros(3), 0.0
    for k in range(t.size):
        if rested[k]:
            h, v = grow(tau_prev)
            carried += (h, h, v)
            t0 = t[k]
        tau_prev = t[k] - t0
        h, v = grow(tau_prev)
        unaided[k] = tau_prev
        std[k] = np.sqrt(carried + np.array([h, h, v]))
    return unaided, std


def test_validity_kernel_matches_the_numpy_budget() -> None:
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.015, 3000))
    rested = rng.random(3000) < 0.2
    vp = np.array([4e-6 / 3, 1e-4 / 4, 2e-7 / 20, 9e-6 / 36, t[49]])  # static period: 50 samples
    unaided, std = np.empty(t.size), np.empty((t.size, 3))
    validity_kernel(vp, 0, validity_state(), 0, t, rested, unaided, std)
    ref_u, ref_s = _budget_oracle(t, rested, vp)
    np.testing.assert_allclose(unaided, ref_u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(std, ref_s, rtol=1e-12, atol=0)


@pytest.mark.parametrize("method", ["kf-zvc", "kf", "raw"])
def test_unaided_time_and_valid_flag(method: str) -> None:
    log = rest_motion_log(40_000, seed=2)  # 3 s at rest, then 3 s rest / 4 s motion every 7 s
    traj = navigate(log, method, settings=NavSettings(validity=ValiditySettings(max_unaided_s=2.0)))
    assert traj.unaided_s is not None
    assert traj.valid is not None
    assert traj.pos_std_m is not None
    u = traj.unaided_s
    assert u[0] == 0.0
    if method == "kf-zvc":  # reset at every accepted rest sample, grows with time in between
        np.testing.assert_array_equal(u[traj.stationary], 0.0)
        moving = ~traj.stationary[1:] & ~traj.stationary[:-1]
        np.testing.assert_allclose(np.diff(u)[moving], np.diff(traj.t_s)[moving], rtol=1e-9)
        assert 0.5 < u.max() < 6.0  # the motion phases last 4 s (plus the detector's margins)
        assert 0.2 < traj.valid.mean() < 1.0
        assert traj.meta["aiding"].startswith("rest updates")
    else:  # no rest updates: unaided from the end of calibration on, valid only for 2 s after
        calib_end = traj.calibration.stop_s if traj.calibration else 0.0
        after = traj.t_s > calib_end + 0.01
        assert np.all(np.diff(u[after]) > 0)
        np.testing.assert_array_equal(traj.valid, u <= 2.0)
        assert u[-1] > 30.0
        assert traj.meta["aiding"].startswith("none")
    # the position variance never shrinks: a rest update stops its growth, it does not undo it
    assert np.all(np.diff(traj.pos_std_m, axis=0) >= -1e-15)


def test_pos_std_is_honest_on_the_raw_integration() -> None:
    """On logs whose errors the budget models (white noise, a residual bias below its 1-sigma
    values), the raw integration's position error is mostly within 3 sigma and not far below it."""
    ratios = []
    for seed in range(12):
        n = 12_000
        rng = np.random.default_rng(seed)
        t = np.arange(n) / 1000.0
        accel = np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.02, (n, 3))
        accel[3000:] += rng.normal(0, 0.008, 3)  # a bias that appears after calibration, ~0.01 m/s^2
        gyro = rng.normal(0, 0.002, (n, 3))
        traj = navigate(ImuLog(t, gyro, accel), "raw", static=(0.0, 3.0))  # truth: at the origin
        assert traj.pos_std_m is not None
        ratios.append(np.abs(traj.pos_w_m[-1]) / traj.pos_std_m[-1])
    r = np.concatenate(ratios)
    # the bias is drawn with 0.8 of the budget's sigma and the budget's gyro term (half the
    # horizontal variance at 9 s) has nothing to match here: |error| / sigma should be |N(0, 1)|
    # scaled by ~0.55-0.8, median ~0.4 (measured 0.39 on these seeds, 36 values)
    assert np.mean(r < 3.0) >= 0.95
    assert 0.2 < np.median(r) < 1.0  # neither overconfident nor a bound so loose it says nothing


def _log_with_gap(gap_s: float, at: int = 15_000) -> ImuLog:
    """rest_motion_log with a gap before sample ``at`` (15 s: mid-motion; 17 s: a rest begins)."""
    log = rest_motion_log(30_000, seed=6)
    t = log.t_s.copy()
    t[at:] += gap_s
    return ImuLog(t, log.gyro_b_radps, log.accel_b_mps2, {"source": "gap.csv"})


def test_navigate_ends_at_a_gap_with_a_warning() -> None:
    """Issue 11.6: a 10 s gap mid-motion was integrated across (pitch -366 deg, 'gravity 0.67')."""
    log = _log_with_gap(10.0)
    with pytest.warns(ImuNavWarning, match="gap of 10 s"):
        traj = navigate(log)
    assert len(traj) == 15_000
    assert traj.t_s[-1] == log.t_s[14_999]
    assert traj.meta["ended_at_gap_s"] == log.t_s[14_999]
    assert any("does not integrate across a gap" in w for w in traj.meta["warnings"])
    assert np.all(np.abs(traj.euler_rad[:, :2]) < 1.0)


def test_navigate_gap_threshold_is_a_setting() -> None:
    log = _log_with_gap(0.006)  # a step of 7 periods at 1 kHz
    with warnings.catch_warnings():
        # only a gap warning fails here: the synthetic log is physically inconsistent (its body turns,
        # its accelerometer keeps reading gravity on z), so the plausibility check rightly flags the
        # ~8 m/s^2 accelerometer bias the rest poses need to explain it
        warnings.filterwarnings("error", message=r".*(gap of|gap\(s\))", category=ImuNavWarning)
        assert len(navigate(log, settings=NavSettings(max_gap_periods=10.0))) == len(log)
    with pytest.warns(ImuNavWarning, match="gap"):
        assert len(navigate(log)) == 15_000


@pytest.mark.parametrize("chunked", [False, True])
def test_navigator_starts_a_new_segment_after_a_gap(chunked: bool) -> None:
    """Issue 11.6: the streaming navigator had no gap check (a 1e6 s step gave 3.5e12 m)."""
    at = 17_000  # the gap ends where a rest begins: the second segment calibrates there
    log = _log_with_gap(1e6, at)
    nav = Navigator()
    if chunked:
        out = nav.update_many(log.t_s, log.gyro_b_radps, log.accel_b_mps2)
        pos, seg, cal = out.pos_w_m, out.segment, out.calibrated
    else:
        states = [nav.update(*row) for row in zip(log.t_s, log.gyro_b_radps, log.accel_b_mps2, strict=True)]
        pos = np.array([s.pos_w_m for s in states])
        seg = np.array([s.segment for s in states])
        cal = np.array([s.calibrated for s in states])
    assert nav.gaps == [(log.t_s[at - 1], log.t_s[at])]
    np.testing.assert_array_equal(seg, np.r_[np.zeros(at, int), np.ones(len(log) - at, int)])
    assert cal[-1]  # the second segment calibrates again (sample by sample: once its static period is known)
    assert chunked or not cal[at]
    assert np.nanmax(np.abs(pos)) < 100.0
    for part, rows in ((log.slice(0, at), seg == 0), (log.slice(at), seg == 1)):
        ref = navigate(part, causal=True)
        np.testing.assert_array_equal(pos[rows & cal], ref.pos_w_m[cal[rows]])


def test_navigator_validity_equals_batch_causal() -> None:
    log = rest_motion_log(20_000, seed=8)
    ref = navigate(log, causal=True)
    nav = Navigator()
    states = [nav.update(*row) for row in zip(log.t_s, log.gyro_b_radps, log.accel_b_mps2, strict=True)]
    cal = np.array([s.calibrated for s in states])
    assert cal.any()
    assert ref.unaided_s is not None
    assert ref.pos_std_m is not None
    assert ref.valid is not None
    np.testing.assert_array_equal([s.unaided_s for s in states if s.calibrated], ref.unaided_s[cal])
    np.testing.assert_array_equal([s.pos_std_m for s in states if s.calibrated], ref.pos_std_m[cal])
    np.testing.assert_array_equal([s.valid for s in states if s.calibrated], ref.valid[cal])
    assert all(math.isnan(s.unaided_s) and not s.valid for s in states if not s.calibrated)
