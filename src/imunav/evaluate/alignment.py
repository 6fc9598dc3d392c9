"""Stage 2 of the evaluation, frame alignment: the truth moved into *our* world frame.

``"origin-yaw"`` (default): position origin and yaw at the first associated sample; ``"se3"``:
Umeyama rotation + translation over the whole run; ``"none"``: the truth as given.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from imunav.errors import EvaluationError
from imunav.evaluate.association import Association, readonly
from imunav.records import FloatArray

Alignment = Literal["origin-yaw", "se3", "none"]
ALIGNMENTS: tuple[str, ...] = get_args(Alignment)


def yaw_offset(rot_ours: Rotation, rot_truth: Rotation) -> FloatArray:
    """Rotation angle(s) ``d`` about world z that best map truth attitude onto ours, rad.

    ``Rz(d)`` maximises ``trace(Rz(d).T @ rot_ours @ rot_truth.T)`` (closed form
    ``d = atan2(M10 - M01, M00 + M11)``); when roll and pitch agree it is exactly the yaw
    difference, and unlike an Euler-yaw difference it stays defined near pitch +-90 deg.
    Shape () for single rotations, (n,) for stacks.
    """
    m = np.asarray((rot_ours * rot_truth.inv()).as_matrix(), dtype=np.float64)
    return np.asarray(np.arctan2(m[..., 1, 0] - m[..., 0, 1], m[..., 0, 0] + m[..., 1, 1]), dtype=np.float64)


def umeyama(src_m: FloatArray, dst_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares rigid alignment (rotation + translation, no scale; Umeyama 1991).

    Parameters
    ----------
    src_m, dst_m : (n, 3)
        Corresponding points, m.

    Returns
    -------
    rot : (3, 3)
        Proper rotation (det +1).
    trans_m : (3,)
        Such that ``rot @ src + trans`` best matches ``dst`` (sum of squared distances).

    Raises
    ------
    EvaluationError
        Fewer than 3 points, or points on (nearly) one line: the rotation is not determined.
    """
    src = np.asarray(src_m, dtype=np.float64)
    dst = np.asarray(dst_m, dtype=np.float64)
    if src.shape != dst.shape or src.ndim != 2 or src.shape[1] != 3:
        raise ValueError(f"expected two (n, 3) point sets, got {src.shape} and {dst.shape}")
    if src.shape[0] < 3:
        raise EvaluationError(f"se3 alignment needs at least 3 points, got {src.shape[0]}")
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    cov = (dst - mu_d).T @ (src - mu_s) / src.shape[0]
    u, s, vt = np.linalg.svd(cov)
    if s[1] <= 1e-12 * max(s[0], 1e-300):
        raise EvaluationError(
            "se3 alignment is undetermined: the trajectory is (nearly) a point or a straight line; "
            "use alignment='origin-yaw'"
        )
    sign = np.ones(3)
    sign[2] = np.sign(np.linalg.det(u) * np.linalg.det(vt)) or 1.0
    rot = u @ np.diag(sign) @ vt
    return np.asarray(rot, dtype=np.float64), np.asarray(mu_d - rot @ mu_s, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Aligned:
    """Truth moved into our world frame: ``p' = rot @ p + trans``, ``rot_wb' = rot * rot_wb``."""

    alignment: str
    note: str
    rot: FloatArray
    trans_m: FloatArray
    truth_pos_m: FloatArray
    truth_rot: Rotation | None


def align(assoc: Association, alignment: Alignment = "origin-yaw") -> Aligned:
    """Align the associated truth to our world frame.

    ``origin-yaw``: translation and a rotation about world z only, so that at the first associated
    sample the truth's position equals ours and its yaw equals ours (:func:`yaw_offset`). Without
    truth attitude only the origin is aligned (said in ``note``).
    ``se3``: :func:`umeyama` over all associated positions (attitude rotated with it).
    ``none``: the truth as given.
    """
    if alignment not in ALIGNMENTS:
        raise ValueError(f"alignment must be one of {', '.join(ALIGNMENTS)}, got {alignment!r}")
    note = ""
    if alignment == "none":
        rot, trans = np.eye(3), np.zeros(3)
    elif alignment == "se3":
        rot, trans = umeyama(assoc.truth_pos_m, assoc.pos_w_m)
        note = "Umeyama rotation+translation of positions (hides tilt and heading drift)"
    else:
        if assoc.truth_rot is None:
            d = 0.0
            note = "truth has no attitude: origin aligned, yaw not"
        else:
            d = float(yaw_offset(assoc.rot_wb[0], assoc.truth_rot[0]))
            note = f"yaw offset {np.degrees(d):.3f} deg"
        rot = np.asarray(Rotation.from_euler("z", d).as_matrix(), dtype=np.float64)
        trans = assoc.pos_w_m[0] - rot @ assoc.truth_pos_m[0]
    pos = assoc.truth_pos_m @ rot.T + trans
    truth_rot = None if assoc.truth_rot is None else Rotation.from_matrix(rot) * assoc.truth_rot
    return Aligned(
        alignment=alignment,
        note=note,
        rot=readonly(rot),
        trans_m=readonly(trans),
        truth_pos_m=readonly(pos),
        truth_rot=truth_rot,
    )


__all__ = ["ALIGNMENTS", "Aligned", "Alignment", "align", "umeyama", "yaw_offset"]
