"""Write a simulation to disk: EuRoC IMU csv, TUM and CSV ground truth, JSON settings.

``imunav.writers`` did not exist when this was written, so the three small writers here are
private to the simulator; they follow the formats exactly (EuRoC ``imu0/data.csv`` header with
integer nanosecond stamps; TUM ``t x y z qx qy qz qw``) so the package's readers read them back.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from imunav.frames import quat_wxyz_to_euler
from imunav.records import FloatArray, GroundTruth, ImuLog

EUROC_IMU_HEADER = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)
TRUTH_CSV_HEADER = "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary"

_FULL = "%.17g"  # round-trips every float64


def write_simulation(log: ImuLog, truth: GroundTruth, out_dir: str | Path) -> dict[str, Path]:
    """Write ``imu0.csv`` (EuRoC), ``truth.tum``, ``truth.csv`` and ``simulation.json`` into ``out_dir``.

    Parameters
    ----------
    log : ImuLog
        Simulated readings (body frame, rad/s and m/s^2).
    truth : GroundTruth
        Its ground truth (needs ``quat_wxyz`` and ``vel_w_mps``; ``meta["stationary"]`` is written
        as 0/1 when present, else 0 everywhere).
    out_dir : str or Path
        Created if missing; existing files of the same names are replaced.

    Returns
    -------
    dict
        ``{"imu": ..., "tum": ..., "csv": ..., "json": ...}`` paths written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "imu": out / "imu0.csv",
        "tum": out / "truth.tum",
        "csv": out / "truth.csv",
        "json": out / "simulation.json",
    }
    _write_euroc_imu(paths["imu"], log)
    _write_tum(paths["tum"], truth)
    _write_truth_csv(paths["csv"], truth)
    meta = {"imu": _jsonable(dict(log.meta)), "truth": _jsonable(dict(truth.meta))}
    meta["truth"].pop("stationary", None)  # already a column of truth.csv
    paths["json"].write_text(json.dumps(meta, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return paths


def stamps_ns(t_s: FloatArray) -> np.ndarray[Any, np.dtype[np.int64]]:
    """Integer nanosecond stamps of times in seconds (rounded to the nearest ns)."""
    return np.rint(np.asarray(t_s, dtype=np.float64) * 1e9).astype(np.int64)


def _write_euroc_imu(path: Path, log: ImuLog) -> None:
    ns = stamps_ns(log.t_s)
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(EUROC_IMU_HEADER + "\n")
        for k in range(len(log)):
            values = ",".join(_FULL % v for v in (*log.gyro_b_radps[k], *log.accel_b_mps2[k]))
            fh.write(f"{ns[k]},{values}\n")


def _write_tum(path: Path, truth: GroundTruth) -> None:
    if truth.quat_wxyz is None:
        raise ValueError("TUM ground truth needs an attitude: truth.quat_wxyz is None")
    q = truth.quat_wxyz
    table = np.column_stack([truth.t_s, truth.pos_w_m, q[:, 1], q[:, 2], q[:, 3], q[:, 0]])
    np.savetxt(path, table, fmt=_FULL, delimiter=" ", header="t x y z qx qy qz qw", comments="# ")


def _write_truth_csv(path: Path, truth: GroundTruth) -> None:
    if truth.quat_wxyz is None or truth.vel_w_mps is None:
        raise ValueError("truth.csv needs an attitude and a velocity (quat_wxyz, vel_w_mps)")
    n = len(truth)
    stationary = np.asarray(truth.meta.get("stationary", np.zeros(n, dtype=np.bool_)), dtype=np.bool_)
    euler = quat_wxyz_to_euler(truth.quat_wxyz)
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(TRUTH_CSV_HEADER + "\n")
        for k in range(n):
            values = ",".join(
                _FULL % v for v in (truth.t_s[k], *truth.pos_w_m[k], *truth.vel_w_mps[k], *euler[k])
            )
            fh.write(f"{values},{int(stationary[k])}\n")


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)  # strict JSON has no inf / nan
    return value
