"""Plain, obviously-correct per-sample reference of the per-axis filters (the test oracle).

Matrix form straight from paper eq. (4)-(11) with numpy; slow on purpose. The numba kernels in
:mod:`imunav.kalman.kernels` must match these to ~1e-9 (tests/test_kalman.py), and the benchmark
reports the kernels' speed as a ratio against these loops.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from imunav._types import BoolArray, FloatArray
from imunav.frames import body_rates_to_euler_rates, euler_to_matrix, level_from_specific_force, wrap_angle
from imunav.kalman.models import GyroKfSettings, accel_model, gyro_model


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
    accel_b: FloatArray | None = None,
    motion: GyroKfSettings | None = None,
    force_mps2: float = 0.0,
    diag: dict[str, float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Euler angles (n, 3) and bias states (n, 3) of the three gyro filters.

    With ``motion.motion_gravity``: gravity aiding in motion on ``accel_b`` against the static
    |mean f| ``force_mps2``; ``diag`` then receives the hover reference's deviation and the
    accepted / rejected counts."""
    n = t_s.size
    aiding = motion is not None and motion.motion_gravity
    gate = float(chi2.ppf(motion.motion_gate_probability, 2)) if aiding else 0.0
    hover, accepted, rejected = 0.0, 0, 0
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
        if aiding and k > 0:
            assert motion is not None
            assert accel_b is not None
            f = accel_b[k]
            if not still and abs(np.linalg.norm(f) - (force_mps2 + hover)) <= motion.accel_rejection_mps2:
                z = level_from_specific_force(f[None, :])[0]
                r_m = motion.motion_tilt_std_rad**2 / dt
                _A, _B, C = gyro_model(0.0)
                y = [float(wrap_angle(z[i] - C @ x[i])) for i in range(2)]
                S = [float(C @ P[i] @ C + r_m) for i in range(2)]
                if y[0] ** 2 / S[0] + y[1] ** 2 / S[1] <= gate:
                    for i in range(2):
                        K = P[i] @ C / S[i]
                        x[i] = x[i] + K * y[i]
                        P[i] = (np.eye(2) - np.outer(K, C)) @ P[i]
                    accepted += 1
                else:
                    rejected += 1
            if P[0][0, 0] + P[1][0, 0] <= motion.hover_tilt_std_rad**2:
                fz_w = float((euler_to_matrix(np.array([x[0][0], x[1][0], x[2][0]])) @ f)[2])
                hover += min(1.0, dt / motion.hover_tau_s) * (fz_w - force_mps2 - hover)
        was_still = still
        euler[k] = [x[i][0] for i in range(3)]
        bias[k] = [x[i][1] for i in range(3)]
    if diag is not None:
        diag.update(hover_dev_mps2=hover, accepted=accepted, rejected=rejected)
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
