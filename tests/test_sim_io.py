"""write_simulation: EuRoC IMU csv, TUM and CSV truth, JSON settings; full-precision round trips."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from imunav.sim import SensorErrors, simulate, write_simulation
from imunav.sim.io import EUROC_IMU_HEADER, TRUTH_CSV_HEADER


def test_write_simulation_round_trips(tmp_path: Path) -> None:
    log, truth = simulate("paper-translation", seed=7, jitter_std_s=0.001)
    paths = write_simulation(log, truth, tmp_path / "sim")
    assert {p.name for p in paths.values()} == {"imu0.csv", "truth.tum", "truth.csv", "simulation.json"}

    lines = paths["imu"].read_text(encoding="utf-8").splitlines()
    assert lines[0] == EUROC_IMU_HEADER
    assert len(lines) == 714
    stamps = np.array([int(line.split(",", 1)[0]) for line in lines[1:]])
    np.testing.assert_array_equal(stamps, np.rint(log.t_s * 1e9).astype(np.int64))
    imu = np.loadtxt(paths["imu"], delimiter=",", comments="#")
    np.testing.assert_array_equal(imu[:, 1:4], log.gyro_b_radps)  # %.17g: exact float64
    np.testing.assert_array_equal(imu[:, 4:7], log.accel_b_mps2)

    tum = np.loadtxt(paths["tum"])
    assert truth.quat_wxyz is not None
    np.testing.assert_array_equal(tum[:, 0], truth.t_s)
    np.testing.assert_array_equal(tum[:, 1:4], truth.pos_w_m)
    np.testing.assert_array_equal(tum[:, 4:8], np.roll(truth.quat_wxyz, -1, axis=1))  # qx qy qz qw

    assert paths["csv"].read_text(encoding="utf-8").splitlines()[0] == TRUTH_CSV_HEADER
    table = np.loadtxt(paths["csv"], delimiter=",", skiprows=1)
    assert truth.vel_w_mps is not None
    assert truth.euler_rad is not None
    np.testing.assert_array_equal(table[:, 4:7], truth.vel_w_mps)
    np.testing.assert_allclose(table[:, 7:10], truth.euler_rad, atol=1e-15)
    np.testing.assert_array_equal(table[:, 10].astype(bool), truth.meta["stationary"])

    meta = json.loads(paths["json"].read_text(encoding="utf-8"))
    assert meta["imu"]["seed"] == 7
    assert meta["imu"]["scenario"] == "paper-translation"
    assert len(meta["truth"]["drawn"]["gyro"]["bias0"]) == 3


def test_clean_errors_write_strict_json(tmp_path: Path) -> None:
    log, truth = simulate("roll", errors=SensorErrors.clean())
    paths = write_simulation(log, truth, tmp_path)

    def reject(constant: str) -> None:
        raise AssertionError(f"non-JSON constant {constant}")

    meta = json.loads(paths["json"].read_text(encoding="utf-8"), parse_constant=reject)
    assert meta["imu"]["errors"]["gyro"]["range"] == "inf"
