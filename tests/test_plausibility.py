"""Plausibility warnings (imunav.plausibility): each check fires on a log made to fail it, and stays
silent on clean simulated flights and on the real logs of ../shared/data (no false alarm)."""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import imunav
from imunav.apps.summary import format_summary, run_summary
from imunav.errors import ImuNavWarning, SettingsError
from imunav.kalman.eskf import EskfSettings
from imunav.plausibility import PlausibilitySettings, min_window_variance, plausibility_warnings
from imunav.presets import get_preset
from imunav.records import ImuLog, Trajectory
from imunav.report.acceptance import get_check, simulate_case
from imunav.settings import NavSettings
from imunav.sim import SensorErrors
from imunav.stationary import StationarySettings

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

#: Words that only plausibility messages use (the reader/gap warnings use none of them).
MARKERS = ("gravity measured", "noisier", "frozen", "bias estimate", "bias from rest poses", "filter refused")


def _plausibility(messages: object) -> list[str]:
    return [str(m) for m in messages if any(k in str(m) for k in MARKERS)]  # type: ignore[attr-defined]


def _navigate(log: ImuLog, method: str = "kf-zvc", **kw: object) -> tuple[Trajectory, list[str]]:
    """The trajectory and the plausibility warnings emitted while making it."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImuNavWarning)
        traj = imunav.navigate(log, method, **kw)  # type: ignore[arg-type]
    emitted = _plausibility(w.message for w in caught if issubclass(w.category, ImuNavWarning))
    # each emitted warning is also kept in meta, once
    assert _plausibility(traj.meta.get("warnings", [])) == emitted
    return traj, emitted


def _with(log: ImuLog, gyro: np.ndarray | None = None, accel: np.ndarray | None = None) -> ImuLog:
    return ImuLog(
        log.t_s,
        log.gyro_b_radps if gyro is None else gyro,
        log.accel_b_mps2 if accel is None else accel,
        log.meta,
    )


@pytest.fixture(scope="module")
def translation() -> ImuLog:
    return imunav.simulate("quad-translation", seed=1)[0]


@pytest.fixture(scope="module")
def legs() -> ImuLog:
    return imunav.simulate("quad-legs", seed=1)[0]


# ---- no false alarm ---------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["raw", "kf", "kf-zvc", "eskf"])
def test_clean_simulated_flight_gives_no_warning(translation: ImuLog, method: str) -> None:
    traj, emitted = _navigate(translation, method)
    assert emitted == []
    assert _plausibility(traj.meta.get("warnings", [])) == []
    # the causal path is checked too
    assert _navigate(translation, method, causal=True)[1] == []


def test_noise_free_and_all_at_rest_logs_give_no_warning() -> None:
    # noise-free sensors: ~0 variance and gyro std at rest (the floors keep checks 2 and 3 quiet)
    clean = imunav.simulate("quad-legs", seed=2, errors=SensorErrors.clean())[0]
    assert _navigate(clean)[1] == []
    # 60 s at rest: 100 % stationary, which is right when nothing moves (check 3 needs motion)
    still = imunav.simulate("hover-still", seed=0)[0]
    traj, emitted = _navigate(still)
    assert np.mean(traj.stationary) > 0.99
    assert emitted == []


# ---- check 1: gravity -------------------------------------------------------------------------


def test_accelerometer_scale_error_warns_about_gravity(translation: ImuLog) -> None:
    scaled = _with(translation, accel=1.05 * translation.accel_b_mps2)  # |g| ~ 10.25 m/s^2
    traj, emitted = _navigate(scaled)
    assert len(emitted) == 1, emitted
    assert "gravity measured in the static period is 10.2" in emitted[0]
    assert "units" in emitted[0]
    assert "\n" not in emitted[0]
    assert traj.calibration is not None
    assert traj.calibration.gravity_mps2 > 10.1


def test_gravity_check_called_directly_and_its_tolerance(translation: ImuLog) -> None:
    scaled = _with(translation, accel=1.05 * translation.accel_b_mps2)
    with pytest.warns(ImuNavWarning, match="gravity measured"):
        traj = imunav.navigate(scaled, "raw")
    found = plausibility_warnings(scaled, traj)  # called on its own: the same message, unprefixed
    assert len(found) == 1
    assert traj.meta["warnings"] == [f"{scaled.meta['source']}: {found[0]}"]
    # a tolerance of 0.5 m/s^2 accepts 10.25
    loose = NavSettings(plausibility=PlausibilitySettings(gravity_tolerance_mps2=0.5))
    assert _navigate(scaled, settings=loose)[1] == []


# ---- check 2: a handled calibration -------------------------------------------------------------


def test_handled_calibration_window_warns(legs: ImuLog) -> None:
    rng = np.random.default_rng(0)
    accel = legs.accel_b_mps2.copy()
    first = legs.t_s < legs.t_s[0] + 1.0
    # hand tremor: 0.1 m/s^2 per axis over the first second, ~20x the simulated MEMS variance
    accel[first] += rng.normal(0.0, 0.1, (int(first.sum()), 3))
    _traj, emitted = _navigate(_with(legs, accel=accel))
    assert len(emitted) == 1, emitted
    assert "noisier" in emitted[0]
    assert "handled" in emitted[0]


def test_min_window_variance_matches_a_plain_sliding_window() -> None:
    rng = np.random.default_rng(3)
    n, window = 600_000, 7  # > two chunks, so windows straddling a chunk boundary are covered
    x = rng.normal(0.0, 1.0, (n, 3)) + np.array([0.0, 0.0, 9.81])
    x[400_000:400_007] *= 1e-3  # the quietest window, far from the start of a chunk
    got, at = min_window_variance(x, window)
    plain = np.lib.stride_tricks.sliding_window_view(x, window, axis=0).var(axis=2, ddof=1).mean(axis=1)
    assert at == int(np.argmin(plain))
    # a chunk's cumulative sum of squares reaches ~2.6e5 here: float64 (eps 2.2e-16) leaves ~1e-11
    # absolute in a difference of two sums, nothing against MEMS variances of >= 1e-5 (m/s^2)^2
    assert got == pytest.approx(float(plain.min()), abs=1e-10)
    with pytest.raises(ValueError, match="window"):
        min_window_variance(x[:5], 7)


# ---- check 3: a frozen output ------------------------------------------------------------------


@pytest.fixture(scope="module")
def long_flight() -> ImuLog:
    return imunav.simulate("quad-long-flight", duration_s=60, seed=0)[0]


def test_long_flight_is_not_frozen_with_default_settings(long_flight: ImuLog) -> None:
    # kf-zvc does not freeze on it (0.3 % at rest after the static period): no warning
    traj, emitted = _navigate(long_flight)
    assert np.mean(traj.stationary) < 0.1
    assert emitted == []


def test_rest_everywhere_during_a_flight_warns_frozen(long_flight: ImuLog) -> None:
    # a detector tuned far too loose (5 rad/s, 20 m/s^2): every sample "at rest", the output pinned
    loose = replace(
        NavSettings(), stationary=StationarySettings(gyro_threshold_radps=5.0, accel_threshold_mps2=20.0)
    )
    traj, emitted = _navigate(long_flight, settings=loose)
    assert np.mean(traj.stationary) > 0.99
    frozen = [m for m in emitted if "frozen" in m]
    assert len(frozen) == 1, emitted
    assert "--method eskf" in frozen[0]
    assert "turning" in frozen[0]


# ---- check 4: biases ---------------------------------------------------------------------------


def test_gyro_bias_beyond_mems_range_warns(translation: ImuLog) -> None:
    gyro = translation.gyro_b_radps + np.array([0.0, 0.0, 0.15])  # 8.6 deg/s about z
    for method in ("raw", "eskf"):
        _traj, emitted = _navigate(_with(translation, gyro=gyro), method)
        assert len(emitted) == 1, (method, emitted)
        assert "final gyro bias estimate is 0.15" in emitted[0]


def test_accelerometer_bias_beyond_mems_range_warns(legs: ImuLog) -> None:
    # a 0.8 m/s^2 bias appears on x after the static period (e.g. a shock): the rest poses find it
    accel = legs.accel_b_mps2.copy()
    accel[legs.t_s > legs.t_s[0] + 3.0, 0] += 0.8
    traj, emitted = _navigate(_with(legs, accel=accel))
    assert traj.meta["pose_accel_bias"]["poses"] >= 2
    assert len(emitted) == 1, emitted
    assert "accelerometer bias from rest poses is 0.7" in emitted[0]


def test_filter_accelerometer_bias_state_is_checked(translation: ImuLog) -> None:
    traj = imunav.navigate(translation, "kf-zvc")
    assert traj.accel_bias_w_mps2 is not None
    big = np.tile([0.0, 0.6, 0.0], (len(traj), 1))
    found = plausibility_warnings(translation, replace(traj, accel_bias_w_mps2=big))
    assert len(found) == 1
    assert "final accelerometer bias estimate is 0.6" in found[0]


# ---- check 5: a rest the filter refuses ---------------------------------------------------------


def test_a_rest_refused_for_seconds_warns_and_the_summary_counts_the_candidates() -> None:
    """The MEMS roll check's seed 4 with a filter told nothing of the gyro's scale factor
    (``gyro_scale_std=0``, the default before): after the roll its tilt disagrees with the final
    rest's specific force beyond its own covariance, so its stillness test refuses that whole
    3 s rest (no zero-velocity update there). That is the only warning of the run."""
    log, _truth = simulate_case(get_check("roll"), 4)
    blind = NavSettings(eskf=EskfSettings(gyro_scale_std=0.0))
    traj, emitted = _navigate(log, "eskf", settings=blind)
    rest = traj.meta["rest_samples"]
    assert rest["longest_refused_s"] > PlausibilitySettings().refused_rest_max_s
    refused = [m for m in emitted if "filter refused" in m]
    assert len(refused) == 1
    assert emitted == refused
    assert refused[0].endswith(  # after the log's source name
        f"the rest detector saw {rest['longest_refused_s']:.2f} s of rest from t = "
        f"{rest['longest_refused_start_s']:.2f} s that the filter refused (its velocity or attitude "
        "disagrees with a rest): a steady motion, or a rest without its zero-velocity updates, "
        "and then the trajectory after it is suspect"
    )
    line = next(x for x in format_summary(run_summary(log, traj)).splitlines() if x.startswith("rest "))
    assert f"{rest['candidates']} candidate samples (detector): {rest['accepted']} accepted" in line
    assert f"{rest['rejected']} refused by the filter" in line
    limit = 2 * rest["longest_refused_s"]
    quiet = replace(blind, plausibility=PlausibilitySettings(refused_rest_max_s=limit))
    assert not [m for m in _navigate(log, "eskf", settings=quiet)[1] if "filter refused" in m]
    # the default (0.2 % scale noise, the MEMS model's) accepts that rest: no warning
    assert not _navigate(log, "eskf")[1]


@pytest.mark.parametrize("causal", [False, True])
@pytest.mark.parametrize("name", ["quad-minjerk", "quad-yaw-translate", "quad-legs-minjerk"])
def test_refusals_at_acceleration_peaks_do_not_warn(name: str, causal: bool) -> None:
    """The simulated minimum-jerk moves (MEMS, 20 seeds): there the detector's candidates at the
    acceleration peaks are rightly refused, for up to 1.8 s (the check's 2.5 s limit)."""
    longest = []
    for seed in range(20):
        traj, emitted = _navigate(simulate_case(get_check(name), seed)[0], "eskf", causal=causal)
        longest.append(traj.meta["rest_samples"]["longest_refused_s"])
        assert not [m for m in emitted if "filter refused" in m], (seed, emitted)
    assert max(longest) > 0.3  # there are refusals: short ones (0.58 s at most on legs-minjerk)


# ---- settings, the summary ---------------------------------------------------------------------


def test_settings_are_validated_and_can_switch_the_checks_off(translation: ImuLog) -> None:
    with pytest.raises(SettingsError, match="calib_noise_factor"):
        PlausibilitySettings(calib_noise_factor=0.0)
    with pytest.raises(SettingsError, match="stationary_share_max"):
        PlausibilitySettings(stationary_share_max=1.5)
    scaled = _with(translation, accel=1.05 * translation.accel_b_mps2)
    off = NavSettings(plausibility=PlausibilitySettings(enabled=False))
    assert _navigate(scaled, settings=off)[1] == []


def test_trajectory_from_another_log_is_refused(translation: ImuLog, legs: ImuLog) -> None:
    # alignment is by sample time: the same 100 Hz grid would pass, a shifted one does not
    shifted = ImuLog(legs.t_s + 0.005, legs.gyro_b_radps, legs.accel_b_mps2, legs.meta)
    with pytest.raises(ValueError, match="contiguous part of the log"):
        plausibility_warnings(shifted, imunav.navigate(translation, "raw"))


def test_summary_prints_the_warnings(translation: ImuLog) -> None:
    scaled = _with(translation, accel=1.05 * translation.accel_b_mps2)
    traj, emitted = _navigate(scaled)
    summary = run_summary(scaled, traj)
    assert summary["warnings"] == list(traj.meta["warnings"])
    text = format_summary(summary)
    assert f"warning    {emitted[0]}" in text.splitlines()


# ---- real data: no false alarm -----------------------------------------------------------------


def _real(path: Path) -> ImuLog:
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} not present (see SOURCES.md)")
    if not path.is_file():
        pytest.skip(f"{path} not present")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImuNavWarning)  # the reader's repairs (duplicate rows, a gap)
        return imunav.read(path)


@pytest.mark.realdata
def test_xio_short_walk_with_the_foot_preset_gives_no_warning() -> None:
    log = _real(DATA / "xio_gait_tracking_ngimu" / "short_walk.csv")
    foot = replace(get_preset("foot"), max_gap_periods=10.0)  # as the suite runs it
    for method in ("kf-zvc", "eskf"):
        assert _navigate(log, method, settings=foot)[1] == [], method


@pytest.mark.realdata
def test_xio_long_walk_warns_only_about_its_unsteady_calibration() -> None:
    """A true finding, not a false alarm: the foot is not still in the first second of the long walk.

    The automatic static period is 0-1.01 s; there the accelerometer std reaches 0.06-0.1 m/s^2
    (0.25-0.75 s) against 0.02-0.03 m/s^2 from 2 s on, and the gyro mean swings by 0.02 rad/s:
    its variance is 5x that of the quietest 1-s window (t = 4.3 s, the foot still standing).
    """
    log = _real(DATA / "xio_gait_tracking_ngimu" / "long_walk.csv")
    foot = replace(get_preset("foot"), max_gap_periods=10.0)
    emitted = _navigate(log, "kf-zvc", settings=foot)[1]
    assert len(emitted) == 1, emitted
    assert "noisier" in emitted[0]


@pytest.mark.realdata
def test_euroc_v1_01_with_eskf_gives_no_warning() -> None:
    # the largest margin used: the final gyro bias is 0.080 rad/s against 0.1 (EuRoC's true z bias
    # is ~4.3 deg/s), gravity 9.78 m/s^2, calibration noise 1.4x the quietest window's
    log = _real(DATA / "euroc_V1_01_easy" / "imu0_data.csv")
    assert _navigate(log, "eskf")[1] == []


@pytest.mark.realdata
def test_px4_bench_log_mostly_still_is_not_called_frozen() -> None:
    # 93 % at rest after calibration and turned by hand (2.4-6.3 s) for the rest: right, not frozen;
    # check 3 counts motion only among the samples taken as at rest
    log = _real(DATA / "px4_pyulog_samples" / "sample.ulg")
    bridged = NavSettings(max_gap_periods=20.0)  # as the suite runs it (6 logging gaps of 25-65 ms)
    for method in ("raw", "kf-zvc", "eskf"):
        assert _navigate(log, method, settings=bridged)[1] == [], method
