"""EuRoC MAV (ETH ASL) layout: the IMU csv, the dataset folder, and the header the writers use.

``mav0/imu0/data.csv``: ``#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],
a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]`` - stamps in integer ns, rates of the sensor
frame S (taken as imunav's body frame), specific force including gravity.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

from imunav.errors import ReaderError

IMU_HEADER: Final = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)

#: Where the IMU csv and the state ground truth live inside a dataset folder.
IMU_CANDIDATES: Final = ("mav0/imu0/data.csv", "imu0/data.csv")
TRUTH_CANDIDATES: Final = (
    "mav0/state_groundtruth_estimate0/data.csv",
    "state_groundtruth_estimate0/data.csv",
    "mav0/vicon0/data.csv",
    "vicon0/data.csv",
)


def is_euroc_folder(folder: Path) -> bool:
    """True when ``folder`` holds ``mav0/imu0/data.csv`` or ``imu0/data.csv``."""
    return any((folder / c).is_file() for c in IMU_CANDIDATES)


def find_in_folder(folder: Path, candidates: tuple[str, ...], what: str) -> Path:
    """The first of ``candidates`` inside ``folder``, or ReaderError naming what was looked for."""
    for c in candidates:
        if (folder / c).is_file():
            return folder / c
    raise ReaderError(f"{folder}: a folder without {what} ({' or '.join(candidates)})")
