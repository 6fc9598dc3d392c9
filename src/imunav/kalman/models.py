"""The paper's per-axis filter models (eq. 4-11) and their settings.

Gyro filter, one per Euler axis i (paper eq. 4-7)::

    chi = (angle, bias)         chi_{k+1} = A chi_k + B u_k + w_k,   y_k = C chi_k + v_k
    A = [[1, -T], [0, 1]]       B = [T, 0]^T        C = [1, 0]
    Q = gamma I                 R = cov(omega_i)

Accelerometer filter, one per world axis i (paper eq. 8-11)::

    zeta = (position, velocity, bias)
    D = [[1, T, -T^2/2], [0, 1, -T], [0, 0, 1]]     F = [T^2/2, T, 0]^T     H = [1, 0, 0]
    Q = beta I                  R = k cov(a_i)

The paper prints the block-diagonal D with the gyro's ``B_x`` blocks and 2x2 zero blocks; it means
the 3x3 ``D_i`` blocks. It does not say what the measurements are; our reading (docs/paper.md):
while stationary the angle does not change, so the gyro filter measures the angle it had when
the stationary period began (yaw), and the gravity direction gives roll and pitch; the
accelerometer filter measures the position held at rest ("position ~ 0", §2.3) and zero
velocity (ZVC). While moving both filters only predict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from imunav.errors import SettingsError
from imunav.kalman.gravity_motion import (
    ACCEL_REJECTION_MPS2,
    HOVER_TAU_S,
    HOVER_TILT_STD_RAD,
    MOTION_GATE_PROBABILITY,
)
from imunav.records import FloatArray

#: The paper's Q for the accelerometer filter (Table 1, best row).
PAPER_BETA = 0.00617


@dataclass(frozen=True)
class GyroKfSettings:
    """Gyro filter settings (paper eq. 4-7).

    Attributes
    ----------
    gamma : float
        Process noise Q = gamma I per step (the paper does not give gamma; see docs/paper.md).
    r_factor : float
        R = r_factor * cov(omega_i), read as the variance (rad^2) of the angle measurement.
    tilt_source : {"gravity", "hold"}
        What roll and pitch are measured against while stationary: the gravity direction of the
        window-mean specific force, or the angle held since the stationary period began.
        Yaw is always held (nothing else observes it).
    motion_gravity : bool
        Not in the paper, off by default: in motion too, measure roll and pitch (eq. 5) from the
        sample's specific force when it passes the acceleration rejection test and the
        innovation gate (:mod:`imunav.kalman.gravity_motion`; the error-state filter does the
        same on block means). Without it a flight that never rests tilts freely with the gyro
        bias (simulated 1 h flight: tilt RMSE 73 deg).
    motion_tilt_std_rad : float
        Std of those tilt looks as one independent look per second: each sample's R is
        ``motion_tilt_std_rad^2 * (1 s / dt)``, whatever the rate. 0.023 rad: the error-state
        filter's gravity-in-motion std (1.0 m/s^2 per 0.05 s block, 0.10 rad) per second; it
        has to cover the horizontal acceleration that passes the rejection test.
    accel_rejection_mps2, motion_gate_probability, hover_tau_s, hover_tilt_std_rad : float
        As :class:`~imunav.kalman.eskf_settings.EskfSettings` (the same defaults): the
        rejection window around the hover reference, the chi-square probability (2 dof) of the
        innovation gate, the reference's time constant (``inf``: fixed) and the tilt std up to
        which it follows (here the root of the roll and pitch angle variances).
    """

    gamma: float = 1e-9
    r_factor: float = 1.0
    tilt_source: Literal["gravity", "hold"] = "gravity"
    motion_gravity: bool = False
    motion_tilt_std_rad: float = 0.023
    accel_rejection_mps2: float = ACCEL_REJECTION_MPS2
    motion_gate_probability: float = MOTION_GATE_PROBABILITY
    hover_tau_s: float = HOVER_TAU_S
    hover_tilt_std_rad: float = HOVER_TILT_STD_RAD

    def __post_init__(self) -> None:
        if not self.gamma >= 0:
            raise SettingsError(f"gamma must be >= 0, got {self.gamma}")
        if not self.r_factor > 0:
            raise SettingsError(f"r_factor must be > 0, got {self.r_factor}")
        if self.tilt_source not in ("gravity", "hold"):
            raise SettingsError(f"tilt_source must be 'gravity' or 'hold', got {self.tilt_source!r}")
        for name in ("motion_tilt_std_rad", "accel_rejection_mps2", "hover_tilt_std_rad"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SettingsError(f"{name} must be finite and > 0, got {value!r}")
        if not 0.0 < self.motion_gate_probability < 1.0:
            raise SettingsError(
                f"motion_gate_probability must be in (0, 1), got {self.motion_gate_probability!r}"
            )
        if not self.hover_tau_s > 0.0:  # (inf: a fixed reference)
            raise SettingsError(f"hover_tau_s must be > 0 (inf: fixed), got {self.hover_tau_s!r}")


@dataclass(frozen=True)
class AccelKfSettings:
    """Accelerometer filter settings (paper eq. 8-11).

    Attributes
    ----------
    beta : float
        Process noise Q = beta I per step (paper: 0.00617).
    r_factor : float
        k of R = k cov(a_i) for the held-position measurement (paper's best: 10).
    zupt_std_mps : float
        Std of the zero-velocity measurement while stationary (ZVC on velocity).
    """

    beta: float = PAPER_BETA
    r_factor: float = 10.0
    zupt_std_mps: float = 1e-3

    def __post_init__(self) -> None:
        if not self.beta >= 0:
            raise SettingsError(f"beta must be >= 0, got {self.beta}")
        if not self.r_factor > 0:
            raise SettingsError(f"r_factor must be > 0, got {self.r_factor}")
        if not self.zupt_std_mps > 0:
            raise SettingsError(f"zupt_std_mps must be > 0, got {self.zupt_std_mps}")


def gyro_model(dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A, B, C of paper eq. (4)-(5) for a step of ``dt`` seconds."""
    A = np.array([[1.0, -dt], [0.0, 1.0]])
    B = np.array([dt, 0.0])
    C = np.array([1.0, 0.0])
    return A, B, C


def accel_model(dt: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """D, F, H of paper eq. (8)-(9) for a step of ``dt`` seconds."""
    D = np.array([[1.0, dt, -0.5 * dt * dt], [0.0, 1.0, -dt], [0.0, 0.0, 1.0]])
    F = np.array([0.5 * dt * dt, dt, 0.0])
    H = np.array([1.0, 0.0, 0.0])
    return D, F, H
