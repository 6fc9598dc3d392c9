"""Writers: trajectories (TUM, csv), JSON summaries, and EuRoC IMU / TUM truth files for the simulator.

Floats are written with the fewest of 15-17 significant digits that read back to the same double
(:mod:`imunav._floattext`, numba; ``repr``'s length to within 0.1 %), so every file reads back
bit-for-bit, except EuRoC stamps, which are integer ns by the format. Trajectories are written in
chunks of 65536 rows: memory stays bounded and 10^7 poses take seconds (bench/writers.py).
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from imunav._floattext import format_rows
from imunav.errors import SettingsError
from imunav.readers.euroc import IMU_HEADER
from imunav.records import GroundTruth, ImuLog, Trajectory

__all__ = [
    "write",
    "write_csv",
    "write_euroc_imu",
    "write_ros2_bag",
    "write_summary",
    "write_tum",
    "write_tum_truth",
]

CSV_HEADER: Final = "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary"


def write(traj: Trajectory, path: str | Path) -> Path:
    """Write a trajectory, the format chosen by the suffix: ``.tum``/``.txt`` TUM, ``.csv`` csv.

    Parameters
    ----------
    traj : Trajectory
        The navigation result (world frame, see :mod:`imunav`).
    path : path-like
        Target file (overwritten).

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    SettingsError
        For another suffix (a ``ValueError`` too).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in {".tum", ".txt"}:
        return write_tum(traj, p)
    if suffix == ".csv":
        return write_csv(traj, p)
    raise SettingsError(trajectory_suffix_message(p))


TRAJECTORY_SUFFIXES: Final = (".tum", ".txt", ".csv")


def trajectory_suffix_message(p: Path) -> str:
    """Why ``p`` cannot take a trajectory (its suffix), in one line."""
    got = repr(p.suffix) if p.suffix else "no suffix"
    return f"cannot write a trajectory to {p}: use a .tum, .txt (TUM) or .csv suffix, got {got}"


def write_tum(traj: Trajectory, path: str | Path) -> Path:
    """TUM ``t x y z qx qy qz qw`` one pose a line, space separated (evo's order, scalar last).

    No header line, so ``evo_traj tum`` and ``evo_ape tum`` read it unchanged.
    """

    def rows(sl: slice) -> tuple[NDArray[np.float64], tuple[int, ...]]:
        quat = euler_zyx_to_quat_wxyz(traj.euler_rad[sl])
        return np.column_stack([traj.t_s[sl], traj.pos_w_m[sl], quat[:, 1:4], quat[:, 0]]), ()

    return _stream(Path(path), len(traj), rows, " ", header=None)


def euler_zyx_to_quat_wxyz(euler_rad: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n, 4) unit quaternions (w, x, y, z) of ``rot_wb = Rz(yaw) Ry(pitch) Rx(roll)``, closed form.

    The same rotation as :func:`imunav.frames.euler_to_quat_wxyz` (same sign, within 1 ulp; tested)
    at ~10x its speed (that one goes through scipy's Rotation): ``q = qz(yaw) * qy(pitch) * qx(roll)``.
    """
    half = 0.5 * np.asarray(euler_rad, dtype=np.float64)
    c, s = np.cos(half), np.sin(half)
    cr, cp, cy = c[:, 0], c[:, 1], c[:, 2]
    sr, sp, sy = s[:, 0], s[:, 1], s[:, 2]
    return np.column_stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def write_csv(traj: Trajectory, path: str | Path) -> Path:
    """CSV ``t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary`` (0/1).

    Then, where the trajectory has them (every ``navigate`` result), the validity columns
    ``unaided_s,pos_std_m,valid``: time since the last rest update, the 3-D position standard
    deviation (root sum of the three axes' variances), and the valid flag (0/1); then, where the
    trajectory has it (the error-state filter), ``vel_std_mps`` (the same for the velocity).
    """
    validity = traj.unaided_s is not None and traj.pos_std_m is not None and traj.valid is not None
    vel_std = validity and traj.vel_std_mps is not None

    def rows(sl: slice) -> tuple[NDArray[np.float64], tuple[int, ...]]:
        cols = [traj.t_s[sl], traj.pos_w_m[sl], traj.vel_w_mps[sl], traj.euler_rad[sl], traj.stationary[sl]]
        if validity:
            std = np.sqrt(np.sum(np.square(traj.pos_std_m[sl]), axis=1))  # type: ignore[index]
            cols += [traj.unaided_s[sl], std, traj.valid[sl]]  # type: ignore[index]
            if vel_std:
                cols.append(np.sqrt(np.sum(np.square(traj.vel_std_mps[sl]), axis=1)))  # type: ignore[index]
            return np.column_stack(cols), (10, 13)
        return np.column_stack(cols), (10,)

    header = (
        CSV_HEADER + (",unaided_s,pos_std_m,valid" if validity else "") + (",vel_std_mps" if vel_std else "")
    )
    return _stream(Path(path), len(traj), rows, ",", header=header)


def write_euroc_imu(log: ImuLog, path: str | Path) -> Path:
    """EuRoC ASL IMU csv: ``#timestamp [ns],w_RS_S_x [rad s^-1],...,a_RS_S_z [m s^-2]``.

    Stamps are integer ns, ``round(t_s * 1e9)``; reading back gives ``t_s`` to within the float64
    spacing of the stamp (2.4e-7 s for epoch times around 1.4e9 s, exact for times near 0).
    """
    p = Path(path)
    stamps = _seconds_to_ns(log.t_s).tolist()
    values = np.column_stack([log.gyro_b_radps, log.accel_b_mps2]).tolist()
    lines = [f"{s}," + ",".join(map(repr, row)) for s, row in zip(stamps, values, strict=True)]
    p.write_text(IMU_HEADER + "\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return p


def write_ros2_bag(
    log: ImuLog,
    path: str | Path,
    *,
    topic: str = "/imu",
    frame_id: str = "imu_link",
    storage: str = "sqlite3",
) -> Path:
    """A ROS 2 bag folder of ``sensor_msgs/msg/Imu`` messages, written with rosbags' own writer.

    Header stamps and record times are ``round(t_s * 1e9)`` ns; orientation is unknown (identity,
    covariance -1 in element 0, as REP 145 asks for an IMU without orientation). One message is
    serialised per sample (about 20 us each: fine for simulated logs, not for hours at 1 kHz).
    ``storage`` is ``"sqlite3"`` or ``"mcap"``.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    ty = store.types
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    unknown = np.zeros(9)
    unknown[0] = -1.0
    cov = np.zeros(9)
    stamps = _seconds_to_ns(log.t_s)
    p = Path(path)
    with Writer(p, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection(topic, "sensor_msgs/msg/Imu", typestore=store)
        for ns, w, a in zip(
            stamps.tolist(), log.gyro_b_radps.tolist(), log.accel_b_mps2.tolist(), strict=True
        ):
            header = ty["std_msgs/msg/Header"](
                stamp=ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
                frame_id=frame_id,
            )
            msg = ty["sensor_msgs/msg/Imu"](
                header=header,
                orientation=ty["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=unknown,
                angular_velocity=ty["geometry_msgs/msg/Vector3"](x=w[0], y=w[1], z=w[2]),
                angular_velocity_covariance=cov,
                linear_acceleration=ty["geometry_msgs/msg/Vector3"](x=a[0], y=a[1], z=a[2]),
                linear_acceleration_covariance=cov,
            )
            writer.write(conn, ns, store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
    return p


def write_tum_truth(truth: GroundTruth, path: str | Path) -> Path:
    """Ground truth as TUM ``t x y z qx qy qz qw`` (needs ``quat_wxyz``)."""
    if truth.quat_wxyz is None:
        raise SettingsError("a TUM file needs attitude: this GroundTruth has no quat_wxyz")
    q = truth.quat_wxyz
    table = np.column_stack([truth.t_s, truth.pos_w_m, q[:, 1:4], q[:, 0]])
    return _write_table(Path(path), table, " ", header=None)


def write_summary(summary: Mapping[str, Any], path: str | Path) -> Path:
    """Write a summary as JSON (numpy scalars and arrays become numbers and lists, NaN/inf become null).

    Parameters
    ----------
    summary : mapping
        Metrics, settings, meta. Keys are turned into strings.
    path : path-like
        Target ``.json`` file.
    """
    p = Path(path)
    p.write_text(json.dumps(to_jsonable(summary), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return p


def to_jsonable(value: Any) -> Any:  # noqa: PLR0911 - one branch per kind of value
    """Plain-Python, strict-JSON view of ``value`` (recursive)."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, list | tuple | set | frozenset):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "as_dict"):
        return to_jsonable(value.as_dict())
    return str(value)


def _seconds_to_ns(t_s: NDArray[np.float64]) -> NDArray[np.int64]:
    whole = np.floor(t_s)
    return whole.astype(np.int64) * 1_000_000_000 + np.rint((t_s - whole) * 1e9).astype(np.int64)


#: Rows built and formatted at a time: ~10 MB of arrays and text, whatever the trajectory's length.
CHUNK_ROWS: Final = 1 << 16
#: Threads that build and format chunks while the caller's thread writes (two: this is I/O next
#: to a navigation run, not a reason to take every core).
WRITER_THREADS: Final = min(2, os.cpu_count() or 1)

Rows = Callable[[slice], tuple[NDArray[np.float64], tuple[int, ...]]]


def _stream(p: Path, n: int, rows: Rows, sep: str, header: str | None) -> Path:
    """Write ``n`` rows made by ``rows(slice)`` (a float table and its integer columns) to ``p``.

    Chunks of :data:`CHUNK_ROWS` rows are built and formatted on :data:`WRITER_THREADS` threads
    (the formatting kernel releases the GIL) and written in order; at most one chunk per thread
    and the one being written are held, so memory stays bounded whatever ``n``.
    """

    def text(start: int) -> bytes:
        table, int_cols = rows(slice(start, start + CHUNK_ROWS))
        return b"".join(format_rows(table, sep, int_cols, chunk_rows=CHUNK_ROWS))

    with p.open("wb") as fh, ThreadPoolExecutor(max_workers=WRITER_THREADS) as pool:
        if header is not None:
            fh.write(header.encode() + b"\n")
        pending: deque[Future[bytes]] = deque()
        for start in range(0, n, CHUNK_ROWS):
            pending.append(pool.submit(text, start))
            if len(pending) > WRITER_THREADS:
                fh.write(pending.popleft().result())
        while pending:
            fh.write(pending.popleft().result())
    return p


def _write_table(p: Path, table: NDArray[np.float64], sep: str, header: str | None) -> Path:
    return _stream(p, table.shape[0], lambda sl: (table[sl], ()), sep, header)
