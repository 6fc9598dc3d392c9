"""Frozen, validated data records: :class:`ImuLog`, :class:`Calibration`, :class:`Trajectory`.

Records check shapes, dtype, finiteness and monotonic time when they are built and say
what they got. Records own their data: arrays are stored read-only, and an input array that
anything else could still write to (the caller's array, or a view of one) is copied, so changing
it after construction never changes a record. An array nothing can write to (another record's,
or one handed over with :func:`hand_over`) is shared without a copy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from imunav._types import BoolArray, FloatArray
from imunav.errors import RecordError

__all__ = [
    "ASSUMED_CALIBRATION_SAMPLES",
    "BoolArray",
    "Calibration",
    "FloatArray",
    "GroundTruth",
    "ImuLog",
    "Trajectory",
    "as_mask",
    "as_time_series",
    "as_vector_series",
    "hand_over",
    "path_length_m",
]


def _frozen(arr: NDArray[Any]) -> NDArray[Any]:
    view = arr.view()
    view.flags.writeable = False
    return view


def hand_over(arr: NDArray[Any]) -> NDArray[Any]:
    """Make ``arr`` read-only so a record can take it without a copy (the producer's promise).

    For code that allocated ``arr`` itself and will not write to it again (the pipeline's
    outputs, a reader's parsed columns). Returns ``arr``.
    """
    arr.flags.writeable = False
    return arr


def _nothing_writes(arr: NDArray[Any]) -> bool:
    """True when no array in ``arr``'s base chain is writeable and it ends in memory nobody can change."""
    base: Any = arr
    while isinstance(base, np.ndarray):
        if base.flags.writeable:
            return False
        base = base.base
    return base is None or isinstance(base, bytes)


def _owned(value: ArrayLike, arr: NDArray[Any]) -> NDArray[Any]:
    """``arr`` (``value`` converted) as a read-only array that only the record can reach."""
    shared = isinstance(value, np.ndarray) and np.may_share_memory(arr, value)
    if shared and _nothing_writes(arr):
        return arr
    if shared:
        arr = arr.copy()
    arr.flags.writeable = False  # a fresh array: only the record holds it
    return arr


def as_vector_series(name: str, value: ArrayLike, n: int | None = None) -> FloatArray:
    """Return ``value`` as a read-only float64 array of shape (n, 3), or raise RecordError."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise RecordError(f"expected {name} of shape (n, 3), got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise RecordError(f"expected {name} of shape ({n}, 3) to match the time stamps, got {arr.shape}")
    _check_finite(name, arr)
    return _owned(value, arr)


def as_time_series(name: str, value: ArrayLike, *, strictly_increasing: bool = True) -> FloatArray:
    """Return ``value`` as a read-only float64 array of shape (n,), or raise RecordError."""
    arr = np.ascontiguousarray(value, dtype=np.float64)
    if arr.ndim != 1:
        raise RecordError(f"expected {name} of shape (n,), got {arr.shape}")
    _check_finite(name, arr)
    if strictly_increasing and arr.size > 1:
        steps = np.diff(arr)
        if not np.all(steps > 0):
            k = int(np.argmax(steps <= 0)) + 1
            raise RecordError(
                f"{name} must be strictly increasing: sample {k} has t={float(arr[k])}"
                f" after t={float(arr[k - 1])}"
            )
    return _owned(value, arr)


def as_mask(name: str, value: ArrayLike, n: int) -> BoolArray:
    """Return ``value`` as a read-only bool array of shape (n,), or raise RecordError."""
    arr = np.ascontiguousarray(value)
    if arr.shape != (n,):
        raise RecordError(f"expected {name} of shape ({n},), got {arr.shape}")
    if arr.dtype != np.bool_:
        raise RecordError(f"expected {name} of dtype bool, got {arr.dtype}")
    return _owned(value, arr)


def _check_finite(name: str, arr: FloatArray) -> None:
    # one pass with no temporary: a NaN or inf anywhere makes the sum non-finite (inf - inf is NaN);
    # a sum that overflows from finite values is told apart by the exact test
    if arr.size and not math.isfinite(float(np.sum(arr))) and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise RecordError(
            f"{name} has a non-finite value ({float(arr[tuple(bad)])}) at index {tuple(int(i) for i in bad)}"
        )


def _frozen_meta(meta: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(meta or {}))


@dataclass(frozen=True, eq=False)
class ImuLog:
    """A raw IMU recording in the body (sensor) frame.

    Attributes
    ----------
    t_s : (n,) float64
        Sample times in seconds, strictly increasing (any origin).
    gyro_b_radps : (n, 3) float64
        Angular rate of the body in the body frame, rad/s.
    accel_b_mps2 : (n, 3) float64
        Specific force in the body frame, m/s^2 (+9.81 on z at rest, level).
    meta : mapping
        Where the log came from (source file, format, topic, frame_id, units found, warnings).
    """

    t_s: FloatArray
    gyro_b_radps: FloatArray
    accel_b_mps2: FloatArray
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t_s = as_time_series("t_s", self.t_s)
        if t_s.size < 2:
            raise RecordError(f"an IMU log needs at least 2 samples, got {t_s.size}")
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(
            self, "gyro_b_radps", as_vector_series("gyro_b_radps", self.gyro_b_radps, t_s.size)
        )
        object.__setattr__(
            self, "accel_b_mps2", as_vector_series("accel_b_mps2", self.accel_b_mps2, t_s.size)
        )
        object.__setattr__(self, "meta", _frozen_meta(self.meta))

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def duration_s(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t_s[-1] - self.t_s[0])

    @property
    def rate_hz(self) -> float:
        """Median sample rate, Hz."""
        return float(1.0 / np.median(np.diff(self.t_s)))

    def slice(self, start: int, stop: int | None = None) -> ImuLog:
        """Return samples ``start:stop`` as a new log (same meta)."""
        sl = slice(start, stop)
        return ImuLog(self.t_s[sl], self.gyro_b_radps[sl], self.accel_b_mps2[sl], self.meta)

    def with_meta(self, **extra: Any) -> ImuLog:
        """Return the same samples with ``extra`` merged into meta."""
        return ImuLog(self.t_s, self.gyro_b_radps, self.accel_b_mps2, {**self.meta, **extra})


#: ``n_samples`` of a calibration that measured nothing (:func:`imunav.calibrate.assumed_calibration`,
#: CLI ``--no-static``); a measured static period has at least 10.
ASSUMED_CALIBRATION_SAMPLES = 2


@dataclass(frozen=True, eq=False)
class Calibration:
    """What the static period tells (paper §2.2-2.3, §3.1).

    Attributes
    ----------
    start_s, stop_s : float
        The static period used, in the log's own time.
    n_samples : int
        Samples in the static period.
    gyro_bias_b_radps : (3,)
        Mean gyro reading at rest, mu_0 of the paper.
    gyro_var_b : (3,)
        Per-axis gyro variance at rest, cov(omega_i) of eq. (7), (rad/s)^2.
    accel_mean_b_mps2 : (3,)
        Mean specific force at rest.
    accel_var_b : (3,)
        Per-axis accelerometer variance at rest, cov(a_i) of eq. (11), (m/s^2)^2.
    gravity_mps2 : float
        Local gravity magnitude seen by this sensor, |mean specific force|.
    euler0_rad : (3,)
        Initial (roll, pitch, yaw) from levelling; yaw is 0 by the world-frame convention.
    """

    start_s: float
    stop_s: float
    n_samples: int
    gyro_bias_b_radps: FloatArray
    gyro_var_b: FloatArray
    accel_mean_b_mps2: FloatArray
    accel_var_b: FloatArray
    gravity_mps2: float
    euler0_rad: FloatArray

    def __post_init__(self) -> None:
        for name in ("gyro_bias_b_radps", "gyro_var_b", "accel_mean_b_mps2", "accel_var_b", "euler0_rad"):
            arr = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (3,):
                raise RecordError(f"expected {name} of shape (3,), got {arr.shape}")
            _check_finite(name, arr)
            object.__setattr__(self, name, _owned(getattr(self, name), arr))
        if not (self.stop_s > self.start_s):
            raise RecordError(f"static period must have stop_s > start_s, got {self.start_s}..{self.stop_s}")
        if not np.isfinite(self.gravity_mps2) or self.gravity_mps2 <= 0:
            raise RecordError(f"gravity_mps2 must be positive, got {self.gravity_mps2!r}")

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view (lists, floats) for JSON summaries."""
        return {
            "start_s": self.start_s,
            "stop_s": self.stop_s,
            "n_samples": self.n_samples,
            "gyro_bias_b_radps": self.gyro_bias_b_radps.tolist(),
            "gyro_std_b_radps": np.sqrt(self.gyro_var_b).tolist(),
            "accel_mean_b_mps2": self.accel_mean_b_mps2.tolist(),
            "accel_std_b_mps2": np.sqrt(self.accel_var_b).tolist(),
            "gravity_mps2": self.gravity_mps2,
            "euler0_deg": np.degrees(self.euler0_rad).tolist(),
        }


def path_length_m(pos_m: FloatArray) -> float:
    """Length of the polyline through the positions (n, 3), m."""
    return float(np.sum(np.linalg.norm(np.diff(pos_m, axis=0), axis=1)))


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A navigation result in the world frame (see the package docstring for the conventions).

    Attributes
    ----------
    t_s : (n,)
        Sample times, s (the log's own time).
    pos_w_m : (n, 3)
        Position of the body origin in the world frame, m.
    vel_w_mps : (n, 3)
        Velocity in the world frame, m/s.
    euler_rad : (n, 3)
        (roll, pitch, yaw), rad, with ``rot_wb = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
    stationary : (n,) bool
        True where the body was found at rest: by the stationary detector (paper Alg. 1) for
        the paper's methods; for ``eskf``, where its rest update was applied (accepted or forced;
        not a turn in place, which is aided but not at rest).
    method : str
        Name of the method that made it (``raw``, ``lpf``, ``kf``, ``kf-zvc``, ...).
    gyro_bias_b_radps : (n, 3), optional
        Gyro bias the method used at each sample (calibration plus what the filters learnt).
    accel_bias_w_mps2 : (n, 3), optional
        Accelerometer bias state of the per-axis filters (world frame), where the method has one.
    compensated_rate_b_radps, compensated_accel_w_mps2 : (n, 3), optional
        What the filters (or the integrator) integrated: the body rate, rad/s, and the
        gravity-free world acceleration, m/s^2, less the filters' own bias states
        (``navigate(..., intermediates=True)``; the paper's Fig. 3-4).
    pos_std_m : (n, 3), optional
        Position standard deviation per world axis, m: the error-state filter's covariance
        (``eskf``), else the strapdown error budget since the last rest update
        (:mod:`imunav.validity`).
    unaided_s : (n,), optional
        Time since the last accepted rest update (the static period counts as one), s; with
        rotor-drag aiding (``eskf``), time since the solution was last aided (at rest, or in
        the air with drag updates).
    valid : (n,) bool, optional
        ``unaided_s`` within ``ValiditySettings.max_unaided_s``: where the solution can be trusted.
    calibration : Calibration, optional
    meta : mapping
    vel_std_mps : (n, 3), optional
        Velocity standard deviation per world axis, m/s: the error-state filter's covariance.
    """

    t_s: FloatArray
    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    euler_rad: FloatArray
    stationary: BoolArray
    method: str = "kf-zvc"
    gyro_bias_b_radps: FloatArray | None = None
    accel_bias_w_mps2: FloatArray | None = None
    compensated_rate_b_radps: FloatArray | None = None
    compensated_accel_w_mps2: FloatArray | None = None
    pos_std_m: FloatArray | None = None
    unaided_s: FloatArray | None = None
    valid: BoolArray | None = None
    calibration: Calibration | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    vel_std_mps: FloatArray | None = None

    def __post_init__(self) -> None:
        t_s = as_time_series("t_s", self.t_s)
        n = t_s.size
        object.__setattr__(self, "t_s", t_s)
        for name in ("pos_w_m", "vel_w_mps", "euler_rad"):
            object.__setattr__(self, name, as_vector_series(name, getattr(self, name), n))
        for name in (
            "gyro_bias_b_radps",
            "accel_bias_w_mps2",
            "compensated_rate_b_radps",
            "compensated_accel_w_mps2",
            "pos_std_m",
            "vel_std_mps",
        ):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, as_vector_series(name, getattr(self, name), n))
        object.__setattr__(self, "stationary", as_mask("stationary", self.stationary, n))
        if self.unaided_s is not None:
            unaided = as_time_series("unaided_s", self.unaided_s, strictly_increasing=False)
            if unaided.size != n:
                raise RecordError(f"expected unaided_s of shape ({n},), got {unaided.shape}")
            object.__setattr__(self, "unaided_s", unaided)
        if self.valid is not None:
            object.__setattr__(self, "valid", as_mask("valid", self.valid, n))
        object.__setattr__(self, "meta", _frozen_meta(self.meta))

    def __len__(self) -> int:
        return int(self.t_s.size)

    @property
    def quat_wxyz(self) -> FloatArray:
        """Attitude as unit quaternions (w, x, y, z), shape (n, 4)."""
        from imunav.frames import euler_to_quat_wxyz

        return euler_to_quat_wxyz(self.euler_rad)

    @property
    def path_length_m(self) -> float:
        """Length of the travelled path, m."""
        return path_length_m(self.pos_w_m)


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """A reference trajectory (simulator truth, Vicon, RTK, EKF) in its own world frame.

    Attributes
    ----------
    t_s : (n,)
        Times, s, in the same clock as the IMU log it belongs to.
    pos_w_m : (n, 3)
        Position, m.
    quat_wxyz : (n, 4), optional
        Attitude ``rot_wb`` as unit quaternions (w, x, y, z).
    vel_w_mps : (n, 3), optional
    gyro_bias_b_radps, accel_bias_b_mps2 : (n, 3), optional
        True sensor biases where known (simulator, EuRoC state ground truth).
    meta : mapping
        Source, frame notes (e.g. ``{"frame": "NED converted to ENU"}``).
    """

    t_s: FloatArray
    pos_w_m: FloatArray
    quat_wxyz: FloatArray | None = None
    vel_w_mps: FloatArray | None = None
    gyro_bias_b_radps: FloatArray | None = None
    accel_bias_b_mps2: FloatArray | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t_s = as_time_series("t_s", self.t_s)
        n = t_s.size
        object.__setattr__(self, "t_s", t_s)
        object.__setattr__(self, "pos_w_m", as_vector_series("pos_w_m", self.pos_w_m, n))
        for name in ("vel_w_mps", "gyro_bias_b_radps", "accel_bias_b_mps2"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, as_vector_series(name, getattr(self, name), n))
        if self.quat_wxyz is not None:
            q = np.ascontiguousarray(self.quat_wxyz, dtype=np.float64)
            if q.shape != (n, 4):
                raise RecordError(f"expected quat_wxyz of shape ({n}, 4), got {q.shape}")
            _check_finite("quat_wxyz", q)
            norm = np.linalg.norm(q, axis=1)
            if np.any(np.abs(norm - 1.0) > 1e-3):
                k = int(np.argmax(np.abs(norm - 1.0)))
                raise RecordError(f"quat_wxyz must be unit quaternions: row {k} has norm {norm[k]:.6f}")
            object.__setattr__(self, "quat_wxyz", _frozen(q / norm[:, None]))
        object.__setattr__(self, "meta", _frozen_meta(self.meta))

    def __len__(self) -> int:
        return int(self.t_s.size)

    def velocity_at(self, t_s: FloatArray) -> FloatArray:
        """World velocity (m, 3) at ``t_s``, m/s, truth frame: its own, interpolated, else central
        differences of the positions (20 Hz Vicon poses: ~1-2 cm/s of noise)."""
        if self.vel_w_mps is not None:
            v = self.vel_w_mps
        elif self.t_s.size >= 3:
            v = np.gradient(self.pos_w_m, self.t_s, axis=0)
        else:
            v = np.broadcast_to(np.diff(self.pos_w_m, axis=0) / np.diff(self.t_s)[:, None], (2, 3))
        return np.stack([np.interp(t_s, self.t_s, v[:, k]) for k in range(3)], axis=1)

    @property
    def euler_rad(self) -> FloatArray | None:
        """(roll, pitch, yaw) of the attitude, rad, or None when there is no attitude."""
        if self.quat_wxyz is None:
            return None
        from imunav.frames import quat_wxyz_to_euler

        return quat_wxyz_to_euler(self.quat_wxyz)
