"""Plain, obviously-correct per-sample reference of the per-axis filters (the test oracle).

Matrix form straight from paper eq. (4)-(11) with numpy; slow on purpose. The numba kernels in
:mod:`imunav.kalman.kernels` must match these to ~1e-9 (tests/test_kalman.py), and the benchmark
reports the kernels' speed as a ratio against these loops.
"""

from __future__ import annotations

import numpy as np

from imunav._types import BoolArray, FloatArray
from imunav.frames import body_rates_to_euler_rates, wrap_angle
from imunav.kalman.models import accel_model, gyro_model


def gyro_kf_reference(
    t_s: FloatArray,
    rate_b: FloatArray,
    tilt_meas: FloatArray,
    stationary: BoolArray,
    *,
    use_updates: bool,
    tilt_from_gravity: bool,
    gamma: float,
    r_meas: FloatArray,
    angle0: FloatArray,
    P0: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Euler angles (n, 3) and bias states (n, 3) of the three gyro filters."""
    n = t_s.size
    x = [np.array([angle0[i], 0.0]) for i in range(3)]
    P = [P0[i].copy() for i in range(3)]
    held = np.zeros(3)
    was_still = False
    euler = np.empty((n, 3))
    bias = np.empty((n, 3))
    Q = gamma * np.eye(2)
    for k in range(n):
        if k > 0:
            dt = t_s[k] - t_s[k - 1]
            angles = np.array([x[i][0] for i in range(3)])
            biases = np.array([x[i][1] for i in range(3)])
            u_start = body_rates_to_euler_rates(angles, rate_b[k])
            mid = angles + 0.5 * dt * (u_start - biases)
            u = body_rates_to_euler_rates(mid, rate_b[k])
            A, B, _C = gyro_model(dt)
            for i in range(3):
                x[i] = A @ x[i] + B * u[i]
                P[i] = A @ P[i] @ A.T + Q
            x[2][0] = wrap_angle(x[2][0])
        still = use_updates and bool(stationary[k])
        if still:
            if not was_still:
                held = np.array([x[i][0] for i in range(3)])
            _A, _B, C = gyro_model(0.0)
            for i in range(3):
                z = tilt_meas[k, i] if (tilt_from_gravity and i < 2) else held[i]
                y = float(wrap_angle(z - C @ x[i]))
                S = C @ P[i] @ C + r_meas[i]
                K = P[i] @ C / S
                x[i] = x[i] + K * y
                P[i] = (np.eye(2) - np.outer(K, C)) @ P[i]
            x[2][0] = wrap_angle(x[2][0])
        was_still = still
        euler[k] = [x[i][0] for i in range(3)]
        bias[k] = [x[i][1] for i in range(3)]
    return euler, bias


def accel_kf_reference(
    t_s: FloatArray,
    accel_w: FloatArray,
    stationary: BoolArray,
    *,
    use_updates: bool,
    beta: float,
    r_pos: FloatArray,
    r_zupt: float,
    P0: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and bias states (each (n, 3)) of the three accelerometer filters."""
    n = t_s.size
    x = [np.zeros(3) for _ in range(3)]
    P = [P0[i].copy() for i in range(3)]
    held = np.zeros(3)
    was_still = False
    out = np.empty((n, 3, 3))
    Q = beta * np.eye(3)
    for k in range(n):
        if k > 0:
            D, F, _H = accel_model(t_s[k] - t_s[k - 1])
            for i in range(3):
                x[i] = D @ x[i] + F * accel_w[k, i]
                P[i] = D @ P[i] @ D.T + Q
        still = use_updates and bool(stationary[k])
        if still:
            if not was_still:
                held = np.array([x[i][0] for i in range(3)])
            for i in range(3):
                for H, z, r in (
                    (np.array([1.0, 0, 0]), held[i], r_pos[i]),
                    (np.array([0, 1.0, 0]), 0.0, r_zupt),
                ):
                    S = H @ P[i] @ H + r
                    K = P[i] @ H / S
                    x[i] = x[i] + K * (z - H @ x[i])
                    P[i] = P[i] - np.outer(K, H @ P[i])
        was_still = still
        for i in range(3):
            out[k, :, i] = x[i]
    return out[:, 0], out[:, 1], out[:, 2]
