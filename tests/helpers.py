"""Small synthetic signals for unit tests (the acceptance tests use imunav.sim)."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.records import FloatArray, ImuLog

G = STANDARD_GRAVITY_MPS2
SRC = Path(__file__).parents[1] / "src"

# The `imunav` CLI in a child process, as a user at a terminal runs it. SIGINT is put back to
# Python's KeyboardInterrupt first: a shell without job control starts background commands with
# SIGINT ignored, and a Python started that way never sees Ctrl-C (a test run as `make test &`
# would then wait for an interrupt that is never delivered).
CLI_CHILD = [
    sys.executable,
    "-c",
    "import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "from imunav.cli import main; sys.exit(main(sys.argv[1:]))",
]
CLI_ENV = {**os.environ, "PYTHONPATH": str(SRC)}


def static_log(
    duration_s: float = 10.0,
    rate_hz: float = 100.0,
    *,
    gyro_bias: tuple[float, float, float] = (0.004, -0.003, 0.002),
    gyro_noise: float = 0.002,
    accel_bias: tuple[float, float, float] = (0.04, -0.03, 0.02),
    accel_noise: float = 0.02,
    seed: int = 0,
) -> ImuLog:
    """A level sensor at rest with constant biases and white noise."""
    rng = np.random.default_rng(seed)
    n = round(duration_s * rate_hz)
    t = np.arange(n) / rate_hz
    gyro = np.asarray(gyro_bias) + gyro_noise * rng.standard_normal((n, 3))
    accel = np.array([0.0, 0.0, G]) + np.asarray(accel_bias) + accel_noise * rng.standard_normal((n, 3))
    return ImuLog(t, gyro, accel, {"source": "synthetic static"})


def smooth_step(s: FloatArray) -> FloatArray:
    """Minimum-jerk step 0 -> 1 on s in [0, 1] (clipped outside)."""
    s = np.clip(s, 0.0, 1.0)
    return np.asarray(10 * s**3 - 15 * s**4 + 6 * s**5, dtype=np.float64)


def smooth_step_rate(s: FloatArray) -> FloatArray:
    """d/ds of :func:`smooth_step` (zero outside [0, 1])."""
    inside = (s > 0) & (s < 1)
    return np.where(inside, 30 * s**2 - 60 * s**3 + 30 * s**4, 0.0)


def roll_log(
    angle_rad: float, *, rest_s: float = 2.0, move_s: float = 3.0, end_s: float = 3.0, rate_hz: float = 100.0
) -> tuple[ImuLog, FloatArray]:
    """A clean single-axis roll about body x from level rest, and the true roll per sample.

    Gyro samples are the exact average of the true rate over each sample interval (the roll
    angle difference divided by dt), so integration recovers the angle exactly.
    """
    n = round((rest_s + move_s + end_s) * rate_hz) + 1
    t = np.arange(n) / rate_hz
    roll = angle_rad * smooth_step((t - rest_s) / move_s)
    rate_x = np.concatenate(([0.0], np.diff(roll) / np.diff(t)))
    gyro = np.zeros((n, 3))
    gyro[:, 0] = rate_x
    # specific force at the END of each interval differs from its average; at rest it is exact
    accel = np.stack([np.zeros(n), G * np.sin(roll), G * np.cos(roll)], axis=1)
    return ImuLog(t, gyro, accel, {"source": "synthetic roll"}), roll


def feed_in_chunks(nav: Any, log: ImuLog, seed: int, max_chunk: int) -> list[Any]:
    """``nav.update_many`` over ``log`` in chunks of random length 1..max_chunk-1: the NavChunks."""
    rng = np.random.default_rng(seed)
    chunks, lo = [], 0
    while lo < len(log):
        hi = min(len(log), lo + int(rng.integers(1, max_chunk)))
        chunks.append(nav.update_many(log.t_s[lo:hi], log.gyro_b_radps[lo:hi], log.accel_b_mps2[lo:hi]))
        lo = hi
    return chunks
