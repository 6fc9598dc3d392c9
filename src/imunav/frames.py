"""Rotations, Euler kinematics, levelling and gravity (paper eq. 1-3).

Conventions are those of the package docstring: ``rot_wb = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
maps body vectors into the world frame; quaternions are (w, x, y, z). Array rotations are done
with :mod:`scipy.spatial.transform`; the scalar numba kernels at the end of this module
(``rotate_euler``, ``rotate_rotvec``, ``quat_*``, ``level_roll_pitch``) are what the pipeline's
per-sample steps call, and are tested against the scipy functions above them.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from imunav._numba import fdiv, kernel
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


def skew(v: FloatArray) -> FloatArray:
    """(m, 3, 3) cross-product matrices ``[v x]`` of (m, 3) vectors: ``skew(v)[i] @ u = v[i] x u``."""
    out = np.zeros((v.shape[0], 3, 3))
    out[:, 0, 1], out[:, 0, 2], out[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    out[:, 1, 0], out[:, 2, 0], out[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return out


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


# ---- scalar kernels (numba, inlined into the pipeline's per-sample steps) ----------------------


@kernel(inline="always")
def rotate_euler(
    sr: float, cr: float, sp: float, cp: float, sy: float, cy: float, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """``Rz(yaw) Ry(pitch) Rx(roll) @ x`` from the angles' sines and cosines (paper eq. 3, corrected)."""
    y1 = cr * x1 - sr * x2
    y2 = sr * x1 + cr * x2
    z0 = cp * x0 + sp * y2
    z2 = -sp * x0 + cp * y2
    return cy * z0 - sy * y1, sy * z0 + cy * y1, z2


_I6, _I12, _I20, _I30, _I42, _I56, _I72, _I90 = (1.0 / d for d in (6, 12, 20, 30, 42, 56, 72, 90))


@kernel(inline="always")
def rotate_rotvec(
    v0: float, v1: float, v2: float, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """``exp([v]x) @ x`` (Rodrigues), series-expanded for small angles (error < 1e-22 there)."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-4:  # (multiplications by the reciprocals: a division costs ~4x a product)
        a = 1.0 - th2 * _I6 * (1.0 - th2 * _I20 * (1.0 - th2 * _I42 * (1.0 - th2 * _I72)))
        b = 0.5 * (1.0 - th2 * _I12 * (1.0 - th2 * _I30 * (1.0 - th2 * _I56 * (1.0 - th2 * _I90))))
    else:
        th = math.sqrt(th2)
        a = fdiv(math.sin(th), th)
        b = fdiv(1.0 - math.cos(th), th2)
    c0 = v1 * x2 - v2 * x1
    c1 = v2 * x0 - v0 * x2
    c2 = v0 * x1 - v1 * x0
    d0 = v1 * c2 - v2 * c1
    d1 = v2 * c0 - v0 * c2
    d2 = v0 * c1 - v1 * c0
    return x0 + a * c0 + b * d0, x1 + a * c1 + b * d1, x2 + a * c2 + b * d2


@kernel(inline="always")
def level_roll_pitch(f0: float, f1: float, f2: float) -> tuple[float, float]:
    """Roll, pitch that make the specific force point up (:func:`level_from_specific_force`)."""
    return math.atan2(f1, f2), math.atan2(-f0, math.hypot(f1, f2))


# cos(th / 2) = 1 + Q2 th^2 + Q4 th^4 + Q6 th^6, sin(th / 2) / th = 1/2 + R2 th^2 + R4 th^4 + R6 th^6
_Q2, _Q4, _Q6 = -1.0 / 8.0, 1.0 / 384.0, -1.0 / 46080.0
_R2, _R4, _R6 = -1.0 / 48.0, 1.0 / 3840.0, -1.0 / 645120.0


@kernel(inline="always")
def quat_mul_rotvec(
    qw: float, qx: float, qy: float, qz: float, v0: float, v1: float, v2: float
) -> tuple[float, float, float, float]:
    """``q * exp(v / 2)``: the body-frame rotation increment ``v`` (rad) applied to q (w, x, y, z)."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    if th2 < 1e-4:  # series in th^2 (truncation < 1e-21): no sqrt, sin, cos, division
        c = 1.0 + th2 * (_Q2 + th2 * (_Q4 + th2 * _Q6))
        sc = 0.5 + th2 * (_R2 + th2 * (_R4 + th2 * _R6))
    else:
        th = math.sqrt(th2)
        c = math.cos(0.5 * th)
        sc = fdiv(math.sin(0.5 * th), th)
    dw, dx, dy, dz = c, sc * v0, sc * v1, sc * v2
    return (
        qw * dw - qx * dx - qy * dy - qz * dz,
        qw * dx + qx * dw + qy * dz - qz * dy,
        qw * dy - qx * dz + qy * dw + qz * dx,
        qw * dz + qx * dy - qy * dx + qz * dw,
    )


@kernel(inline="always")
def quat_rotate(
    qw: float, qx: float, qy: float, qz: float, x0: float, x1: float, x2: float
) -> tuple[float, float, float]:
    """``R(q) @ x`` for a unit quaternion (w, x, y, z): x + 2 w (u x x) + 2 u x (u x x), u = (qx, qy, qz)."""
    t0 = 2.0 * (qy * x2 - qz * x1)
    t1 = 2.0 * (qz * x0 - qx * x2)
    t2 = 2.0 * (qx * x1 - qy * x0)
    return (
        x0 + qw * t0 + (qy * t2 - qz * t1),
        x1 + qw * t1 + (qz * t0 - qx * t2),
        x2 + qw * t2 + (qx * t1 - qy * t0),
    )


@kernel(inline="always")
def quat_to_euler(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of the unit quaternion (w, x, y, z) of ``rot_wb = Rz Ry Rx``."""
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    sp = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(min(1.0, max(-1.0, sp)))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


@kernel(inline="always")
def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cy * cp * cr + sy * sp * sr,
        cy * cp * sr - sy * sp * cr,
        cy * sp * cr + sy * cp * sr,
        sy * cp * cr - cy * sp * sr,
    )
