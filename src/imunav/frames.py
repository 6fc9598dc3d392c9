"""Rotations, Euler kinematics, levelling and gravity (paper eq. 1-3).

Conventions are those of the package docstring: ``rot_wb = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
maps body vectors into the world frame; quaternions are (w, x, y, z). Rotations are done
with :mod:`scipy.spatial.transform`; the scalar kernels in :mod:`imunav.kalman.kernels`
evaluate the same matrix element-wise and are tested against these functions.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from imunav._types import FloatArray

#: Standard gravity, m/s^2; the pipeline uses the local magnitude measured at rest instead.
STANDARD_GRAVITY_MPS2 = 9.80665


def euler_to_rotation(euler_rad: ArrayLike) -> Rotation:
    """Rotation(s) ``rot_wb`` from (roll, pitch, yaw), rad, shape (3,) or (n, 3).

    paper eq. (3): R_B^W = Rz(psi) Ry(theta) Rx(phi). The paper's printed matrix has a typo in
    element (1,2) (``c theta s psi`` should be ``c phi s psi``); scipy's intrinsic ZYX is the
    corrected matrix (tested in tests/test_frames.py).
    """
    e = np.asarray(euler_rad, dtype=np.float64)
    return Rotation.from_euler("ZYX", e[..., ::-1])


def euler_to_matrix(euler_rad: ArrayLike) -> FloatArray:
    """``rot_wb`` as matrices, shape (3, 3) or (n, 3, 3)."""
    return np.asarray(euler_to_rotation(euler_rad).as_matrix(), dtype=np.float64)


def euler_to_quat_wxyz(euler_rad: ArrayLike) -> FloatArray:
    """Unit quaternions (w, x, y, z) of ``rot_wb``, shape (4,) or (n, 4)."""
    q_xyzw = euler_to_rotation(euler_rad).as_quat()
    return np.asarray(np.roll(q_xyzw, 1, axis=-1), dtype=np.float64)


def quat_wxyz_to_euler(quat_wxyz: ArrayLike) -> FloatArray:
    """(roll, pitch, yaw) from quaternions (w, x, y, z), shape (..., 4) -> (..., 3)."""
    q = np.asarray(quat_wxyz, dtype=np.float64)
    rot = Rotation.from_quat(np.roll(q, -1, axis=-1))
    return np.asarray(rot.as_euler("ZYX")[..., ::-1], dtype=np.float64)


def rotation_to_euler(rot: Rotation) -> FloatArray:
    """(roll, pitch, yaw) of a scipy rotation ``rot_wb``."""
    return np.asarray(rot.as_euler("ZYX")[..., ::-1], dtype=np.float64)


def body_rates_to_euler_rates(euler_rad: ArrayLike, gyro_b_radps: ArrayLike) -> FloatArray:
    """Euler-angle rates from body rates, shape (..., 3).

    The paper integrates each gyro axis on its own (eq. 4), which is exact only for a rotation
    about one axis from level. The kinematics of ``Rz Ry Rx`` give instead::

        roll'  = p + (q sin(roll) + r cos(roll)) tan(pitch)
        pitch' = q cos(roll) - r sin(roll)
        yaw'   = (q sin(roll) + r cos(roll)) / cos(pitch)

    Singular at pitch = +-90 deg (not reached by a flying quadrotor).
    """
    e = np.asarray(euler_rad, dtype=np.float64)
    w = np.asarray(gyro_b_radps, dtype=np.float64)
    roll, pitch = e[..., 0], e[..., 1]
    p, q, r = w[..., 0], w[..., 1], w[..., 2]
    sr, cr = np.sin(roll), np.cos(roll)
    cp, tp = np.cos(pitch), np.tan(pitch)
    qr = q * sr + r * cr
    return np.stack([p + qr * tp, q * cr - r * sr, qr / cp], axis=-1)


def level_from_specific_force(accel_b_mps2: ArrayLike) -> FloatArray:
    """(roll, pitch, 0) that make a mean specific force at rest point along world +z.

    At rest ``f_b = rot_wb.T @ [0, 0, g]`` = g (-sin pitch, sin roll cos pitch, cos roll cos pitch).
    """
    f = np.asarray(accel_b_mps2, dtype=np.float64)
    roll = np.arctan2(f[..., 1], f[..., 2])
    pitch = np.arctan2(-f[..., 0], np.hypot(f[..., 1], f[..., 2]))
    return np.stack([roll, pitch, np.zeros_like(roll)], axis=-1)


def specific_force_to_world_accel(
    euler_rad: ArrayLike, accel_b_mps2: ArrayLike, gravity_mps2: float
) -> FloatArray:
    """World-frame acceleration ``a_w = rot_wb @ f_b - [0, 0, g]`` (paper eq. 1 and 3), shape (n, 3)."""
    acc_w = euler_to_rotation(euler_rad).apply(np.asarray(accel_b_mps2, dtype=np.float64))
    acc_w = np.asarray(acc_w, dtype=np.float64)
    acc_w[..., 2] -= gravity_mps2
    return acc_w


def wrap_angle(angle_rad: ArrayLike) -> FloatArray:
    """Wrap angles to [-pi, pi)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def cumulative_rotation(rot0: Rotation, rotvec_b: ArrayLike) -> Rotation:
    """``rot_wb`` after each body-frame rotation increment: rot_k = rot0 * exp(v_1) * ... * exp(v_k).

    ``rotvec_b`` (n, 3) are the increments (rate x dt); entry 0 is ignored (rot_0 = rot0).
    A log-depth prefix product of scipy rotations (no per-sample Python loop).
    """
    v = np.array(rotvec_b, dtype=np.float64, copy=True)
    v[0] = 0.0
    acc = Rotation.from_rotvec(v)
    shift = 1
    n = len(v)
    while shift < n:
        head = acc[:shift]
        tail = acc[:-shift] * acc[shift:]
        acc = Rotation.concatenate([head, tail])
        shift *= 2
    return rot0 * acc


def midpoint_rotation(euler_rad: ArrayLike, rate_b_radps: ArrayLike, t_s: ArrayLike) -> Rotation:
    """``rot_wb`` at the middle of each sample interval (t_{k-1}, t_k].

    An IMU sample is the average over its interval, so the specific force is rotated with the
    attitude half a step back from the end of the interval: rot(euler_{k-1}) * exp(rate_k dt_k / 2).
    Sample 0 uses its own attitude.
    """
    e = np.asarray(euler_rad, dtype=np.float64)
    w = np.asarray(rate_b_radps, dtype=np.float64)
    t = np.asarray(t_s, dtype=np.float64)
    dt = np.diff(t)
    prev = euler_to_rotation(e[:-1]) * Rotation.from_rotvec(0.5 * w[1:] * dt[:, None])
    return Rotation.concatenate([euler_to_rotation(e[:1]), prev])
