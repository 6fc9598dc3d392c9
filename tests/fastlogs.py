"""Synthetic logs for the fast-path and streaming tests: rest, then alternating motion and rest."""

from __future__ import annotations

import numpy as np

from imunav.records import ImuLog


def rest_motion_log(
    n: int, rate_hz: float = 1000.0, *, seed: int = 0, jitter: float = 0.0, rest_s: float = 3.0
) -> ImuLog:
    """``rest_s`` at rest, then every 7 s: 3 s at rest, 4 s of smooth rotation and acceleration.

    ``jitter`` is the time-stamp jitter as a fraction of the step (uniform, sorted).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    if jitter:
        t = np.sort(t + rng.uniform(-jitter, jitter, n) / rate_hz)
    ph = (t - rest_s) % 7.0
    env = np.where((t > rest_s) & (ph > 3.0), np.sin(np.pi * (ph - 3.0) / 4.0) ** 2, 0.0)
    gyro = np.stack([0.3 * env * np.sin(np.pi * t), 0.2 * env * np.cos(0.6 * np.pi * t), 0.5 * env], axis=1)
    accel = np.stack(
        [0.5 * env * np.sin(0.5 * np.pi * t), 0.3 * env * np.cos(0.4 * np.pi * t), 9.81 + 0.2 * env], axis=1
    )
    gyro += rng.normal(0.0, 0.002, (n, 3)) + np.array([0.01, -0.005, 0.002])
    accel += rng.normal(0.0, 0.02, (n, 3))
    return ImuLog(t, gyro, accel, {"source": "synthetic rest/motion"})
