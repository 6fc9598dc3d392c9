"""Fit a rotor-drag model (:class:`~imunav.drag.DragModel`) to a flight with a reference trajectory.

What is fitted, from block means (``block_s``, the filter's covariance period) of the IMU's
specific force ``f_b``, its rate ``omega_b`` and the reference velocity in the IMU frame ``v_b``,
over the airborne part of the flight (from the reference's take-off to its landing, 1 s margins):

1. the thrust axis ``z_r``: the direction of the mean specific force in flight, less the lever-arm
   and drag terms of the fit below (three passes); the in-plane mean of the specific force
   (accelerometer bias and thrust-axis tilt look alike) thus ends up in the axis;
2. in the plane normal to it (any orthonormal basis ``e1, e2``), by linear least squares,
   ``f_plane = M v_plane + E (alpha x r + omega x (omega x r)) + c``: the 2 x 2 drag matrix ``M``,
   the lever arm ``r`` (3) and a per-flight offset ``c`` (accelerometer bias and a thrust-axis
   misalignment look alike; it is not kept: the filter estimates its own bias). The CoM velocity
   ``v_b - omega x r`` depends on ``r``: two passes;
3. the rotor axes and mu_x, mu_y from the eigen-decomposition of ``(M + M^T) / 2`` (a drag matrix
   is symmetric negative definite in the rotor frame); the rotor x axis is the eigenvector nearest
   the first IMU axis (x, else y) that is not the thrust-like one (``fit`` names it).

The reference velocity is :meth:`~imunav.records.GroundTruth.velocity_at` (its own, or central
differences of its positions); its attitude is slerped to the IMU's times.
The angular acceleration is the central difference of the block-mean rate.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from imunav.drag import DragModel
from imunav.errors import CalibrationError
from imunav.frames import skew
from imunav.records import FloatArray, GroundTruth, ImuLog

__all__ = ["DragBlocks", "check_drag", "drag_blocks", "fit_drag"]

#: Distance from the reference's first / last position that marks take-off / landing, m.
TAKEOFF_DISTANCE_M = 0.1
#: Left out after take-off and before landing (ground effect, spin-up), s.
MARGIN_S = 1.0
#: Fewest airborne blocks a fit takes (9 unknowns; the drag signal is small against the model error).
MIN_BLOCKS = 100


class DragBlocks(NamedTuple):
    """Block means of one flight (m blocks), IMU frame; ``airborne`` (m,) the blocks to use."""

    t_s: FloatArray
    force_b: FloatArray
    rate_b: FloatArray
    alpha_b: FloatArray
    vel_b: FloatArray
    airborne: np.ndarray[Any, np.dtype[np.bool_]]


def _lever_matrix(rate_b: FloatArray, alpha_b: FloatArray) -> FloatArray:
    """(m, 3, 3) A with A r = alpha x r + omega x (omega x r)."""
    w = skew(rate_b)
    return np.asarray(skew(alpha_b) + w @ w, dtype=np.float64)


def drag_blocks(log: ImuLog, truth: GroundTruth, block_s: float = 0.05) -> DragBlocks:
    """Block means of a flight against its reference (see the module docstring)."""
    from scipy.spatial.transform import Rotation, Slerp

    if truth.quat_wxyz is None:
        raise CalibrationError(
            "the reference has no attitude: a drag fit needs the body's velocity in the IMU frame"
        )
    lo, hi = float(truth.t_s[0]), float(truth.t_s[-1])
    keep = (log.t_s >= lo) & (log.t_s <= hi)
    t = log.t_s[keep]
    if t.size < 10 or hi - lo < 4.0 * MARGIN_S:
        raise CalibrationError(
            f"the IMU log and the reference overlap for {max(0.0, t.size and t[-1] - t[0]):.1f} s only"
        )
    q = truth.quat_wxyz
    slerp = Slerp(truth.t_s, Rotation.from_quat(q[:, [1, 2, 3, 0]]))
    rot_wb = slerp(t).as_matrix()
    vel_b = np.einsum("kji,kj->ki", rot_wb, truth.velocity_at(t))
    gyro = log.gyro_b_radps[keep]
    if truth.gyro_bias_b_radps is not None:
        gyro = gyro - np.stack(
            [np.interp(t, truth.t_s, truth.gyro_bias_b_radps[:, i]) for i in range(3)], axis=1
        )
    idx = np.floor((t - t[0]) / block_s).astype(np.int64)
    m = int(idx[-1]) + 1
    count = np.bincount(idx, minlength=m).astype(np.float64)
    full = count > 0

    def mean(x: FloatArray) -> FloatArray:
        return (
            np.stack([np.bincount(idx, weights=x[:, i], minlength=m) for i in range(x.shape[1])], axis=1)[
                full
            ]
            / count[full, None]
        )

    tb = mean(t[:, None])[:, 0]
    rate = mean(gyro)
    alpha = np.gradient(rate, tb, axis=0) if tb.size > 2 else np.zeros_like(rate)
    pos = np.stack([np.interp(tb, truth.t_s, truth.pos_w_m[:, i]) for i in range(3)], axis=1)
    away_start = np.linalg.norm(pos - truth.pos_w_m[0], axis=1) > TAKEOFF_DISTANCE_M
    away_end = np.linalg.norm(pos - truth.pos_w_m[-1], axis=1) > TAKEOFF_DISTANCE_M
    airborne = np.zeros(tb.size, dtype=bool)
    if away_start.any() and away_end.any():
        t_off = tb[int(np.argmax(away_start))]
        t_land = tb[away_end.size - 1 - int(np.argmax(away_end[::-1]))]
        airborne = (tb >= t_off + MARGIN_S) & (tb <= t_land - MARGIN_S)
    return DragBlocks(tb, mean(log.accel_b_mps2[keep]), rate, alpha, mean(vel_b), airborne)


def _plane_basis(thrust_b: FloatArray) -> FloatArray:
    """(2, 3) rows e1, e2 of the rotor plane: e1 the first IMU axis (x, else y) that is not the one
    nearest the thrust, projected on the plane; e2 = thrust x e1."""
    ex = np.eye(3)[1 if int(np.argmax(np.abs(thrust_b))) == 0 else 0]
    e1 = ex - (ex @ thrust_b) * thrust_b
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(thrust_b, e1)])


def _r2(resid: FloatArray, signal: FloatArray) -> list[float]:
    var = np.var(signal, axis=0)
    return [float(1.0 - np.var(resid[:, i]) / var[i]) if var[i] > 0 else 0.0 for i in range(resid.shape[1])]


def fit_drag(
    log: ImuLog, truth: GroundTruth, *, block_s: float = 0.05, vehicle: str = "", min_flight_s: float = 10.0
) -> DragModel:
    """The drag model of one flight; its ``fit`` holds R^2 and the residual std per rotor axis.

    Raises
    ------
    CalibrationError
        No attitude in the reference, or less than ``min_flight_s`` of airborne blocks.
    """
    b = drag_blocks(log, truth, block_s)
    use = b.airborne
    flight_s = float(use.sum()) * block_s
    if use.sum() < MIN_BLOCKS:
        raise CalibrationError(
            f"only {int(use.sum())} airborne blocks of {block_s:g} s (need {MIN_BLOCKS}): a longer flight "
            "or a shorter --block-s"
        )
    if flight_s < min_flight_s:
        raise CalibrationError(
            f"only {flight_s:.1f} s airborne in the reference (need {min_flight_s:g} s): take-off is "
            f"{TAKEOFF_DISTANCE_M:g} m from the first position, landing the same from the last"
        )
    f, w, a, v = b.force_b[use], b.rate_b[use], b.alpha_b[use], b.vel_b[use]
    lever_b = _lever_matrix(w, a)
    thrust = f.mean(axis=0)
    arm = np.zeros(3)
    k = f.shape[0]
    for _ in range(3):  # the thrust axis, the CoM velocity and the lever arm depend on each other
        axis = thrust / np.linalg.norm(thrust)
        basis = _plane_basis(axis)
        lever = np.einsum("ij,kjl->kil", basis, lever_b)  # (m, 2, 3)
        fp = f @ basis.T
        vp = (v - np.cross(w, arm)) @ basis.T
        design = np.zeros((2 * k, 9))
        design[0::2, 0:2] = vp
        design[1::2, 2:4] = vp
        design[0::2, 4:7] = lever[:, 0, :]
        design[1::2, 4:7] = lever[:, 1, :]
        design[0::2, 7] = 1.0
        design[1::2, 8] = 1.0
        sol, *_ = np.linalg.lstsq(design, fp.reshape(-1), rcond=None)
        arm = sol[4:7]
        # the mean specific force at the CoM less its drag: the thrust direction
        drag_p = vp @ sol[0:4].reshape(2, 2).T
        thrust = (f - lever_b @ arm - drag_p @ basis).mean(axis=0)
    mat = sol[0:4].reshape(2, 2)
    vals, vecs = np.linalg.eigh(0.5 * (mat + mat.T))
    if np.any(vals >= 0.0):
        raise CalibrationError(
            f"the fitted drag matrix is not negative definite (eigenvalues {vals.round(4).tolist()}): "
            "no drag signal in this flight (too slow, or the reference does not match the IMU)"
        )
    j = int(np.argmax(np.abs(vecs[0, :])))  # rotor x: the eigenvector nearest e1 (an IMU axis)
    u = vecs[:, j] * math.copysign(1.0, vecs[0, j])
    x_r = u @ basis
    axes = np.stack([x_r, np.cross(axis, x_r), axis], axis=1)
    mu = -np.array([vals[j], vals[1 - j]])
    resid = fp - design[:, :9].reshape(k, 2, 9) @ sol
    rot2 = np.array([[u[0], u[1]], [-u[1], u[0]]])  # plane basis -> rotor x, y
    resid_r = resid @ rot2.T
    signal_r = (fp - sol[7:9]) @ rot2.T
    std = [float(s) for s in np.std(resid_r, axis=0)]
    asym = float(abs(mat[0, 1] - mat[1, 0]) / 2.0)
    near = int(np.argmax(np.abs(axis)))
    fit = {
        "flight_s": round(flight_s, 2),
        "block_s": block_s,
        "r2_xy": [round(x, 4) for x in _r2(resid_r, signal_r)],
        "residual_std_mps2_xy": [round(x, 4) for x in std],
        "offset_mps2_plane": [round(float(x), 4) for x in sol[7:9]],
        "thrust_nearest_imu_axis": "xyz"[near],
        "thrust_tilt_from_that_axis_deg": round(math.degrees(math.acos(min(1.0, abs(axis[near])))), 3),
        "rotor_x_nearest_imu_axis": "xyz"[int(np.argmax(np.abs(x_r)))],
        "antisymmetric_part_per_s": round(asym, 4),
    }
    return DragModel(
        drag_per_s=mu,
        rotor_axes_b=axes,
        lever_arm_b_m=arm,
        drag_std_mps2=max(0.05, float(np.sqrt(np.mean(np.square(std))))),
        vehicle=vehicle,
        fit=fit,
    )


def check_drag(model: DragModel, log: ImuLog, truth: GroundTruth, *, block_s: float = 0.05) -> dict[str, Any]:
    """How well ``model`` predicts another flight: R^2 and residual std per rotor axis (offset refitted)."""
    b = drag_blocks(log, truth, block_s)
    use = b.airborne
    if use.sum() < 10:
        raise CalibrationError("the check flight has too few airborne blocks")
    f, w, a, v = b.force_b[use], b.rate_b[use], b.alpha_b[use], b.vel_b[use]
    rot_rb = model.rotor_axes_b.T
    arm = model.lever_arm_b_m
    f_cm = f - np.einsum("kij,j->ki", _lever_matrix(w, a), arm)
    fr = (f_cm @ rot_rb.T)[:, :2]
    vr = ((v - np.cross(w, arm)) @ rot_rb.T)[:, :2]
    pred = -model.drag_per_s * vr
    offset = (fr - pred).mean(axis=0)
    resid = fr - pred - offset
    return {
        "flight_s": round(float(use.sum()) * block_s, 2),
        "r2_xy": [round(x, 4) for x in _r2(resid, fr - offset)],
        "residual_std_mps2_xy": [round(float(s), 4) for s in np.std(resid, axis=0)],
        "offset_mps2_xy": [round(float(x), 4) for x in offset],
    }
