"""Stationary detection (Alg. 1), ZVC (Alg. 2) and linear detrending on signals with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import static_log
from imunav import ImuLog
from imunav.bias import bias_knots, knot_bias
from imunav.calibrate import calibrate
from imunav.runs import stationary_runs
from imunav.stationary import StationarySettings, detect_stationary, thresholds
from imunav.zvc import alg2_params, alg2_state, alg2_step, detrend_kernel


def _rest_move_rest() -> tuple[ImuLog, slice]:
    log = static_log(8.0, seed=2)
    gyro = np.array(log.gyro_b_radps)
    move = slice(300, 500)  # 3-5 s: a rotation about z at 0.3 rad/s
    gyro[move, 2] += 0.3
    return ImuLog(log.t_s, gyro, log.accel_b_mps2), move


def test_detector_finds_the_moving_segment_offline_and_causally() -> None:
    log, move = _rest_move_rest()
    cal = calibrate(log)
    still = detect_stationary(log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal)
    runs = stationary_runs(still)
    assert len(runs) == 2
    # centred window of 30 samples: the edges are within half a window of the truth
    assert abs(runs[0][1] - move.start) <= 16
    assert abs(runs[1][0] - move.stop) <= 16
    assert not still[move].any()
    causal = detect_stationary(log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal, centered=False)
    # causal: motion seen within a sample of its start, rest only after a full window (+ min run)
    assert not causal[move.start + 1 : move.stop + 30].any()
    assert causal[move.stop + 30 + 20 :].all()


def test_std_only_detector_misses_constant_rate_rotation() -> None:
    """Why the default adds the window-mean test: Alg. 1's std alone sees a steady turn as rest."""
    log, move = _rest_move_rest()
    cal = calibrate(log)
    paper = detect_stationary(
        log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal, StationarySettings(detector="std")
    )
    assert paper[move.start + 40 : move.stop - 40].all()


def test_thresholds_derive_from_noise_or_are_given() -> None:
    cal = calibrate(static_log(5.0, gyro_noise=0.004, seed=4))
    th = thresholds(cal, StationarySettings(std_factor=3.0, gyro_floor_radps=0.0))
    np.testing.assert_allclose(th.gyro_std_radps, 3 * np.sqrt(cal.gyro_var_b))
    th = thresholds(cal, StationarySettings(gyro_threshold_radps=0.05))
    np.testing.assert_allclose(th.gyro_std_radps, 0.05)


def test_alg2_literal_adds_or_subtracts_mu0_by_moving_mean_sign() -> None:
    x = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -0.15])
    params = alg2_params(np.array([0.2, 0.2, 0.2]), np.array([0.1, 0.1, 0.1]), 2)
    state = alg2_state(2)
    out = np.array([alg2_step(params, 0, state, 0, v, -v, 0.0) for v in x])
    # line 1: M_k is the mean of the two samples before k (none before k=0 -> 0, no change).
    # k=3 turns negative while the past was positive: mu0 is subtracted (-1.2), the literal
    # algorithm's lag; k=4 sees a zero mean (no change); k=6: -0.15 + 0.2 = 0.05 < th -> 0.
    np.testing.assert_allclose(out[:, 0], [1.0, 0.8, 0.8, -1.2, -1.0, -0.8, 0.0])
    np.testing.assert_allclose(out[:, 1], -out[:, 0])  # channels are independent, sign by sign
    np.testing.assert_array_equal(out[:, 2], 0.0)  # a zero channel stays in the dead band


def test_detrending_removes_a_linear_velocity_drift_exactly() -> None:
    t = np.arange(0, 10, 0.01)
    still = (t < 2) | (t > 6)
    true_vel = np.zeros((t.size, 3))
    seg = (t >= 2) & (t <= 6)
    true_vel[seg, 0] = np.sin(np.pi * (t[seg] - 2) / 4)  # back to zero at the stop
    drift = np.zeros_like(true_vel)
    drift[seg, :] = 0.05 * (t[seg, None] - t[seg][0] + 0.01) * np.array([1.0, -2.0, 0.5])
    got = true_vel + drift
    pos = np.empty_like(got)
    assert detrend_kernel(t, still, got, pos, 20.0) == (1, 0, 0.0)
    np.testing.assert_allclose(got, true_vel, atol=1e-12)
    assert pos[-1, 0] == pytest.approx(8 / np.pi, rel=1e-4)  # integral of the half sine, trapezoid error


def test_gyro_bias_trend_is_linear_between_rest_periods() -> None:
    t = np.arange(0, 10, 0.01)
    bias = 0.001 + 0.0002 * t
    gyro = np.stack([bias, -bias, np.zeros_like(t)], axis=1)
    still = (t < 2) | (t >= 8)
    knot_t, knot_b = bias_knots(t, gyro, still, min_samples=10)
    j, got = 0, np.empty((t.size, 3))
    for k, tk in enumerate(t):
        j, *b = knot_bias(knot_t, knot_b, j, tk)
        got[k] = b
    np.testing.assert_allclose(got[:, 0], np.interp(t, knot_t, knot_b[:, 0]), rtol=0, atol=1e-18)
    moving = ~still
    # in the gap the trend joins the end of the first period to the start of the last one
    t0, t1 = t[still][t[still] < 5][-1], t[still][t[still] > 5][0]
    b0, b1 = bias[t < 2].mean(), bias[t >= 8].mean()
    expect = b0 + (b1 - b0) * (t[moving] - t0) / (t1 - t0)
    np.testing.assert_allclose(got[moving, 0], expect, atol=1e-15)
    np.testing.assert_allclose(got[moving, 1], -expect, atol=1e-15)


def test_detrending_leaves_a_segment_longer_than_the_bound_as_filtered() -> None:
    """issue 9: a 40 s segment ending in a (wrongly called) rest with 1 m/s left is not ramped back
    over its 40 s; the 4 s segment before it still is. Fails on the unbounded detrending."""
    t = np.arange(0, 60, 0.01)
    still = (t < 2) | ((t > 6) & (t < 8)) | (t > 48)
    vel = np.zeros((t.size, 3))
    short = (t >= 2) & (t <= 6)
    long_ = (t >= 8) & (t <= 48)
    vel[short, 0] = 0.05 * (t[short] - 1.99)  # a drift linear from the last rest sample: removed exactly
    vel[long_, 1] = 1.0  # a real velocity, cut by the rest call at 48 s
    got, pos = vel.copy(), np.empty_like(vel)
    done, kept, longest = detrend_kernel(t, still, got, pos, 20.0)
    assert (done, kept) == (1, 1)
    assert longest == pytest.approx(48.0 - 7.99, abs=0.02)
    np.testing.assert_allclose(got[short], 0.0, atol=1e-12)
    np.testing.assert_array_equal(got[long_], vel[long_])
    assert pos[-1, 1] == pytest.approx(40.0, abs=0.02)  # not spread back: 1 m/s for 40 s
    unbounded = vel.copy()
    assert detrend_kernel(t, still, unbounded, pos, np.inf)[:2] == (2, 0)
    assert pos[-1, 1] == pytest.approx(20.0, abs=0.05)  # what the ramp did to the same flight


def test_the_summary_says_which_segments_were_detrended() -> None:
    from imunav.apps.summary import format_summary, run_summary
    from imunav.pipeline import navigate

    log = static_log(40.0, seed=3)
    gyro = np.array(log.gyro_b_radps)
    gyro[(log.t_s > 3) & (log.t_s < 7), 2] += 0.3  # a 4 s turn, then a 23 s one
    gyro[(log.t_s > 10) & (log.t_s < 33), 2] -= 0.3
    log = ImuLog(log.t_s, gyro, log.accel_b_mps2, {"source": "two turns"})
    traj = navigate(log, "kf-zvc")
    d = traj.meta["detrending"]
    assert (d["segments"], d["kept_filtered"], d["max_s"]) == (1, 1, 20.0)
    assert 23.0 < d["longest_kept_s"] < 23.5
    text = format_summary(run_summary(log, traj))
    assert "1 moving segment(s) detrended offline; 1 longer than 20 s (up to 23." in text


def test_longest_run_is_the_span_of_the_longest_true_run() -> None:
    from imunav.runs import longest_run_s

    t = np.arange(10) * 0.1
    span, start = longest_run_s(t, np.zeros(10, dtype=bool))
    assert span == 0.0
    assert np.isnan(start)
    mask = np.array([1, 1, 0, 1, 1, 1, 0, 0, 1, 0], dtype=bool)
    assert longest_run_s(t, mask) == pytest.approx((0.2, 0.3))  # samples 3-5: first to last
    assert longest_run_s(t, np.eye(10, dtype=bool)[4]) == pytest.approx((0.0, 0.4))  # one sample
    assert longest_run_s(t, np.ones(10, dtype=bool)) == pytest.approx((0.9, 0.0))
    assert longest_run_s(t, np.array([1, 1, 0, 1, 1, 0, 0, 0, 0, 0], dtype=bool))[1] == 0.0  # tie: the first
