"""The error floor of the simulated checks (imunav.report.bound) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from imunav.report.bound import end_position_cov, pooled_end_error_pct

G = 9.80665


def _level_log(segments: list[tuple[float, bool]], rate_hz: float = 100.0) -> tuple[np.ndarray, ...]:
    """A level body at rest in truth, with the given (duration, told at rest) segments."""
    flags = np.concatenate([np.full(round(d * rate_hz), rest) for d, rest in segments])
    t = np.arange(flags.size) / rate_hz
    rot = np.broadcast_to(np.eye(3), (t.size, 3, 3)).copy()
    accel = np.tile([0.0, 0.0, G], (t.size, 1))
    return t, rot, accel, flags


@pytest.mark.parametrize("gaps", [[4.0], [2.0, 2.0], [1.0, 3.0]])
def test_vertical_floor_is_the_integrated_brownian_bridge(gaps: list[float]) -> None:
    """Vertically, white accelerometer noise (density^2 q = sigma^2 dt) between two exact rests
    leaves a position variance of q T^3 / 12 per unaided stretch T (the integral of a Brownian
    bridge); stretches add. Tolerance 3 %: the sums of a 100 Hz log exceed the integral by
    O(dt / T), 1.1-2.1 % for these stretches (deterministic: no random draw)."""
    sigma, rate = 0.02, 100.0
    segments = [(2.0, True)]
    for g in gaps:
        segments += [(g, False), (1.0, True)]
    t, rot, accel, rest = _level_log(segments, rate)
    cov = end_position_cov(t, rot, accel, rest, sigma, 0.0)
    q = sigma**2 / rate
    expected = sum(q * g**3 / 12.0 for g in gaps)
    assert cov[2, 2] == pytest.approx(expected, rel=0.03)
    # with a level body and no gyro noise, the tilt is pinned at rest: horizontal = vertical
    assert cov[0, 0] == pytest.approx(cov[2, 2], rel=0.03)


def test_gyro_noise_and_unknown_biases_only_add() -> None:
    """More error sources can only widen the floor; a rest in the middle narrows it."""
    t, rot, accel, rest = _level_log([(2.0, True), (4.0, False), (1.0, True)])
    base = np.trace(end_position_cov(t, rot, accel, rest, 0.02, 0.0))
    gyro = np.trace(end_position_cov(t, rot, accel, rest, 0.02, 0.002))
    biased = np.trace(
        end_position_cov(t, rot, accel, rest, 0.02, 0.002, accel_bias_std=0.04, gyro_bias_std=0.004)
    )
    assert base < gyro <= biased * (1 + 1e-9)
    t2, rot2, accel2, rest2 = _level_log([(2.0, True), (2.0, False), (0.5, True), (2.0, False), (1.0, True)])
    assert np.trace(end_position_cov(t2, rot2, accel2, rest2, 0.02, 0.002)) < gyro


def test_the_floor_is_below_the_error_of_the_default_method() -> None:
    """On the checks' own logs, the default method (which must find rests and attitude itself)
    does not beat the floor: its median end error over 6 seeds is above the floor's median."""
    from imunav import navigate
    from imunav.report.acceptance import get_check, noise_only_errors, simulate_case

    check = get_check("quad-minjerk")
    ours = [
        check.score(navigate(log, "eskf"), truth)
        for log, truth in (simulate_case(check, s, noise_only_errors()) for s in range(6))
    ]
    assert np.median(ours) > np.median(pooled_end_error_pct("quad-minjerk", range(6), draws=500))
