"""Scenarios: the paper's sample counts and rates, rest periods, smoothness, registry behaviour."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

from imunav.errors import SettingsError
from imunav.sim import SCENARIOS, Motion, MotionLike, SensorErrors, get_scenario, simulate
from imunav.sim.motion import septic_ramp

CLEAN = SensorErrors.clean()


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_starts_at_rest_at_the_origin_with_yaw_zero(name: str) -> None:
    entry = SCENARIOS[name]
    assert entry.description
    assert len(entry.description) < 80
    params = inspect.signature(entry.function).parameters.values()
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY and p.default is not p.empty for p in params)
    motion = entry.function()
    assert isinstance(motion, MotionLike)
    intervals = motion.moving_intervals()
    assert not intervals or intervals[0][0] >= 2.0
    if isinstance(motion, Motion):
        np.testing.assert_array_equal(motion.position([0.0]), [[0.0, 0.0, 0.0]])
        assert motion.euler_rad([0.0])[0, 2] == 0.0
    else:  # a quadrotor flight (tests/test_sim_flights.py): the CoM starts at 0, yaw 0
        assert motion.path.position([0.0]).tolist() == [[0.0, 0.0, 0.0]]  # type: ignore[attr-defined]
        assert motion.path.yaw_rad([0.0]).tolist() == [0.0]  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    "name", ["paper-translation", "paper-roll", "quad-translation", "quad-legs", "yaw-turn"]
)
def test_scenarios_end_at_rest(name: str) -> None:
    motion = get_scenario(name)
    assert motion.moving_intervals()[-1][1] <= motion.duration_s - 1.0
    assert np.all(motion.velocity([motion.duration_s]) == 0.0)


def test_paper_static() -> None:
    log, truth = simulate("paper-static", errors=SensorErrors.paper())
    assert len(log) == 1001
    assert log.rate_hz == pytest.approx(100.0)
    assert np.all(truth.meta["stationary"])
    assert np.all(truth.pos_w_m == 0.0)


def test_paper_translation_has_713_samples_at_100_hz_and_ends_at_2_1() -> None:
    log, truth = simulate("paper-translation", errors=CLEAN)
    assert len(log) == 713  # paper §3.3: "713 data sampling of 0.01 seconds rate"
    np.testing.assert_allclose(np.diff(log.t_s), 0.01, rtol=1e-9)
    assert log.t_s[0] == 0.0
    np.testing.assert_allclose(truth.pos_w_m[-1], [2.0, 1.0, 0.0], atol=1e-15)
    rest = np.asarray(truth.meta["stationary"])
    assert rest[:201].all()  # 200 samples for the paper's cov(a_i) window
    assert rest[-100:].all()
    assert truth.euler_rad is not None
    assert np.all(truth.euler_rad == 0.0)  # carried level


def test_paper_roll_timing_matches_the_iterations_the_paper_quotes() -> None:
    log, truth = simulate("paper-roll", errors=CLEAN)
    rest = np.asarray(truth.meta["stationary"])
    assert len(log) == 1301
    assert rest[160]  # paper §3.2: roll ~0 at iterations 160 and 645
    assert rest[645]
    assert rest[: 700 + 1].all()
    assert not rest[701]
    assert truth.euler_rad is not None
    assert math.degrees(truth.euler_rad[-1, 0]) == pytest.approx(46.0, abs=1e-12)
    assert rest[-300:].all()


def test_quad_legs_stop_between_legs_and_face_each_heading() -> None:
    legs = ((2.0, 0.0, 0.0), (0.0, 1.5, 0.0), (-1.0, -1.0, 0.0))
    motion = get_scenario("quad-legs", legs_m=legs, leg_s=3.0, stop_s=2.0)
    assert len(motion.moving_intervals()) == 3
    np.testing.assert_allclose(motion.position([motion.duration_s])[0], np.sum(legs, axis=0), atol=1e-15)
    ends = [stop for _start, stop in motion.moving_intervals()]
    yaws = [math.degrees(motion.euler_rad([t])[0, 2]) for t in ends]
    assert yaws == pytest.approx([0.0, 90.0, 225.0])  # -135 reached the short way from 90
    assert np.all(motion.stationary(np.array([e + 1.0 for e in ends])))


def test_roll_scenario_and_back() -> None:
    motion = get_scenario("roll", roll_deg=30.0, and_back=True)
    mid = motion.moving_intervals()[0][1] + 0.5
    assert math.degrees(motion.euler_rad([mid])[0, 0]) == pytest.approx(30.0)
    assert motion.euler_rad([motion.duration_s])[0, 0] == pytest.approx(0.0, abs=1e-15)


def test_hover_still_is_long_and_at_rest() -> None:
    motion = get_scenario("hover-still")
    assert motion.duration_s >= 60.0
    assert motion.moving_intervals() == ()


def test_motions_are_smooth_at_starts_and_stops() -> None:
    # C2 position / C1 attitude: the acceleration and the Euler rates go to 0 at every start and
    # stop, at least linearly: their size 1e-4 s from the edge is < 0.2 of that 1e-3 s from it
    # (a jump would keep them equal; septic ramps give a factor 1e-2 .. 1e-3 here).
    def rates(motion: Motion, t: float) -> tuple[float, float]:
        d = 1e-5
        acc = float(np.linalg.norm(motion.acceleration([t])))
        rate = float(np.abs(motion.euler_rad([t + d]) - motion.euler_rad([t - d])).max() / (2 * d))
        return acc, rate

    for name in ("paper-translation", "quad-legs", "yaw-turn", "roll"):
        motion = get_scenario(name)
        for start, stop in motion.moving_intervals():
            for edge, inward in ((start, 1.0), (stop, -1.0)):
                far = rates(motion, edge + inward * 1e-3)
                near = rates(motion, edge + inward * 1e-4)
                assert far[0] + far[1] > 0.0
                for f, n in zip(far, near, strict=True):
                    assert n <= 0.2 * f + 1e-7, (name, edge, far, near)  # 1e-7: differencing rounding
                assert rates(motion, edge - inward * 1e-4) == (0.0, 0.0)
    s, ds, dds = septic_ramp(np.array([0.0, 0.5, 1.0]))
    assert (s[0], s[1], s[2]) == (0.0, 0.5, 1.0)
    assert ds[0] == ds[2] == dds[0] == dds[2] == 0.0


def test_registry_errors() -> None:
    with pytest.raises(SettingsError, match="known: paper-static"):
        get_scenario("nope")
    with pytest.raises(SettingsError, match="roll_degrees"):
        get_scenario("roll", roll_degrees=30.0)
    with pytest.raises(SettingsError, match="rest_before_s"):
        get_scenario("roll", rest_before_s=1.0)
    with pytest.raises(SettingsError, match="exceeds duration"):
        get_scenario("paper-translation", move_s=6.0)
    with pytest.raises(TypeError):
        SCENARIOS["x"] = SCENARIOS["roll"]  # type: ignore[index]
