"""PX4 attitude reference from a ULog: EKF2's ``vehicle_attitude`` as a :class:`GroundTruth`.

It is an estimate, not truth; the real-data suite uses it as the attitude reference of a bench log.
pyulog is imported inside :func:`read_px4_attitude_truth`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from imunav.errors import ReaderError
from imunav.records import GroundTruth


def read_px4_attitude_truth(path: str | Path) -> GroundTruth:
    """EKF2's ``vehicle_attitude`` as imunav attitude: world NWU (z up), body FLU.

    PX4's ``q`` is (w, x, y, z) of ``R_ned_frd``. With ``D = diag(1, -1, -1)`` (a rotation of 180 deg
    about x, mapping NED to NWU and FRD to FLU) our ``rot_wb = D R_ned_frd D``. Position is set to 0
    (the log is on a bench; EKF2's horizontal position is invalid without GPS). Repeated
    timestamps keep their first sample.

    Parameters
    ----------
    path : str or Path
        A PX4 ``.ulg`` file.

    Returns
    -------
    GroundTruth
        ``t_s`` (n,) in the log clock (s), ``pos_w_m`` (n, 3) zeros, ``quat_wxyz`` (n, 4).

    Raises
    ------
    ReaderError
        The log has no ``vehicle_attitude`` topic.
    """
    from pyulog import ULog

    p = Path(path)
    ulog = ULog(str(p), ["vehicle_attitude"])
    found = [d for d in ulog.data_list if d.name == "vehicle_attitude"]
    if not found:
        raise ReaderError(f"{p}: no vehicle_attitude topic in the ULog")
    data = found[0].data
    t_s = np.asarray(data["timestamp"], dtype=np.float64) / 1e6
    q = np.column_stack([np.asarray(data[f"q[{k}]"], dtype=np.float64) for k in range(4)])
    d = Rotation.from_euler("x", math.pi)
    rot = d * Rotation.from_quat(q, scalar_first=True) * d
    keep = np.concatenate(([True], np.diff(t_s) > 0))
    return GroundTruth(
        t_s=t_s[keep],
        pos_w_m=np.zeros((int(keep.sum()), 3)),
        quat_wxyz=rot.as_quat(scalar_first=True)[keep],
        meta={"source": f"{p.name} vehicle_attitude (PX4 EKF2)", "frame": "NED/FRD converted to NWU/FLU"},
    )


__all__ = ["read_px4_attitude_truth"]
