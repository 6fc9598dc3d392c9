"""Logs that never rest (issue 9 item 6): --no-static, --level-s, --imu-yaml."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

import imunav
from imunav.calibrate import assumed_calibration
from imunav.cli import main
from imunav.errors import CalibrationError, ImuNavWarning, SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.kalman.eskf import EskfSettings, initial_state
from imunav.kalman.eskf_kernels import C_P, X_BG
from imunav.noise import write_kalibr_yaml
from imunav.writers import write_euroc_imu


@pytest.fixture(scope="module")
def in_flight(tmp_path_factory: pytest.TempPathFactory) -> tuple[imunav.ImuLog, Path]:
    """A never-resting flight cut 10 s after take-off: it starts in motion (no static period)."""
    log, _truth = imunav.simulate("quad-long-flight", duration_s=40.0, seed=3)
    k = int(np.searchsorted(log.t_s, log.t_s[0] + 10.0))
    cut = log.slice(k)
    path = tmp_path_factory.mktemp("flight") / "imu0.csv"
    write_euroc_imu(cut, path)
    return imunav.read(path), path


def _run(*args: str | Path) -> tuple[int, str]:
    buf = io.StringIO()
    return main(["run", *map(str, args)], out=buf), buf.getvalue()


def test_assumed_calibration_levels_and_knows_no_bias(in_flight: tuple[imunav.ImuLog, Path]) -> None:
    log, _path = in_flight
    calib = assumed_calibration(log, 1.0, 2e-4, 2e-3)
    np.testing.assert_array_equal(calib.gyro_bias_b_radps, 0.0)
    assert calib.gravity_mps2 == STANDARD_GRAVITY_MPS2
    assert calib.n_samples == 2  # nothing is taken to be at rest
    fs = 1.0 / float(np.median(np.diff(log.t_s)))
    np.testing.assert_allclose(calib.gyro_var_b, (2e-4) ** 2 * fs, rtol=1e-12)
    np.testing.assert_allclose(calib.accel_var_b, (2e-3) ** 2 * fs, rtol=1e-12)
    head = log.accel_b_mps2[log.t_s <= log.t_s[0] + 1.0].mean(axis=0)
    np.testing.assert_allclose(calib.accel_mean_b_mps2, head, rtol=1e-12)
    with pytest.raises(SettingsError, match="levelling window"):
        assumed_calibration(log, 0.0, 2e-4, 2e-3)
    with pytest.raises(CalibrationError, match="too short"):
        assumed_calibration(log.slice(0, 2), 1.0, 2e-4, 2e-3)


def test_gyro_bias_prior_is_a_setting(in_flight: tuple[imunav.ImuLog, Path]) -> None:
    calib = assumed_calibration(in_flight[0], 1.0, 2e-4, 2e-3)
    tight = initial_state(calib, EskfSettings()).cov[C_P]
    loose = initial_state(calib, EskfSettings(gyro_bias_std_radps=0.01)).cov[C_P]
    assert tight[X_BG, X_BG] == pytest.approx(calib.gyro_var_b[0] / 2)  # the static period's var / n
    assert loose[X_BG, X_BG] == pytest.approx(1e-4)
    with pytest.raises(SettingsError, match="gyro_bias_std_radps"):
        EskfSettings(gyro_bias_std_radps=-1.0)


def test_a_flight_without_rest_runs_with_no_static(in_flight: tuple[imunav.ImuLog, Path]) -> None:
    log, path = in_flight
    # without the flag the smooth turn at the start (mostly about gravity, which an IMU cannot tell
    # from a bias) is taken for a static period: not silent, the bias is beyond any MEMS gyro's
    with pytest.warns(ImuNavWarning, match="gyro bias estimate"):
        imunav.navigate(log)
    code, out = _run(path, "--no-static", "--method", "eskf")
    assert code == 0
    assert "static     none (--no-static)" in out
    assert "nothing bounds the drift" in out
    assert "gyro bias  (+0.00000, +0.00000, +0.00000)" in out
    code, out = _run(path, "--no-static", "--method", "kf-zvc", "--level-s", "0.5")
    assert code == 0
    assert "levelled over the first 0.5 s" in out


def test_imu_yaml_gives_the_noise(in_flight: tuple[imunav.ImuLog, Path], tmp_path: Path) -> None:
    _log, path = in_flight
    yaml = write_kalibr_yaml(
        tmp_path / "imu.yaml",
        {
            "accelerometer_noise_density": 3e-3,
            "accelerometer_random_walk": 4e-4,
            "gyroscope_noise_density": 3e-4,
            "gyroscope_random_walk": 2e-5,
            "update_rate": 100.0,
        },
    )
    code, out = _run(path, "--no-static", "--imu-yaml", yaml)
    assert code == 0
    assert f"noise from {yaml}" in out
    fs = 100.0  # the simulated rate
    std = 3e-4 * np.sqrt(fs)
    assert f"noise std ({std:.5f}, {std:.5f}, {std:.5f}) rad/s" in out


def test_bad_combinations_are_one_line_errors(
    in_flight: tuple[imunav.ImuLog, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _log, path = in_flight
    for args, what in (
        (("--no-static", "--static", "0:1"), "exclude each other"),
        (("--imu-yaml", tmp_path / "missing.yaml"), "no such file"),
    ):
        code, _out = _run(path, *args)
        assert code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert what in err[0]
    with pytest.raises(SystemExit) as exc:  # argparse: a usage line, then the error
        _run(path, "--no-static", "--level-s", "-1")
    assert exc.value.code == 2
    assert "--level-s" in capsys.readouterr().err.strip().splitlines()[-1]
