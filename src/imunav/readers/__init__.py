"""Readers: every IMU log and ground-truth file imunav reads, behind :func:`read` and :func:`read_truth`.

=================================  ==========================================================
Input                              Recognised by
=================================  ==========================================================
EuRoC ASL IMU csv / folder         ``#timestamp [ns],w_RS_S_x ...`` header; ``mav0/imu0/data.csv``
csv with a header                  column names (+ units in ``[..]``/``(..)``/``_unit``) or flags
ROS 1 ``.bag``                     ``#ROSBAG V2.0`` magic / ``.bag``
ROS 2 bag                          folder with ``metadata.yaml``; ``.db3`` / ``.mcap`` file
PX4 ULog                           ``ULog`` magic / ``.ulg`` (``sensor_combined``, FRD -> FLU)
MAVLink telemetry log              ``.tlog`` (``HIGHRES_IMU`` / ``SCALED_IMU`` / ``RAW_IMU``, FRD -> FLU)
=================================  ==========================================================

Every problem with the input is a :class:`~imunav.errors.ReaderError` (units:
:class:`~imunav.errors.UnitsError`) with one line naming the file and what is wrong. Safe repairs
(a truncated last line, exact repeated rows) warn with :class:`~imunav.errors.ImuNavWarning` and
are listed in ``meta["warnings"]``; gaps are listed in ``meta["gaps"]``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

from imunav.errors import ReaderError, SettingsError, UnitsError
from imunav.readers.euroc import IMU_CANDIDATES, find_in_folder, is_euroc_folder
from imunav.readers.truth import read_truth
from imunav.readers.units import FLAGS, Kind, user_unit
from imunav.records import ImuLog

__all__ = ["detect_format", "read", "read_truth"]

_MAGIC: Final = {
    b"#ROSBAG V2.0": "rosbag",
    b"SQLite format 3\x00": "rosbag",
    b"\x89MCAP": "rosbag",
    b"ULog\x01\x12\x35": "ulog",
}
#: Formats known by the suffix alone (no magic, or a magic some writers leave out).
_SUFFIX_KINDS: Final = {".bag": "rosbag", ".db3": "rosbag", ".mcap": "rosbag", ".tlog": "mavlink"}
#: Units fixed by the format (message definition / ULog field names).
_FIXED_UNITS: Final[dict[str, dict[Kind, str]]] = {
    "rosbag": {"gyro": "rad/s", "accel": "m/s2"},
    "ulog": {"gyro": "rad/s", "accel": "m/s2"},
    "mavlink": {"gyro": "rad/s", "accel": "m/s2"},
}


def detect_format(path: str | Path) -> tuple[str, Path]:
    """Which reader a path needs: ``("csv" | "rosbag" | "ulog" | "mavlink", file or folder to open)``.

    Content decides before the suffix (a ``.txt`` EuRoC csv, a ULog without ``.ulg``). Folders: a ROS 2
    bag (``metadata.yaml``), a EuRoC folder (``mav0/imu0/data.csv`` or ``imu0/data.csv``), or a folder
    holding exactly one ``.db3``/``.mcap`` file.
    """
    if not isinstance(path, str | os.PathLike):
        raise SettingsError(f"expected a file or folder path (str or Path), got {type(path).__name__}")
    p = Path(path)
    if not p.exists():
        raise ReaderError(f"{p}: no such file or folder")
    if p.is_dir():
        if (p / "metadata.yaml").is_file():
            return "rosbag", p
        if is_euroc_folder(p):
            return "csv", find_in_folder(p, IMU_CANDIDATES, "an IMU csv")
        stores = [c for c in p.iterdir() if c.suffix in {".db3", ".mcap"}]
        if len(stores) == 1:
            return "rosbag", stores[0]
        raise ReaderError(
            f"{p}: a folder that is neither a EuRoC folder (mav0/imu0/data.csv) "
            "nor a ROS 2 bag (metadata.yaml)"
        )
    try:
        with p.open("rb") as fh:
            head = fh.read(16)
    except OSError as err:
        raise ReaderError(f"{p}: cannot read ({err.strerror or err})") from err
    for magic, kind in _MAGIC.items():
        if head.startswith(magic):
            return kind, p
    if (by_suffix := _SUFFIX_KINDS.get(p.suffix.lower())) is not None:  # a .tlog has no magic
        if not head:
            raise ReaderError(f"{p}: file is empty")
        return by_suffix, p
    if p.suffix.lower() == ".ulg":
        if not head:
            raise ReaderError(f"{p}: file is empty")
        raise ReaderError(f"{p}: not a ULog (no ULog header)")
    return "csv", p


def read(
    path: str | Path,
    *,
    time_units: str | None = None,
    gyro_units: str | None = None,
    accel_units: str | None = None,
    topic: str | None = None,
    multi_id: int | None = None,
    rate_hz: float | None = None,
    on_duplicate: str = "error",
    imu_id: int | None = None,
) -> ImuLog:
    """Read an IMU log, picking the reader from the content (then the suffix) of ``path``.

    Parameters
    ----------
    path : path-like
        EuRoC csv or folder, csv with a header, ROS 1 ``.bag``, ROS 2 bag (folder, ``.db3``,
        ``.mcap``), PX4 ``.ulg`` or MAVLink ``.tlog``.
    time_units : {"s", "ms", "us", "ns"}, optional
        CSV only: unit of the time column when the header does not write it (CLI ``--time-units``).
    gyro_units : {"rad/s", "deg/s"}, optional
        CSV: unit of the gyro columns (``--gyro-units``). Bags/ULog are rad/s; a different value raises.
    accel_units : {"m/s2", "g"}, optional
        CSV: unit of the accelerometer columns (``--accel-units``). Bags/ULog are m/s^2.
    topic : str, optional
        ROS bags: the ``sensor_msgs/Imu`` topic (needed when there are several).
    multi_id : int, optional
        ULog: the ``sensor_combined`` instance (needed when there are several).
    rate_hz : float, optional
        CSV without a time column: the sample rate, Hz (CLI ``--rate``); times are ``k / rate_hz``.
    on_duplicate : {"error", "first", "mean"}
        Samples repeating a time stamp with different readings: raise (default), keep the first,
        or average them (CLI ``--on-duplicate``); exact repeated rows are always dropped.
    imu_id : int, optional
        MAVLink ``.tlog``: which IMU (default the lowest id in the log).

    Returns
    -------
    ImuLog
        ``t_s`` (n,) s, ``gyro_b_radps`` (n, 3) rad/s, ``accel_b_mps2`` (n, 3) m/s^2 (specific
        force) in the body frame x forward, y left, z up; ``meta`` says where it came from.

    Raises
    ------
    ReaderError
        The file cannot be read (one line naming the file and the problem).
    UnitsError
        Units unknown (names the flags to give) or contradicting the file.
    SettingsError
        An option that does not apply to this kind of file (``topic`` for a csv, ...).
    """
    kind, target = detect_format(path)
    given: dict[Kind, str | None] = {"time": time_units, "gyro": gyro_units, "accel": accel_units}
    if kind != "rosbag" and topic is not None:
        raise SettingsError(f"{target}: topic={topic!r} applies to ROS bags only, this is a {kind} file")
    if kind != "ulog" and multi_id is not None:
        raise SettingsError(
            f"{target}: multi_id={multi_id!r} applies to ULog files only, this is a {kind} file"
        )
    if kind != "csv" and rate_hz is not None:
        raise SettingsError(
            f"{target}: a sample rate (--rate) is for csv files without a time column; "
            f"a {kind} file has its own stamps"
        )
    if kind != "mavlink" and imu_id is not None:
        raise SettingsError(
            f"{target}: imu_id={imu_id!r} applies to MAVLink logs only, this is a {kind} file"
        )
    if kind == "csv":
        from imunav.readers.csvlog import read_csv

        return read_csv(
            target,
            time_units=time_units,
            gyro_units=gyro_units,
            accel_units=accel_units,
            rate_hz=rate_hz,
            on_duplicate=on_duplicate,
        )
    _check_fixed_units(target, kind, given)
    if kind == "rosbag":
        from imunav.readers.rosbag import read_rosbag

        return read_rosbag(target, topic=topic, on_duplicate=on_duplicate)
    if kind == "mavlink":
        from imunav.readers.mavlink import read_tlog

        return read_tlog(target, imu_id=imu_id, on_duplicate=on_duplicate)
    from imunav.readers.ulog import read_ulog

    return read_ulog(target, multi_id=multi_id, on_duplicate=on_duplicate)


def _check_fixed_units(target: Path, kind: str, given: dict[Kind, str | None]) -> None:
    if given["time"] is not None:
        raise UnitsError(
            f"{target}: {FLAGS['time']} does not apply to a {kind} file (its stamps have a fixed unit)"
        )
    for k, fixed in _FIXED_UNITS[kind].items():
        unit = user_unit(k, given[k])
        if unit is not None and unit != fixed:
            raise UnitsError(
                f"{target}: {FLAGS[k]} {unit} contradicts the {kind} format, which is in {fixed}"
            )
