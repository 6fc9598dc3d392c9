"""Allan deviation and noise fits: the estimator against its plain form, known densities, Kalibr yaml, CLI.

Tolerances on the 3-hour static logs (100 Hz, white noise + bias random walk, crossover tau_c =
sqrt(3) N / K of 17-70 s):

* white-noise density N, 10 % (the issue's bar): N comes from tau <= ~10 s, where there are >= 10^3
  clusters; the overlapping ADEV's relative std there is ~1 / sqrt(2 edf) < 2 %, and the fit's bias
  from the random-walk term is removed by subtracting it. Observed: < 0.5 %.
* random walk K, 40 % (the issue's bar): K comes from tau_c .. T / 4, where there are 10^2 .. 4
  clusters; the relative std of sigma^2 at tau is about sqrt(2 / edf) with edf ~ T / tau, so the
  well-weighted points (tau ~ 3 tau_c, ~50 clusters) give K to ~10 % (1 sigma). Over 12 seeds of the
  gyro case the std of K / K_true - 1 was 11 % and the worst 21 %: 40 % is ~3.6 sigma.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from imunav.cli import main
from imunav.errors import SettingsError
from imunav.noise import (
    KALIBR_KEYS,
    allan_deviation,
    analyse,
    fit_axis,
    read_kalibr_yaml,
    tau_grid,
    write_kalibr_yaml,
)
from imunav.records import ImuLog

RATE_HZ = 100.0
DT = 1.0 / RATE_HZ
# per axis: gyro N rad/s/sqrt(Hz), K rad/s^2/sqrt(Hz); accel N m/s^2/sqrt(Hz), K m/s^3/sqrt(Hz)
GYRO_N = np.array([2e-4, 1.5e-4, 3e-4])
GYRO_K = np.array([1e-5, 5e-6, 2e-5])
ACCEL_N = np.array([2e-3, 1e-3, 3e-3])
ACCEL_K = np.array([1e-4, 1e-4, 1e-4])


def _noise(rng: np.random.Generator, n: int, white: np.ndarray, walk: np.ndarray) -> np.ndarray:
    """White noise of density ``white`` plus a random walk of density ``walk``, (n, 3)."""
    w = white / math.sqrt(DT) * rng.standard_normal((n, 3))
    b = np.cumsum(walk * math.sqrt(DT) * rng.standard_normal((n, 3)), axis=0)
    return w + b


def static_log(hours: float, seed: int = 0) -> ImuLog:
    n = int(hours * 3600 * RATE_HZ)
    rng = np.random.default_rng(seed)
    gyro = np.array([0.01, -0.02, 0.005]) + _noise(rng, n, GYRO_N, GYRO_K)
    accel = np.array([0.1, -0.05, 9.81]) + _noise(rng, n, ACCEL_N, ACCEL_K)
    return ImuLog(np.arange(n) * DT, gyro, accel, {"source": "test"})


@pytest.fixture(scope="module")
def three_hours() -> ImuLog:
    return static_log(3.0)


def _plain_oadev(y: np.ndarray, tau0: float, m: np.ndarray) -> np.ndarray:
    """The overlapping Allan deviation written out (IEEE 952 / NIST SP 1065 eq. 11), no cumsum."""
    out = []
    for mi in m.astype(int):
        means = np.convolve(y, np.ones(mi) / mi, mode="valid")  # every overlapping cluster mean
        diffs = means[mi:] - means[:-mi]
        out.append(math.sqrt(0.5 * float(np.mean(diffs**2))))
    del tau0
    return np.array(out)


def test_allan_deviation_matches_the_plain_estimator() -> None:
    y = np.random.default_rng(1).standard_normal(5000) * 0.3 + np.linspace(0, 1, 5000)
    m = tau_grid(y.size)
    curve = allan_deviation(y, 0.01, m)
    np.testing.assert_allclose(curve.adev, _plain_oadev(y, 0.01, m), rtol=1e-9)
    np.testing.assert_allclose(curve.tau_s, m * 0.01)
    assert curve.tau_s[0] == 0.01
    assert m.max() == (y.size - 1) // 2


def test_white_noise_deviation_falls_as_one_over_sqrt_tau() -> None:
    # sigma(tau) = s / sqrt(m) for white samples of std s; at m <= 100 (>= 2000 clusters) the
    # estimate's relative std is < 3 %: bound 10 %.
    s = 0.05
    curve = allan_deviation(np.random.default_rng(2).standard_normal(200_000) * s, DT)
    m = curve.tau_s / DT
    short = m <= 100
    np.testing.assert_allclose(curve.adev[short], s / np.sqrt(m[short]), rtol=0.1)
    fit = fit_axis(curve)
    assert fit.found["white"]
    assert fit.white == pytest.approx(s * math.sqrt(DT), rel=0.02)


def test_three_hour_log_gives_densities_within_10_and_random_walks_within_40_percent(
    three_hours: ImuLog,
) -> None:
    result = analyse(three_hours)
    assert result.rate_hz == pytest.approx(RATE_HZ)
    for axes, n_true, k_true in ((result.gyro, GYRO_N, GYRO_K), (result.accel, ACCEL_N, ACCEL_K)):
        for j, fit in enumerate(axes):
            assert fit.found["white"], fit.notes
            assert fit.found["random_walk"], fit.notes
            assert fit.white == pytest.approx(n_true[j], rel=0.10)
            assert fit.random_walk == pytest.approx(k_true[j], rel=0.40)
            # white noise + random walk: the minimum is near the crossover sqrt(3) N / K
            crossover = math.sqrt(3.0) * n_true[j] / k_true[j]
            assert crossover / 3 < fit.tau_bias_instability_s < crossover * 3
    kalibr = result.kalibr()
    assert kalibr["gyroscope_noise_density"] == pytest.approx(np.sqrt(np.mean(GYRO_N**2)), rel=0.1)
    assert kalibr["accelerometer_random_walk"] == pytest.approx(1e-4, rel=0.4)
    assert kalibr["update_rate"] == pytest.approx(100.0)
    assert not result.notes


def test_short_log_says_the_random_walk_region_is_missing_and_bounds_it() -> None:
    log = static_log(60.0 / 3600.0, seed=3)  # 60 s: usable tau <= 15 s, below the crossovers
    result = analyse(log)
    for axes, k_true in ((result.gyro, GYRO_K), (result.accel, ACCEL_K)):
        for j, fit in enumerate(axes):
            assert fit.found["white"]
            assert not fit.found["random_walk"]
            assert any("+1/2" in note for note in fit.notes)
            assert fit.random_walk >= k_true[j]  # sigma^2 >= K^2 tau / 3: an upper bound
    assert any("log too short" in note for note in result.notes)


def test_kalibr_yaml_roundtrip_and_exact_keys(tmp_path: Path, three_hours: ImuLog) -> None:
    result = analyse(
        ImuLog(
            three_hours.t_s[:200_000],
            three_hours.gyro_b_radps[:200_000],
            three_hours.accel_b_mps2[:200_000],
            {},
        )
    )
    path = write_kalibr_yaml(tmp_path / "imu.yaml", result)
    keys = [line.split(":")[0] for line in path.read_text().splitlines() if line and not line.startswith("#")]
    assert keys == list(KALIBR_KEYS)
    back = read_kalibr_yaml(path)
    for key, value in result.kalibr().items():
        assert back[key] == pytest.approx(value, rel=1e-8)


def test_read_kalibr_yaml_accepts_kalibrs_own_file_and_rejects_bad_ones(tmp_path: Path) -> None:
    kalibr = tmp_path / "kalibr.yaml"
    kalibr.write_text(
        "#Accelerometers\naccelerometer_noise_density: 1.86e-03   #Noise density (continuous-time)\n"
        "accelerometer_random_walk:   4.33e-04\n\n#Gyroscopes\ngyroscope_noise_density: 1.87e-04\n"
        "gyroscope_random_walk: 2.66e-05\n\nrostopic: /imu0\nupdate_rate: 200.0\n"
    )
    assert read_kalibr_yaml(kalibr) == {
        "accelerometer_noise_density": 1.86e-03,
        "accelerometer_random_walk": 4.33e-04,
        "gyroscope_noise_density": 1.87e-04,
        "gyroscope_random_walk": 2.66e-05,
        "update_rate": 200.0,
    }
    for text, match in (
        ("- 1\n- 2\n", "mapping"),
        ("update_rate: 200\n", "missing"),
        (kalibr.read_text().replace("200.0", "fast"), "positive number"),
        ("a: [1,\n", "YAML"),
    ):
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(SettingsError, match=match):
            read_kalibr_yaml(bad)


def test_bad_inputs() -> None:
    with pytest.raises(SettingsError, match="3 samples"):
        allan_deviation(np.zeros(2), 0.01)
    with pytest.raises(SettingsError, match="tau0_s"):
        allan_deviation(np.zeros(10), 0.0)
    with pytest.raises(SettingsError, match="cluster sizes"):
        allan_deviation(np.zeros(10), 0.01, [5])
    with pytest.raises(SettingsError, match="long static log"):
        analyse(static_log(0.5 / 3600.0))


def test_cli_noise_writes_kalibr_yaml_and_plots(tmp_path: Path) -> None:
    from imunav import sim
    from imunav.writers import write_euroc_imu

    log, _truth = sim.simulate("hover-still", duration_s=300.0, seed=4)  # MEMS errors, 100 Hz
    write_euroc_imu(log, tmp_path / "imu0.csv")
    out = tmp_path / "imu.yaml"
    assert main(["noise", str(tmp_path / "imu0.csv"), "-o", str(out), "--plot", str(tmp_path / "fig")]) == 0
    values = read_kalibr_yaml(out)
    errors = sim.SensorErrors()
    # the simulator's white noise is a per-sample std: density = std * sqrt(dt) (RMS over axes)
    gyro_n = float(np.sqrt(np.mean(np.square(errors.gyro.noise_std)))) * math.sqrt(0.01)
    accel_n = float(np.sqrt(np.mean(np.square(errors.accel.noise_std)))) * math.sqrt(0.01)
    assert values["gyroscope_noise_density"] == pytest.approx(gyro_n, rel=0.1)
    assert values["accelerometer_noise_density"] == pytest.approx(accel_n, rel=0.1)
    assert values["update_rate"] == pytest.approx(100.0)
    assert (tmp_path / "fig" / "allan_gyro.png").stat().st_size > 10_000
    assert (tmp_path / "fig" / "allan_accel.png").stat().st_size > 10_000


def test_cli_noise_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["noise", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "imu.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("imunav: error:")
    assert len(err.strip().splitlines()) == 1
