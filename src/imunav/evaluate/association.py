"""Stage 1 of the evaluation, time association: the truth interpolated onto our times.

Positions are interpolated linearly, attitude by scipy ``Slerp``, over the time overlap only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from imunav.errors import EvaluationError
from imunav.frames import euler_to_rotation
from imunav.records import FloatArray, GroundTruth, Trajectory


def readonly(arr: NDArray[Any]) -> FloatArray:
    out = np.array(arr, dtype=np.float64, copy=True)
    out.flags.writeable = False
    return out


def rotation_from_wxyz(quat_wxyz: FloatArray) -> Rotation:
    return Rotation.from_quat(np.asarray(quat_wxyz, dtype=np.float64), scalar_first=True)


def vec3(x: FloatArray) -> tuple[float, float, float]:
    a = np.asarray(x, dtype=np.float64).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


@dataclass(frozen=True, eq=False)
class Association:
    """Trajectory samples inside the truth's time range, with the truth interpolated onto them.

    Attributes
    ----------
    index : (m,) int
        Indices of the trajectory samples used.
    t_s : (m,)
        Their times, s (the log's clock).
    pos_w_m : (m, 3)
        Our positions, world frame, m.
    rot_wb : Rotation, length m
        Our attitude.
    truth_pos_m : (m, 3)
        Truth positions interpolated linearly, truth frame, m.
    truth_rot : Rotation or None
        Truth attitude interpolated by Slerp, or None when the truth has none.
    """

    index: NDArray[np.intp]
    t_s: FloatArray
    pos_w_m: FloatArray
    rot_wb: Rotation
    truth_pos_m: FloatArray
    truth_rot: Rotation | None


def _range(t: FloatArray) -> str:
    return f"{t[0]:.6f}..{t[-1]:.6f} s"


def associate(traj: Trajectory, truth: GroundTruth) -> Association:
    """Interpolate ``truth`` onto the trajectory's times over their time overlap.

    Raises
    ------
    EvaluationError
        Fewer than 2 trajectory samples fall inside the truth's time range (the message names both).
    """
    t = traj.t_s
    lo_t, hi_t = truth.t_s[0], truth.t_s[-1]
    index = np.flatnonzero((t >= lo_t) & (t <= hi_t))
    if index.size < 2:
        raise EvaluationError(
            f"no time overlap between the trajectory ({_range(t)}) and the ground truth "
            f"({_range(truth.t_s)}); are both in the same clock (log time, not time from start)?"
        )
    tt = t[index]
    truth_pos = np.stack([np.interp(tt, truth.t_s, truth.pos_w_m[:, k]) for k in range(3)], axis=1)
    truth_rot = None
    if truth.quat_wxyz is not None:
        if truth.t_s.size < 2:
            raise EvaluationError("ground truth attitude needs at least 2 samples to interpolate")
        truth_rot = Slerp(truth.t_s, rotation_from_wxyz(truth.quat_wxyz))(tt)
    return Association(
        index=index,
        t_s=readonly(tt),
        pos_w_m=readonly(traj.pos_w_m[index]),
        rot_wb=euler_to_rotation(traj.euler_rad[index]),
        truth_pos_m=readonly(truth_pos),
        truth_rot=truth_rot,
    )


__all__ = ["Association", "associate", "readonly", "rotation_from_wxyz", "vec3"]
