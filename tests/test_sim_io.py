"""write_simulation: EuRoC IMU csv, TUM and CSV truth, JSON settings; full-precision round trips."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from imunav.readers import read
from imunav.readers.truth import read_truth
from imunav.sim import SensorErrors, simulate, write_simulation
from imunav.sim.io import FILE_NAMES

EUROC_IMU_HEADER = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)
TRUTH_CSV_HEADER = "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary"


def test_write_simulation_files_and_full_precision(tmp_path: Path) -> None:
    log, truth = simulate("paper-translation", seed=7, jitter_std_s=0.001)
    paths = write_simulation(log, truth, tmp_path / "sim")
    assert [p.name for p in paths] == list(FILE_NAMES)
    imu_path, tum_path, csv_path, json_path = paths

    lines = imu_path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == EUROC_IMU_HEADER
    assert len(lines) == 714
    stamps = np.array([int(line.split(",", 1)[0]) for line in lines[1:]])
    np.testing.assert_array_equal(stamps, np.rint(log.t_s * 1e9).astype(np.int64))
    imu = np.loadtxt(imu_path, delimiter=",", comments="#")
    np.testing.assert_array_equal(imu[:, 1:4], log.gyro_b_radps)  # exact float64
    np.testing.assert_array_equal(imu[:, 4:7], log.accel_b_mps2)

    tum = np.loadtxt(tum_path, comments="#")
    assert truth.quat_wxyz is not None
    np.testing.assert_array_equal(tum[:, 0], truth.t_s)
    np.testing.assert_array_equal(tum[:, 1:4], truth.pos_w_m)
    np.testing.assert_array_equal(tum[:, 4:8], np.roll(truth.quat_wxyz, -1, axis=1))  # qx qy qz qw

    assert csv_path.read_text(encoding="utf-8").splitlines()[0] == TRUTH_CSV_HEADER
    table = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    assert truth.vel_w_mps is not None
    assert truth.euler_rad is not None
    np.testing.assert_array_equal(table[:, 4:7], truth.vel_w_mps)
    np.testing.assert_allclose(table[:, 7:10], truth.euler_rad, atol=1e-15)
    np.testing.assert_array_equal(table[:, 10].astype(bool), truth.meta["stationary"])

    def reject(constant: str) -> None:
        raise AssertionError(f"non-JSON constant {constant}")

    meta = json.loads(json_path.read_text(encoding="utf-8"), parse_constant=reject)
    assert meta["imu"]["seed"] == 7
    assert meta["imu"]["scenario"] == "paper-translation"
    assert len(meta["truth"]["drawn"]["gyro"]["bias0"]) == 3


def test_written_files_read_back_through_the_package_readers(tmp_path: Path) -> None:
    log, truth = simulate("quad-legs", errors=SensorErrors.clean(), seed=1)
    write_simulation(log, truth, tmp_path)
    back = read(tmp_path / "imu0.csv")
    np.testing.assert_allclose(back.t_s - back.t_s[0], log.t_s, atol=1e-9)
    # the package reader's fast float scanner is within 1 ulp (np.loadtxt above is exact)
    np.testing.assert_allclose(back.gyro_b_radps, log.gyro_b_radps, rtol=1e-15, atol=1e-300)
    np.testing.assert_allclose(back.accel_b_mps2, log.accel_b_mps2, rtol=1e-15, atol=1e-300)
    ref = read_truth(tmp_path / "truth.tum")
    np.testing.assert_allclose(ref.pos_w_m, truth.pos_w_m, rtol=1e-15, atol=1e-300)
    assert ref.quat_wxyz is not None
    assert truth.quat_wxyz is not None
    np.testing.assert_allclose(np.abs(np.sum(ref.quat_wxyz * truth.quat_wxyz, axis=1)), 1.0, atol=1e-12)
