"""A turn in place (yaw at hover) is a zero-velocity interval for the error-state filter."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from helpers import G, feed_in_chunks
from imunav.calibrate import calibrate
from imunav.candidates import (
    level_rotation,
    rest_candidates,
    rest_codes,
    turn_detect_kernel,
    turn_detector_params,
)
from imunav.kalman.eskf import eskf_filter
from imunav.kalman.eskf_kernels import CAND_STILL, CAND_TURN
from imunav.pipeline import navigate
from imunav.presets import get_preset
from imunav.records import ImuLog
from imunav.report.acceptance import get_check, noise_only_errors, simulate_case
from imunav.sim import simulate
from imunav.streaming import Navigator

QUAD = get_preset("quad")
NO_TURN = replace(QUAD, eskf=replace(QUAD.eskf, turn_rest=False))


def _yaw_log(seed: int) -> tuple:
    log, truth = simulate("quad-yaw-translate", rate_hz=100.0, errors=noise_only_errors(), seed=seed)
    calib = calibrate(log, settings=QUAD.static)
    speed = np.linalg.norm(truth.vel_w_mps, axis=1)
    still = np.asarray(truth.meta["stationary"])
    turning = (speed == 0.0) & ~still  # the yaw at hover
    return log, truth, calib, turning, still


@pytest.mark.parametrize("seed", [0, 3])
def test_the_turn_detector_finds_the_yaw_at_hover_and_the_rest_detector_does_not(seed: int) -> None:
    log, _truth, calib, turning, still = _yaw_log(seed)
    cal_hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    rest = rest_candidates(log, calib, QUAD, cal_hi, causal=False)
    turn = rest_candidates(log, calib, QUAD, cal_hi, causal=False, turn=True)
    assert turning.sum() > 150  # a 2-4 s yaw at 100 Hz
    # the rest detector calls the yaw motion (its gyro reads the yaw rate)
    assert rest[turning].mean() < 0.05
    # the turn detector calls it a turn in place (measured 0.996 and 0.997 on these seeds, white
    # noise only: the static period's frame is level to its noise; the centred window's edges cost
    # the rest)
    assert turn[turning].mean() > 0.95
    # and it keeps the rest detector's rests (its test is the same with one axis free)
    assert turn[still & rest].mean() > 0.99


def test_the_level_frame_puts_the_static_gravity_on_z() -> None:
    _log, _truth, calib, _turning, _still = _yaw_log(0)
    level_f = level_rotation(calib) @ calib.accel_mean_b_mps2
    np.testing.assert_allclose(level_f[:2], 0.0, atol=1e-12)
    assert level_f[2] == pytest.approx(calib.gravity_mps2, rel=1e-12)


def test_rest_codes_prefer_still() -> None:
    still = np.array([True, True, False, False])
    turn = np.array([True, False, True, False])
    np.testing.assert_array_equal(rest_codes(still, turn), [CAND_STILL, CAND_STILL, CAND_TURN, 0])
    np.testing.assert_array_equal(rest_codes(still, None), [CAND_STILL, CAND_STILL, 0, 0])


def test_a_turn_block_gets_no_zero_rate_update_and_is_never_forced() -> None:
    """A yaw at hover marked CAND_TURN: zero velocity applied, gyro bias untouched by the yaw rate."""
    log, _truth, calib, turning, _still = _yaw_log(0)
    s = replace(QUAD.eskf, rest_force_after_s=0.0, still_test=False)
    args = (log.t_s, log.gyro_b_radps, log.accel_b_mps2)
    as_turn = eskf_filter(*args, np.where(turning, CAND_TURN, 0).astype(np.int8), calib, s)
    as_still = eskf_filter(*args, turning, calib, s)  # a bool mask: CAND_STILL where True
    bias_turn = np.abs(as_turn.gyro_bias_b_radps[turning] - calib.gyro_bias_b_radps).max()
    bias_still = np.abs(as_still.gyro_bias_b_radps[turning] - calib.gyro_bias_b_radps).max()
    # the zero-rate update would take the yaw rate (up to ~1 rad/s) for bias; the turn keeps the
    # bias within its noise (white noise only here: 0.002 rad/s per sample)
    assert bias_still > 0.05
    assert bias_turn < 0.005
    c = as_turn.state.counters()
    assert c["turn_accepted"] > 0
    assert c["rest_forced"] == 0
    with pytest.raises(ValueError, match="codes"):
        eskf_filter(*args, np.full(log.t_s.size, 3, dtype=np.int8), calib, s)


def test_yaws_between_legs_bound_the_drift() -> None:
    """Three legs with a stop and a yaw at hover between them, white noise only, 10 seeds.

    The yaw is a zero-velocity interval; with it the median end error is near the Cramér-Rao floor
    of the check (0.257 % of path over 20 seeds, ``python -m imunav.report.bound 20``) and within
    the 0.3 % target; without it it is not (the code before the turn detector: 0.52 % over 20
    seeds). Measured on these 10 seeds: 0.276 % with, 0.395 % without (ratio 0.70, asserted
    < 0.8); no seed is worse with it (worst ratio 0.95, asserted <= 1.02). Deterministic seeds:
    these are regression pins with the margins stated.
    """
    check = get_check("quad-legs-minjerk")
    with_turn, without = [], []
    for seed in range(10):
        log, truth = simulate_case(check, seed, noise_only_errors())
        with_turn.append(check.score(navigate(log, "eskf", QUAD), truth))
        without.append(check.score(navigate(log, "eskf", NO_TURN), truth))
    assert np.median(with_turn) <= 0.3
    assert np.median(with_turn) < 0.8 * np.median(without)
    assert np.all(np.asarray(with_turn) <= 1.02 * np.asarray(without))


def test_the_navigator_turns_in_place_as_the_causal_batch() -> None:
    """Streaming, the turn detector keeps its own window and onset run between chunks: any split
    gives navigate(causal=True)'s numbers bit for bit, turn updates included."""
    log, _truth, _calib, _turning, _still = _yaw_log(3)
    ref = navigate(log, "eskf", QUAD, causal=True)
    assert ref.meta["eskf_updates"]["turn_accepted"] > 0
    nav = Navigator("eskf", QUAD)
    chunks = feed_in_chunks(nav, log, 2, 97)
    pos = np.concatenate([c.pos_w_m for c in chunks])
    still = np.concatenate([c.stationary for c in chunks])
    n_uncal = int(np.isnan(pos[:, 0]).sum())
    np.testing.assert_array_equal(pos[n_uncal:], ref.pos_w_m[n_uncal:])
    np.testing.assert_array_equal(still[n_uncal:], ref.stationary[n_uncal:])


def test_a_yaw_about_the_vertical_is_a_turn_whatever_the_body_tilt() -> None:
    """Body tilted 17 deg roll / -11 deg pitch at rest, then yawing about the WORLD vertical at up
    to 1 rad/s (noise 0.002 rad/s, 0.02 m/s^2): the level frame of the static period makes that
    yaw a pure z rate, so the turn detector catches it where the rest detector cannot; the
    per-sample rotation in the kernel equals the numpy one (the same mask to the sample)."""
    from scipy.spatial.transform import Rotation

    from imunav.records import ImuLog
    from imunav.stationary import detect_kernel, detector_state, detector_token

    rng = np.random.default_rng(5)
    rate_hz, g = 100.0, 9.80665
    t = np.arange(int(8.0 * rate_hz)) / rate_hz
    yaw_rate = np.where(t > 3.0, np.sin(np.pi * (t - 3.0) / 5.0), 0.0)  # 0 -> 1 -> 0 rad/s in 5 s
    rot_bw = Rotation.from_euler("xyz", [0.3, -0.2, 0.0]).inv()
    gyro = rot_bw.apply(np.column_stack([0 * t, 0 * t, yaw_rate])) + rng.normal(0, 0.002, (t.size, 3))
    accel = rot_bw.apply(np.array([0.0, 0.0, g])) + rng.normal(0, 0.02, (t.size, 3))
    log = ImuLog(t, gyro, accel)
    calib = calibrate(log, static=(0.0, 2.5))
    cal_hi = int(np.searchsorted(t, calib.stop_s, side="right"))
    yawing = (t > 3.5) & (t < 7.5)
    rest = rest_candidates(log, calib, QUAD, cal_hi, causal=False)
    turn = rest_candidates(log, calib, QUAD, cal_hi, causal=False, turn=True)
    assert rest[yawing].mean() < 0.05
    assert turn[yawing].mean() > 0.9  # measured 1.0: only the static period's noise tilts the frame
    # the kernel's rotation against numpy's on the whole log (trailing windows, raw decisions)
    w = 30
    dp = turn_detector_params(calib, QUAD.stationary, w)
    token = detector_token(QUAD.stationary)
    fast, ref = np.empty(t.size, dtype=bool), np.empty(t.size, dtype=bool)
    turn_detect_kernel(
        token, log.gyro_b_radps, log.accel_b_mps2, level_rotation(calib), dp, detector_state(w), fast
    )
    level = np.ascontiguousarray(log.gyro_b_radps @ level_rotation(calib).T)
    detect_kernel(token, level, log.accel_b_mps2, dp, detector_state(w), ref)
    np.testing.assert_array_equal(fast, ref)
    assert fast[yawing].all()
    # without the rotation the tilted body's yaw leaks into its x and y rates: not a turn
    body = np.empty(t.size, dtype=bool)
    detect_kernel(token, log.gyro_b_radps, log.accel_b_mps2, dp, detector_state(w), body)
    assert body[yawing].mean() < 0.5


def _cruise_yaw_log(seed: int, rate_hz: float = 200.0) -> tuple:
    """Level body: 3 s rest, 2 s at 0.5 m/s^2 along world x, 4 s at a constant 1 m/s while yawing at
    0.6 rad/s, 2 s braking at 0.5 m/s^2, 3 s rest; white noise 0.002 rad/s, 0.02 m/s^2 per sample.
    At a constant velocity the specific force is gravity and the gyro reads a vertical rate: to an
    IMU the cruise is a turn in place. Returns the log, the cruise mask and the true end (6, 0, 0) m."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(14.0 * rate_hz)) / rate_hz
    yaw_rate = np.where((t >= 5.0) & (t < 9.0), 0.6, 0.0)
    yaw = np.concatenate([[0.0], np.cumsum(yaw_rate[:-1]) / rate_hz])
    accel_w_x = np.where((t >= 3.0) & (t < 5.0), 0.5, 0.0) - np.where((t >= 9.0) & (t < 11.0), 0.5, 0.0)
    accel_b = np.column_stack([np.cos(yaw) * accel_w_x, -np.sin(yaw) * accel_w_x, np.full(t.size, G)])
    gyro_b = np.column_stack([np.zeros(t.size), np.zeros(t.size), yaw_rate])
    log = ImuLog(
        t, gyro_b + rng.normal(0.0, 0.002, gyro_b.shape), accel_b + rng.normal(0.0, 0.02, accel_b.shape)
    )
    cruise = (t >= 5.5) & (t < 8.5)
    return log, cruise, np.array([6.0, 0.0, 0.0])


@pytest.mark.parametrize("causal", [False, True])
def test_a_yaw_while_cruising_is_a_turn_candidate_the_velocity_gate_rejects(causal: bool) -> None:
    """The hazard of zero-velocity updates at a turn: a yaw at constant velocity reads exactly like
    a yaw at hover. The candidate is proposed, and the velocity gate (2 s after a rest the velocity
    is known to ~1 cm/s) must refuse to zero 1 m/s. Tolerance: 0.1 m at the end, 5x the position
    spread the white noise alone leaves over 11 s of motion (~2 cm)."""
    log, cruise, end_w_m = _cruise_yaw_log(1)
    calib = calibrate(log, settings=QUAD.static)
    cal_hi = int(np.searchsorted(log.t_s, calib.stop_s, side="right"))
    turn = rest_candidates(log, calib, QUAD, cal_hi, causal=False, turn=True)
    assert turn[cruise].mean() > 0.9  # the detector cannot tell: it proposes the cruise
    traj = navigate(log, "eskf", QUAD, causal=causal)
    speed = np.linalg.norm(traj.vel_w_mps[cruise], axis=1)
    assert speed.min() > 0.95, speed.min()
    assert not traj.stationary[cruise].any()
    assert np.linalg.norm(traj.pos_w_m[-1] - end_w_m) < 0.1, traj.pos_w_m[-1]
