"""Smooth rigid-body motions: position ``p_w(t)`` and attitude ``rot_wb(t)`` as functions of time.

A :class:`Motion` is a rest pose plus a sum of *ramps*. A ramp (by default) moves a 3-vector (a
displacement in m, or a change of (roll, pitch, yaw) in rad) from 0 to ``delta`` over ``[start_s, start_s +
duration_s]`` along the septic minimum-snap profile

    s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7,   tau in [0, 1],

whose velocity, acceleration and jerk are zero at both ends. Position is therefore C3 and the
attitude C2 in Euler mode; in thrust mode (a quadrotor, whose roll and pitch follow the
acceleration) the attitude is C1 (the body rate depends on the jerk, which is continuous). Starts
and stops from rest are clean: the body rate and the specific force leave their rest values
smoothly. Outside ``[0, duration_s]`` the body is at rest (the pose at 0 before, the final pose
after), so an IMU sample whose averaging interval reaches before 0 is well defined. A ramp may
instead follow the quintic minimum-jerk profile (``profile="minjerk"``), the usual model of a
quadrotor's point-to-point move (:mod:`imunav.sim.quad`).

Anything with the attributes of :class:`MotionLike` can be simulated; :class:`Motion` is the
concrete, validated form every scenario returns.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, euler_to_rotation
from imunav.records import BoolArray, FloatArray

Vec3 = tuple[float, float, float]

_ZERO3: Vec3 = (0.0, 0.0, 0.0)


def septic_ramp(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-snap ramp ``s(tau)`` and its first two derivatives with respect to ``tau``.

    Parameters
    ----------
    tau : (n,) array_like
        Normalised time; values outside [0, 1] are clipped (the ramp holds 0 before, 1 after).

    Returns
    -------
    s, ds, dds : (n,) float64
        ``s`` in [0, 1]; ``s(0) = 0``, ``s(1) = 1`` exactly; ``ds``, ``dds`` (and the jerk) vanish at
        both ends.
    """
    x = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    x2 = x * x
    x3 = x2 * x
    s = x3 * x * (35.0 + x * (-84.0 + x * (70.0 - 20.0 * x)))
    ds = x3 * (140.0 + x * (-420.0 + x * (420.0 - 140.0 * x)))
    dds = x2 * (420.0 + x * (-1680.0 + x * (2100.0 - 840.0 * x)))
    return s, ds, dds


def minimum_jerk_ramp(tau: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Minimum-jerk ramp ``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5`` and its first two derivatives.

    Velocity and acceleration vanish at both ends; the jerk does not (``60`` at both ends), so in
    thrust mode the body rate steps from 0 when the move starts. Acceleration peaks at
    ``tau = 1/2 -+ sqrt(3)/6``, where the jerk is zero (constant tilt, the gyro reads its bias).

    Parameters
    ----------
    tau : (n,) array_like
        Normalised time; clipped to [0, 1].

    Returns
    -------
    s, ds, dds : (n,) float64
    """
    x = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    x2 = x * x
    s = x2 * x * (10.0 + x * (-15.0 + 6.0 * x))
    ds = x2 * (30.0 + x * (-60.0 + 30.0 * x))
    dds = x * (60.0 + x * (-180.0 + 120.0 * x))
    return s, ds, dds


#: Ramp profiles by name: ``"septic"`` (minimum snap, the default) and ``"minjerk"`` (quintic).
PROFILES = {"septic": septic_ramp, "minjerk": minimum_jerk_ramp}


def _vec3(name: str, value: ArrayLike) -> Vec3:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise SettingsError(f"{name} must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class Ramp:
    """A smooth change of a 3-vector by ``delta`` over ``[start_s, start_s + duration_s]``.

    Attributes
    ----------
    start_s : float
        When the change starts, s (motion time, >= 0).
    duration_s : float
        How long it takes, s (> 0).
    delta : (3,) tuple of float
        Total change: a displacement in the world frame (m) for a position ramp, or a change of
        (roll, pitch, yaw) (rad) for an attitude ramp.
    profile : {"septic", "minjerk"}
        Shape of the change: minimum snap (C3, default) or minimum jerk (C2; see
        :func:`minimum_jerk_ramp`).
    """

    start_s: float
    duration_s: float
    delta: Vec3
    profile: str = "septic"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.start_s) and self.start_s >= 0.0):
            raise SettingsError(f"Ramp.start_s must be finite and >= 0, got {self.start_s!r}")
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise SettingsError(f"Ramp.duration_s must be finite and > 0, got {self.duration_s!r}")
        object.__setattr__(self, "delta", _vec3("Ramp.delta", self.delta))
        if self.profile not in PROFILES:
            raise SettingsError(f"Ramp.profile must be one of {tuple(PROFILES)}, got {self.profile!r}")

    @property
    def stop_s(self) -> float:
        """When the change ends, s."""
        return self.start_s + self.duration_s

    def evaluate(self, t_s: FloatArray, order: int) -> FloatArray:
        """Value (order 0), rate (1) or second derivative (2) at times ``t_s``, shape (n, 3)."""
        tau = (t_s - self.start_s) / self.duration_s
        s = PROFILES[self.profile](tau)[order] / self.duration_s**order
        return np.asarray(s[:, None] * np.asarray(self.delta), dtype=np.float64)


@runtime_checkable
class MotionLike(Protocol):
    """What the generator needs from a motion (world frame: z up; see :mod:`imunav`).

    ``position`` and ``velocity`` must be consistent (``velocity`` is the exact derivative); the
    body must be at rest outside the ``moving_intervals`` and outside ``[0, duration_s]``.
    """

    @property
    def duration_s(self) -> float:
        """Length of the motion, s (it starts at 0)."""
        ...

    def position(self, t_s: ArrayLike) -> FloatArray:
        """Position of the body origin in the world frame, m, shape (n, 3)."""
        ...

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """Velocity in the world frame, m/s, shape (n, 3)."""
        ...

    def rotation(self, t_s: ArrayLike) -> Rotation:
        """Attitude ``rot_wb`` at each time (a scipy Rotation of length n)."""
        ...

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Closed time intervals (start, stop) outside which the body is exactly at rest."""
        ...


@dataclass(frozen=True)
class Motion:
    """A rest pose plus smooth position and attitude ramps (see the module docstring).

    Attributes
    ----------
    duration_s : float
        Length of the motion, s; every ramp lies in ``[0, duration_s]``.
    position_ramps : tuple of Ramp
        Displacements of the body origin in the world frame, m. The start position is the origin.
    attitude_ramps : tuple of Ramp
        Changes of (roll, pitch, yaw), rad, added to ``euler0_rad``. In thrust mode only the yaw
        component may be nonzero (roll and pitch follow the acceleration).
    euler0_rad : (3,) tuple of float
        Initial (roll, pitch, yaw), rad. Thrust mode requires roll = pitch = 0 (level at rest).
    thrust_aligned : bool
        Quadrotor mode: body z is kept along the thrust ``a_w - g_w``, so the body tilts by about
        ``atan(a_horizontal / g)`` to accelerate, and the accelerometer's x and y read 0.
    gravity_mps2 : float
        Gravity used to tilt the body in thrust mode, m/s^2 (should match the simulation's).
    name : str
        Label carried into the log's metadata.
    """

    duration_s: float
    position_ramps: tuple[Ramp, ...] = ()
    attitude_ramps: tuple[Ramp, ...] = ()
    euler0_rad: Vec3 = _ZERO3
    thrust_aligned: bool = False
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    name: str = "motion"
    _intervals: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise SettingsError(f"Motion.duration_s must be finite and > 0, got {self.duration_s!r}")
        object.__setattr__(self, "position_ramps", tuple(self.position_ramps))
        object.__setattr__(self, "attitude_ramps", tuple(self.attitude_ramps))
        object.__setattr__(self, "euler0_rad", _vec3("Motion.euler0_rad", self.euler0_rad))
        for ramp in (*self.position_ramps, *self.attitude_ramps):
            if ramp.stop_s > self.duration_s * (1.0 + 1e-12):
                raise SettingsError(
                    f"a ramp ends at {ramp.stop_s:g} s, after the motion's duration {self.duration_s:g} s"
                )
        if not (np.isfinite(self.gravity_mps2) and self.gravity_mps2 > 0.0):
            raise SettingsError(f"Motion.gravity_mps2 must be > 0, got {self.gravity_mps2!r}")
        if self.thrust_aligned:
            if self.euler0_rad[0] != 0.0 or self.euler0_rad[1] != 0.0:
                raise SettingsError(
                    f"thrust mode starts level: euler0_rad roll/pitch must be 0, got {self.euler0_rad}"
                )
            if any(r.delta[0] != 0.0 or r.delta[1] != 0.0 for r in self.attitude_ramps):
                raise SettingsError(
                    "thrust mode: attitude ramps may change yaw only (roll/pitch follow thrust)"
                )
        object.__setattr__(self, "_intervals", _merge_intervals(self.position_ramps + self.attitude_ramps))

    # -- kinematics -------------------------------------------------------------------------

    def _sum(self, ramps: tuple[Ramp, ...], t_s: ArrayLike, order: int) -> FloatArray:
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        out = np.zeros((t.size, 3))
        for ramp in ramps:
            out += ramp.evaluate(t, order)
        return out

    def position(self, t_s: ArrayLike) -> FloatArray:
        """Position of the body origin in the world frame, m, shape (n, 3); (0, 0, 0) at rest start."""
        return self._sum(self.position_ramps, t_s, 0)

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """Velocity in the world frame, m/s, shape (n, 3) (exact derivative of :meth:`position`)."""
        return self._sum(self.position_ramps, t_s, 1)

    def acceleration(self, t_s: ArrayLike) -> FloatArray:
        """Acceleration in the world frame, m/s^2, shape (n, 3) (gravity not included)."""
        return self._sum(self.position_ramps, t_s, 2)

    def euler_rad(self, t_s: ArrayLike) -> FloatArray:
        """(roll, pitch, yaw), rad, shape (n, 3), with ``rot_wb = Rz(yaw) Ry(pitch) Rx(roll)``."""
        euler = self._sum(self.attitude_ramps, t_s, 0) + np.asarray(self.euler0_rad, dtype=np.float64)
        if self.thrust_aligned:
            euler[:, :2] = thrust_roll_pitch(self.acceleration(t_s), euler[:, 2], self.gravity_mps2)
        return euler

    def yaw_rad(self, t_s: ArrayLike) -> FloatArray:
        """Yaw, rad, shape (n,) (what a :class:`~imunav.sim.quad.Quadrotor` flying this path holds)."""
        return self._sum(self.attitude_ramps, t_s, 0)[:, 2] + self.euler0_rad[2]

    def rotation(self, t_s: ArrayLike) -> Rotation:
        """Attitude ``rot_wb`` at each time, a scipy Rotation of length n."""
        return euler_to_rotation(self.euler_rad(t_s))

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Merged closed intervals (start, stop), s, covering every ramp; at rest elsewhere."""
        return self._intervals

    def stationary(self, t_s: ArrayLike) -> BoolArray:
        """True where the body is at rest at time ``t_s`` (zero linear and angular velocity), shape (n,)."""
        return instant_stationary(self, t_s)


def thrust_roll_pitch(accel_w: FloatArray, yaw_rad: FloatArray, gravity_mps2: float) -> FloatArray:
    """Roll and pitch that put body z along the thrust ``a_w + (0, 0, g)``, shape (n, 2), rad.

    With ``rot_wb = Rz(yaw) Ry(pitch) Rx(roll)``, body z in the yaw-rotated frame is
    ``(cos(roll) sin(pitch), -sin(roll), cos(roll) cos(pitch))``; matching it to the unit thrust
    ``u`` gives ``pitch = atan2(u_x, u_z)`` and ``roll = -asin(u_y)``.
    """
    thrust = accel_w + np.array([0.0, 0.0, gravity_mps2])
    cy, sy = np.cos(yaw_rad), np.sin(yaw_rad)
    tx = cy * thrust[:, 0] + sy * thrust[:, 1]
    ty = -sy * thrust[:, 0] + cy * thrust[:, 1]
    tz = thrust[:, 2]
    if np.any(tz <= 0.0):
        raise SettingsError("thrust mode: the downward acceleration reaches g (the thrust would point down)")
    pitch = np.arctan2(tx, tz)
    roll = np.arctan2(-ty, np.hypot(tx, tz))
    return np.stack([roll, pitch], axis=-1)


def _merge_intervals(ramps: tuple[Ramp, ...]) -> tuple[tuple[float, float], ...]:
    spans = sorted((r.start_s, r.stop_s) for r in ramps)
    merged: list[tuple[float, float]] = []
    for start, stop in spans:
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], stop))
        else:
            merged.append((start, stop))
    return tuple(merged)


def instant_stationary(motion: MotionLike, t_s: ArrayLike) -> BoolArray:
    """True where ``t_s`` lies in no open moving interval of ``motion`` (at rest at that instant)."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    moving = np.zeros(t.shape, dtype=np.bool_)
    for start, stop in motion.moving_intervals():
        moving |= (t > start) & (t < stop)
    return ~moving


def interval_stationary(motion: MotionLike, t_lo_s: FloatArray, t_hi_s: FloatArray) -> BoolArray:
    """True where the body is at rest over the whole of ``(t_lo_s, t_hi_s]``, shape (n,).

    An interval is at rest when it overlaps no moving interval ``(start, stop)``; one that only
    touches a moving interval at an end point is at rest (velocity and rate are 0 there).
    """
    moving = np.zeros(np.shape(t_hi_s), dtype=np.bool_)
    for start, stop in motion.moving_intervals():
        moving |= (t_hi_s > start) & (t_lo_s < stop)
    return ~moving


@dataclass(frozen=True)
class MountedMotion:
    """The motion of a sensor mounted on a moving body with a fixed rotation ``rot_body_sensor``.

    The sensor sits at the body origin (no lever arm); its attitude is
    ``rot_w_sensor(t) = rot_wb(t) * rot_body_sensor``. Truth and readings are then in the sensor's
    own frame, the frame an IMU-only tool knows: the mounting misalignment changes which sensor
    axes see the motion, not what can be scored.
    """

    body: MotionLike
    rot_body_sensor: Rotation

    @property
    def duration_s(self) -> float:
        """Length of the motion, s."""
        return self.body.duration_s

    @property
    def name(self) -> str:
        """The body motion's name."""
        return str(getattr(self.body, "name", type(self.body).__name__))

    def position(self, t_s: ArrayLike) -> FloatArray:
        """Position of the sensor (= body origin), world frame, m, (n, 3)."""
        return self.body.position(t_s)

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """Velocity, world frame, m/s, (n, 3)."""
        return self.body.velocity(t_s)

    def rotation(self, t_s: ArrayLike) -> Rotation:
        """Attitude of the sensor ``rot_w_sensor``."""
        return self.body.rotation(t_s) * self.rot_body_sensor

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Those of the body."""
        return self.body.moving_intervals()
