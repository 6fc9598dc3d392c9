"""Write a simulation to disk with :mod:`imunav.writers`: EuRoC IMU csv, TUM and CSV truth, JSON settings."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imunav.frames import quat_wxyz_to_euler
from imunav.records import GroundTruth, ImuLog, Trajectory
from imunav.writers import write_csv, write_euroc_imu, write_summary, write_tum_truth

#: File names written by :func:`write_simulation`, in the order of the returned paths.
FILE_NAMES = ("imu0.csv", "truth.tum", "truth.csv", "simulation.json")


def write_simulation(log: ImuLog, truth: GroundTruth, out_dir: str | Path) -> list[Path]:
    """Write ``imu0.csv``, ``truth.tum``, ``truth.csv`` and ``simulation.json`` into ``out_dir``.

    Parameters
    ----------
    log : ImuLog
        Simulated readings (body frame, rad/s and m/s^2) -> ``imu0.csv``, EuRoC layout
        (``#timestamp [ns],w_RS_S_x [rad s^-1],...,a_RS_S_z [m s^-2]``, integer ns stamps).
    truth : GroundTruth
        Its ground truth (needs ``quat_wxyz`` and ``vel_w_mps``) -> ``truth.tum``
        (``t x y z qx qy qz qw``) and ``truth.csv``
        (``t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary``, the last 0/1
        from ``meta["stationary"]``, 0 where absent). Floats are written to full precision.
    out_dir : str or Path
        Created if missing; files of the same names are replaced.

    Returns
    -------
    list of Path
        The four files, in the order of :data:`FILE_NAMES`.
    """
    if truth.quat_wxyz is None or truth.vel_w_mps is None:
        raise ValueError("write_simulation needs a truth with attitude and velocity (quat_wxyz, vel_w_mps)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    imu_path, tum_path, csv_path, json_path = (out / name for name in FILE_NAMES)
    write_euroc_imu(log, imu_path)
    write_tum_truth(truth, tum_path)
    n = len(truth)
    stationary = np.asarray(truth.meta.get("stationary", np.zeros(n, dtype=np.bool_)), dtype=np.bool_)
    as_trajectory = Trajectory(
        truth.t_s,
        truth.pos_w_m,
        truth.vel_w_mps,
        quat_wxyz_to_euler(truth.quat_wxyz),
        stationary,
        method="truth",
    )
    write_csv(as_trajectory, csv_path)
    truth_meta = {k: v for k, v in truth.meta.items() if k != "stationary"}  # a column of truth.csv
    write_summary({"imu": dict(log.meta), "truth": truth_meta}, json_path)
    return [imu_path, tum_path, csv_path, json_path]
