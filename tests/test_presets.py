"""Preset choice from the log's motion (issue 9 item 5): a gait means a foot-mounted IMU."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import imunav
from imunav.presets import GaitSettings, choose_preset, get_preset
from imunav.records import ImuLog
from imunav.settings import NavSettings

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
G = 9.80665


def _walk(strides: int, period_s: float = 1.0, rate_hz: float = 400.0, seed: int = 0) -> ImuLog:
    """A foot on the ground for 40 % of each stride (noise only), swinging for the rest (rate
    up to 6 rad/s, |f| wandering by 5 m/s^2) and striking the ground at its end (a 4 g spike)."""
    rng = np.random.default_rng(seed)
    n_stride = round(period_s * rate_hz)
    n = strides * n_stride + round(10 * rate_hz)  # 10 s at rest first
    t = np.arange(n) / rate_hz
    gyro = rng.normal(0.0, 0.003, (n, 3))
    accel = rng.normal(0.0, 0.03, (n, 3)) + np.array([0.0, 0.0, G])
    start = round(10 * rate_hz)
    for k in range(strides):
        a = start + k * n_stride + round(0.4 * n_stride)
        b = start + (k + 1) * n_stride
        phase = np.linspace(0.0, np.pi, b - a)
        gyro[a:b, 1] += 6.0 * np.sin(2 * phase)
        accel[a:b, 0] += 5.0 * np.sin(3 * phase)
        accel[b - 3 : b, 2] += 4.0 * G  # heel strike
    return ImuLog(t, gyro, accel, {"source": "synthetic walk"})


def test_a_gait_chooses_foot_and_says_why() -> None:
    name, why = choose_preset(_walk(30))
    assert name == "foot", why
    assert "30 impacts" in why
    assert "stances" in why


@pytest.mark.parametrize("case", ["too few strides", "too fast", "no stances"])
def test_what_is_not_a_gait(case: str) -> None:
    if case == "too few strides":  # 5 impacts < min_impacts (8)
        log = _walk(5)
    elif case == "too fast":  # 5 impacts per second > the 3.5 per s of a run
        log = _walk(60, period_s=0.2)
    else:  # the same impacts, but the foot never rests between them
        log = _walk(30)
        moving = log.t_s > 10.0
        gyro = log.gyro_b_radps.copy()
        gyro[moving, 2] += 2.0
        log = ImuLog(log.t_s, gyro, log.accel_b_mps2, log.meta)
    name, why = choose_preset(log)
    assert name == "quad", why


@pytest.mark.parametrize(
    "scenario", ["quad-translation", "quad-legs", "quad-minjerk", "quad-legs-minjerk", "hover-still"]
)
def test_simulated_flights_are_not_walks(scenario: str) -> None:
    for seed in range(3):
        log, _truth = imunav.simulate(scenario, seed=seed)
        name, why = choose_preset(log)
        assert name == "quad", (scenario, seed, why)


def test_thresholds_are_settings() -> None:
    log = _walk(30)
    assert choose_preset(log, GaitSettings(min_impacts=40))[0] == "quad"


@pytest.mark.realdata
def test_real_recordings() -> None:
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} not present (see SOURCES.md)")
    walks = ["xio_gait_tracking_ngimu/short_walk.csv", "xio_gait_tracking_ngimu/long_walk.csv"]
    others = [
        "euroc_V1_01_easy/imu0_data.csv",
        "euroc_V1_02_medium/imu0_data_first40s.csv",
        "px4_pyulog_samples/sample.ulg",
        "robot_localization_bags/test2.bag",
        "ansfl_quadrotor_dji_phantom4_xsens_dot/Horizontal/path_1/IMU_1.csv",
        "ansfl_quadrotor_dji_phantom4_xsens_dot/StraightLine/path_1/IMU_1.csv",
    ]
    for rel, want in [(w, "foot") for w in walks] + [(o, "quad") for o in others]:
        log = imunav.read(DATA / rel)
        name, why = choose_preset(log)
        assert name == want, (rel, why)


def _loop_closure_m(log: ImuLog, settings: NavSettings) -> float:
    traj = imunav.navigate(log, settings=settings)  # method "auto": the settings' default_method
    return float(np.linalg.norm(traj.pos_w_m[-1] - traj.pos_w_m[0]))


def test_the_chosen_preset_closes_the_embedded_walk() -> None:
    """No flags: the preset chosen from the log and its default method (eskf with the stance
    settings) close the x-io short walk within 0.15 m, the issue's no-flag target (0.145 m
    measured, deterministic on a fixed log: a regression pin with a 3 % margin). kf-zvc, the
    preset's method before, left 0.93 m, and eskf with the quadrotor's gates and floors 69.4 m."""
    from imunav.apps.demo import WALK, sample_path

    with pytest.warns(imunav.ImuNavWarning, match="repeated row"):
        log = imunav.read(sample_path("") / WALK)
    name, _ = choose_preset(log)
    assert name == "foot"
    foot = get_preset(name)
    assert _loop_closure_m(log, foot) < 0.15
    assert _loop_closure_m(log, replace(foot, default_method="kf-zvc")) > 0.5  # what it replaced


@pytest.mark.realdata
def test_the_foot_preset_closes_the_long_walk() -> None:
    """The x-io long walk, its 7-period gap at 53.6 s accepted (as ``--max-gap 10``: without it the
    CLI navigates the first 53.6 s only): within 0.6 m, the issue's no-flag figure (0.496 m
    measured, deterministic; kf-zvc 0.86 m). A regression pin: the margin is 17 %."""
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} not present (see SOURCES.md)")
    with pytest.warns(imunav.ImuNavWarning):
        log = imunav.read(DATA / "xio_gait_tracking_ngimu/long_walk.csv")
    foot = replace(get_preset("foot"), max_gap_periods=10.0)
    assert _loop_closure_m(log, foot) < 0.6
