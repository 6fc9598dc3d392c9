"""The error floor of the simulated checks (imunav.report.bound) against closed forms and invariances."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imunav.report.bound import end_state_cov, pooled_end_error_pct, pooled_roll_error_deg

G = 9.80665
SIGMA_A, SIGMA_G = 0.02, 0.002  # the MEMS model's white noise per sample


def end_position_cov(*args: Any, **kwargs: Any) -> np.ndarray:
    """The position block of the floor's end covariance, m^2."""
    return end_state_cov(*args, **kwargs)[0:3, 0:3]


def _log(segments: list[tuple[float, bool]], yaw_in_motion_rad: float = 0.0, rate_hz: float = 100.0) -> tuple:
    """A level body (truth at rest), told at rest or not per (duration, rest) segment; it yaws by
    ``yaw_in_motion_rad`` at a constant rate over the stretches that are not rests."""
    flags = np.concatenate([np.full(round(d * rate_hz), rest) for d, rest in segments])
    t = np.arange(flags.size) / rate_hz
    yaw = np.cumsum(np.where(flags, 0.0, yaw_in_motion_rad / max(1, int(np.sum(~flags)))))
    rot = Rotation.from_euler("z", yaw[:, None]).as_matrix().reshape(-1, 3, 3)
    force_b = np.tile([0.0, 0.0, G], (t.size, 1))
    return t, rot, force_b, flags


@pytest.mark.parametrize("gaps", [[4.0], [2.0, 2.0], [1.0, 3.0]])
def test_vertical_floor_is_the_integrated_brownian_bridge(gaps: list[float]) -> None:
    """Vertically, white accelerometer noise (q = sigma^2 dt) between two exact rests leaves a
    position variance of q T^3 / 12 per unaided stretch T (the integral of a Brownian bridge);
    stretches add. Tolerance 3 %: the sums of a 100 Hz log exceed the integral by O(dt / T),
    0.7-1.5 % for these stretches (deterministic: no random draw)."""
    segments = [(2.0, True)]
    for g in gaps:
        segments += [(g, False), (1.0, True)]
    t, rot, force_b, rest = _log(segments)
    cov = end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, 0.0)
    q = SIGMA_A**2 / 100.0
    assert cov[2, 2] == pytest.approx(sum(q * g**3 / 12.0 for g in gaps), rel=0.03)
    # level, no gyro noise: the tilt is pinned at rest, so the horizontal axes see the same
    assert cov[0, 0] == pytest.approx(cov[2, 2], rel=1e-6)


def test_unknown_biases_widen_the_floor_only_once_the_body_yaws() -> None:
    """Levelling cannot tell a horizontal accelerometer bias from a tilt: without a yaw its prior
    changes nothing (to 1e-6); a 90 deg yaw in motion makes it an error (+7.6 % of the trace with
    the MEMS prior 0.04 m/s^2; asserted > 5 %), and an unknown gyro bias adds too (+3.6 %; > 2 %)."""
    segments = [(2.0, True), (4.0, False), (1.0, True)]

    def trace(yaw: float, **bias: float) -> float:
        t, rot, force_b, rest = _log(segments, yaw)
        return float(np.trace(end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G, **bias)))

    assert trace(0.0, accel_bias_std_mps2=0.04) == pytest.approx(trace(0.0), rel=1e-6)
    base = trace(np.pi / 2)
    assert trace(np.pi / 2, accel_bias_std_mps2=0.04) > 1.05 * base
    assert trace(np.pi / 2, gyro_bias_std_radps=0.004) > 1.02 * base
    t, rot, force_b, rest = _log([(2.0, True), (2.0, False), (0.5, True), (2.0, False), (1.0, True)])
    assert np.trace(end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G)) < trace(
        0.0
    )  # a rest helps


def test_a_constant_yaw_of_the_whole_case_rotates_the_floor() -> None:
    """The world frame's yaw is a convention: rotating every attitude by R0 gives R0 P R0^T."""
    t, rot, force_b, rest = _log([(2.0, True), (4.0, False), (1.0, True)], np.pi / 2)
    r0 = Rotation.from_euler("z", 0.7).as_matrix()
    kw = {"accel_bias_std_mps2": 0.04, "gyro_bias_std_radps": 0.004}
    p = end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G, **kw)
    p0 = end_position_cov(t, np.einsum("ij,njk->nik", r0, rot), force_b, rest, rest, SIGMA_A, SIGMA_G, **kw)
    np.testing.assert_allclose(p0, r0 @ p @ r0.T, rtol=0, atol=1e-9 * np.abs(p).max())


def test_a_yaw_at_hover_is_zero_velocity_but_not_still() -> None:
    """The floor's two masks come from the simulator: during a yaw at hover the velocity is zero
    but the body turns, so the gyro does not read its bias there (no zero-rate look)."""
    from imunav.report.acceptance import get_check, noise_only_errors, simulate_case
    from imunav.sim.generate import STATIONARY_KEY

    log, truth = simulate_case(get_check("quad-yaw-translate"), 0, noise_only_errors())
    assert truth.vel_w_mps is not None
    zero_vel = np.linalg.norm(truth.vel_w_mps, axis=1) == 0.0
    still = np.asarray(truth.meta[STATIONARY_KEY], dtype=bool)
    turning = zero_vel & (np.linalg.norm(log.gyro_b_radps, axis=1) > 0.1)
    assert turning.sum() > 50
    assert not still[turning].any()
    assert still[zero_vel & ~turning].mean() > 0.9


def test_the_floor_is_below_the_error_of_the_default_method() -> None:
    """On the checks' own logs the default method, which must find rests and attitude itself,
    does not beat the floor: its median end error over 6 seeds is above the floor's median."""
    from imunav import navigate
    from imunav.report.acceptance import get_check, noise_only_errors, simulate_case

    check = get_check("quad-minjerk")
    ours = [
        check.score(navigate(log), truth)
        for log, truth in (simulate_case(check, s, noise_only_errors()) for s in range(6))
    ]
    assert np.median(ours) > np.median(pooled_end_error_pct("quad-minjerk", range(6), draws=500))


def test_scale_factor_errors_raise_the_floor_only_where_the_body_turns() -> None:
    """A gyro scale-factor error k leaves a heading error k x (angle turned) that no rest reveals:
    without rotation its prior changes nothing (to 1e-9); on the legs check (yaws of up to 180 deg
    between legs) the MEMS priors (0.2 %) raise the floor's median (20 seeds: 0.257 -> 0.322 % of
    path; asserted > 10 % on 4 seeds, measured +24 %)."""
    t, rot, force_b, rest = _log([(2.0, True), (4.0, False), (1.0, True)])
    rate = np.zeros_like(force_b)
    base = end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G, rate_b_radps=rate)
    scaled = end_position_cov(
        t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G, rate_b_radps=rate, gyro_scale_std=0.002
    )
    np.testing.assert_allclose(scaled, base, rtol=1e-9, atol=0)
    with pytest.raises(ValueError, match="rate_b_radps"):
        end_position_cov(t, rot, force_b, rest, rest, SIGMA_A, SIGMA_G, gyro_scale_std=0.002)
    plain = np.median(pooled_end_error_pct("quad-legs-minjerk", range(4), draws=2000))
    with_scale = np.median(pooled_end_error_pct("quad-legs-minjerk", range(4), draws=2000, scale=True))
    assert with_scale > 1.1 * plain


def test_roll_floor_is_the_mean_of_the_accelerometer_noise_and_a_roll_reveals_the_bias() -> None:
    """A roll about x in place (zero velocity throughout, no gyro noise). With known biases each
    exact zero-velocity look sees the tilt through dv_y = -g phi_x dt + n_a dt, so the n - 1
    increments give var(phi_x) = sigma_a^2 / (g^2 (n - 1)), whatever the roll: to 1e-4 (the tilt
    prior's 1e-2 rad^2 adds ~1e-6 of the information; measured 8e-7). With an unknown
    accelerometer bias (0.04 m/s^2) the level rest cannot tell bias from tilt; the roll separates
    them, the more the larger the roll (measured 21x and 5.6x the known-bias floor at 30 and 60 deg)."""
    n = 500
    t = np.arange(n) / 100.0
    zero_vel = np.ones(n, dtype=bool)
    still = (t < 1.0) | (t > 3.0)
    roll_var = {}
    for roll_deg, bias_std in itertools.product((30.0, 60.0), (0.0, 0.04)):
        roll = np.radians(roll_deg) * np.clip((t - 1.0) / 2.0, 0.0, 1.0)
        rot = Rotation.from_euler("x", roll[:, None]).as_matrix().reshape(-1, 3, 3)
        force_b = np.einsum("nji,j->ni", rot, [0.0, 0.0, G])
        p = end_state_cov(t, rot, force_b, zero_vel, still, SIGMA_A, 0.0, accel_bias_std_mps2=bias_std)
        roll_var[roll_deg, bias_std] = p[6, 6]
    for roll_deg in (30.0, 60.0):
        assert roll_var[roll_deg, 0.0] == pytest.approx(SIGMA_A**2 / (G**2 * (n - 1)), rel=1e-4)
    assert roll_var[60.0, 0.04] > 2.0 * roll_var[60.0, 0.0]
    assert roll_var[30.0, 0.04] > 2.0 * roll_var[60.0, 0.04]


def test_roll_floor_is_below_the_default_method_and_scale_factors_raise_it() -> None:
    """On the roll check's own logs (white noise only) the default method's median final roll error
    (6 seeds) is above the floor's; the MEMS scale-factor priors raise the floor (20 seeds: median
    0.0079 -> 0.027 deg)."""
    from imunav import navigate
    from imunav.report.acceptance import get_check, noise_only_errors, simulate_case

    check = get_check("roll")
    ours = [
        check.score(navigate(log), truth)
        for log, truth in (simulate_case(check, s, noise_only_errors()) for s in range(6))
    ]
    plain = np.median(pooled_roll_error_deg(range(6), draws=500))
    assert np.median(ours) > plain
    assert np.median(pooled_roll_error_deg(range(6), draws=500, scale=True)) > 1.5 * plain


def test_accelerometer_non_orthogonality_raises_the_roll_floor() -> None:
    """The accelerometer's axis errors (scale on the diagonal, non-orthogonality off it) read a
    gravity tilted from the calibration attitude as a tilt no rest can tell apart: with the MEMS
    priors (0.1 deg) the roll floor rises (20 seeds: median 0.0277 -> 0.0447 deg; asserted > 20 %
    on 6 seeds)."""
    scale = pooled_roll_error_deg(range(6), draws=500, scale=True)
    axes = pooled_roll_error_deg(range(6), draws=500, scale=True, misalignment=True)
    assert np.median(axes) > 1.2 * np.median(scale)
