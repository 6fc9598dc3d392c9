"""End to end: simulate -> navigate -> compare with the known truth, within stated tolerances."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import roll_log, static_log
from imunav import ImuLog
from imunav.methods import DEFAULT_METHOD, METHODS, PAPER_METHOD
from imunav.pipeline import NavSettings, navigate
from imunav.report.acceptance import CHECKS, run_check, simulate_case, summarise
from imunav.zvc import ZvcSettings


def test_stationary_log_stays_at_the_origin() -> None:
    log = static_log(60.0, seed=5)
    traj = navigate(log, "kf-zvc")
    assert traj.stationary.all()
    np.testing.assert_allclose(traj.pos_w_m, 0.0, atol=1e-12)
    np.testing.assert_allclose(traj.vel_w_mps, 0.0, atol=1e-12)
    # raw integration of the same log drifts: the residual noise integrates twice
    raw = navigate(log, "raw")
    assert np.linalg.norm(raw.pos_w_m[-1]) > 0.05


@pytest.mark.parametrize("method", list(METHODS))
def test_clean_single_axis_rotation_gives_the_exact_angle(method: str) -> None:
    log, roll = roll_log(np.radians(46.0))
    traj = navigate(log, method)
    # exact averaged rates integrate exactly (kf: Euler kinematics, raw: rotation increments);
    # the low-pass delays the rate but the angle settles during the 3 s rest (0.1 deg bound);
    # eskf estimates the accelerometer bias with the attitude (prior 0.05 m/s^2, i.e. up to
    # 0.05 / 9.81 rad = 0.29 deg of tilt it cannot tell from bias in one pose): 0.1 deg bound
    tol = np.radians(0.1) if method in ("lpf", "eskf") else 1e-9
    assert traj.euler_rad[-1, 0] == pytest.approx(roll[-1], abs=tol)
    np.testing.assert_allclose(traj.euler_rad[-1, 1:], 0.0, atol=tol)


@pytest.mark.parametrize("method", [DEFAULT_METHOD, PAPER_METHOD])
@pytest.mark.parametrize("name", list(CHECKS))
def test_default_method_meets_the_accuracy_targets(name: str, method: str) -> None:
    """Targets of the core issue (median over seeds): translation <= 3 % of path, three legs
    <= 2 %, 30-60 deg roll <= 0.5 deg, 60 s at rest <= 5 cm. 12 fixed seeds here (the full
    Monte-Carlo figures come from `make accuracy`); the medians measured over 100 seeds are
    well inside the targets, so a regression that doubles the error fails this test."""
    scores = run_check(name, range(12), method)
    s = summarise(name, scores)
    assert s["median"] <= CHECKS[name].target, s


def test_kf_zvc_beats_plain_integration_on_translation() -> None:
    kf = run_check("translation", range(8))
    raw = run_check("translation", range(8), "raw")
    assert np.median(kf) * 3 < np.median(raw)


def test_literal_alg2_is_selectable_and_worse() -> None:
    literal = NavSettings(zvc=ZvcSettings(mode="literal"))
    lit = run_check("translation", range(6), settings=literal)
    default = run_check("translation", range(6))
    assert np.median(lit) > np.median(default)


def test_irregular_and_missing_samples_do_not_break_the_filters() -> None:
    log, truth = simulate_case(CHECKS["translation"], 3)
    rng = np.random.default_rng(0)
    keep = np.ones(len(log), bool)
    keep[rng.choice(np.arange(300, len(log) - 10), size=len(log) // 10, replace=False)] = False
    keep[400:420] = False  # a 0.2 s gap at 100 Hz (0.1 s at 200 Hz)
    thin = ImuLog(log.t_s[keep], log.gyro_b_radps[keep], log.accel_b_mps2[keep])
    full = navigate(log, "kf-zvc")
    traj = navigate(thin, "kf-zvc", NavSettings(max_gap_periods=25.0))  # (by default: ends at the gap)
    # every sample uses its own dt: dropping 10 % of them (and a gap) moves the end point by
    # well under the 3 % target on a 1-4 m path
    path = float(np.sum(np.linalg.norm(np.diff(truth.pos_w_m, axis=0), axis=1)))
    assert np.linalg.norm(traj.pos_w_m[-1] - full.pos_w_m[-1]) < 0.03 * path


def test_causal_mode_uses_no_future_sample() -> None:
    log, _truth = simulate_case(CHECKS["legs"], 1)
    full = navigate(log, "kf-zvc", causal=True)
    k = len(log) // 2
    head = navigate(log.slice(0, k), "kf-zvc", causal=True)
    np.testing.assert_allclose(head.pos_w_m, full.pos_w_m[:k], atol=1e-9)
    np.testing.assert_allclose(head.euler_rad, full.euler_rad[:k], atol=1e-12)
