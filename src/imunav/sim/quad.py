"""Quadrotor motions: attitude from the thrust vector, optional rotor drag, IMU lever arm and rotor frame.

A :class:`Quadrotor` flies a *path* of its centre of mass (CoM): position, velocity, acceleration
and yaw as functions of time (a :class:`~imunav.sim.motion.Motion` of position and yaw ramps, or a
:class:`SinesPath`). Its attitude is not free: the rotors push along their own z axis, so

    a_w - g_w = T z_r + d_w,      g_w = (0, 0, -g),

with ``T`` the thrust per unit mass and ``d_w`` the rotor drag. Without drag, the rotor z axis is
along the specific force ``a_w - g_w`` (the body tilts by about ``atan(a_horizontal / g)`` to
accelerate, the accelerometer's x and y read 0). With drag (the usual first-order model, e.g.
Martin and Salaün 2010, Svacha et al. 2017), the rotor-plane components of the specific force are

    d_r = -diag(mu_x, mu_y, 0) v_r,       v_r = rot_wr^T v_w   (CoM velocity, no wind),

so the thrust direction is ``a_w - g_w - d_w``; it depends on the attitude through ``v_r``, and a
fixed-point iteration (each step shrinks the error by about ``mu |v| / g``: 0.2 at 7 m/s with mu =
0.3) converges to rounding in about 10 steps (at most 30 are taken). Yaw is the path's yaw
(``rot_wr = Rz(yaw) Ry(pitch) Rx(roll)``).

The IMU is mounted at a lever arm ``r_b`` from the CoM (IMU frame) and its axes are rotated from the
rotor axes by ``rot_br`` (``x_b = rot_br x_r``), so ``rot_wb = rot_wr rot_br^T``. The generator
differentiates the IMU's own position ``p_imu = p_cm + rot_wb r_b``; its specific force is then
exactly ``f_cm + alpha x r + omega x (omega x r)`` (body frame) without a separate term. The IMU
velocity's ``d(rot_wb r_b)/dt`` is a central difference (h = 1e-5 s: truncation ~1e-10 m/s, rounding
~1e-12 m/s); with a minimum-jerk path the body rate steps at each start and stop, so the lever-arm
velocity steps there too -- use the septic (minimum-snap) profile with a lever arm.

:class:`SinesPath` is a long flight that never rests after its first seconds: a sum of sines in x,
y, z and yaw, faded in by a minimum-snap envelope, scaled so that the peak tilt is a given angle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, euler_to_rotation
from imunav.records import FloatArray
from imunav.sim.motion import Vec3, septic_ramp, thrust_roll_pitch

_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_LEVER_STEP_S = 1e-5
_MAX_DRAG_ITERATIONS = 30


class FlightPath(Protocol):
    """The centre of mass's path: what :class:`Quadrotor` flies (world frame, z up)."""

    @property
    def duration_s(self) -> float:
        """Length, s."""
        ...

    def position(self, t_s: ArrayLike) -> FloatArray:
        """CoM position, m, (n, 3)."""
        ...

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """CoM velocity, m/s, (n, 3)."""
        ...

    def acceleration(self, t_s: ArrayLike) -> FloatArray:
        """CoM acceleration (gravity not included), m/s^2, (n, 3)."""
        ...

    def yaw_rad(self, t_s: ArrayLike) -> FloatArray:
        """Heading of the rotor frame, rad, (n,)."""
        ...

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Closed intervals outside which the path is at rest."""
        ...


def _vec(name: str, value: ArrayLike, size: int) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise SettingsError(f"{name} must be {size} finite numbers, got {value!r}")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True, eq=False)
class Quadrotor:
    """A quadrotor flying ``path`` (see the module docstring); a :class:`~imunav.sim.MotionLike`.

    Attributes
    ----------
    path : FlightPath
        Centre-of-mass path and yaw.
    drag_per_s : (2,) tuple of float
        Rotor-drag coefficients (mu_x, mu_y) along the rotor x and y axes, 1/s (0: no drag).
    lever_arm_m : (3,) tuple of float
        IMU position relative to the CoM, IMU frame, m.
    rotor_rotvec_rad : (3,) tuple of float
        Rotation ``rot_br`` (rotor axes -> IMU axes) as a rotation vector, rad.
    gravity_mps2 : float
        Gravity, m/s^2 (should match the simulation's).
    name : str
        Label carried into the log's metadata.
    params : mapping
        The scenario's (drawn) parameters, copied into the truth's metadata.
    """

    path: FlightPath
    drag_per_s: tuple[float, ...] = (0.0, 0.0)
    lever_arm_m: tuple[float, ...] = _ZERO3
    rotor_rotvec_rad: tuple[float, ...] = _ZERO3
    gravity_mps2: float = STANDARD_GRAVITY_MPS2
    name: str = "quadrotor"
    params: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "drag_per_s", _vec("drag_per_s", self.drag_per_s, 2))
        object.__setattr__(self, "lever_arm_m", _vec("lever_arm_m", self.lever_arm_m, 3))
        object.__setattr__(self, "rotor_rotvec_rad", _vec("rotor_rotvec_rad", self.rotor_rotvec_rad, 3))
        if any(mu < 0.0 for mu in self.drag_per_s):
            raise SettingsError(f"drag_per_s must be >= 0, got {self.drag_per_s}")
        if not (np.isfinite(self.gravity_mps2) and self.gravity_mps2 > 0.0):
            raise SettingsError(f"gravity_mps2 must be > 0, got {self.gravity_mps2!r}")

    @property
    def duration_s(self) -> float:
        """Length of the flight, s."""
        return self.path.duration_s

    @property
    def rot_br(self) -> Rotation:
        """Rotor axes -> IMU axes."""
        return Rotation.from_rotvec(np.asarray(self.rotor_rotvec_rad))

    def rotor_rotation(self, t_s: ArrayLike) -> Rotation:
        """Attitude of the rotor frame ``rot_wr``: rotor z along the thrust (drag solved iteratively)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        gravity_w = np.array([0.0, 0.0, self.gravity_mps2])
        mu = np.array([self.drag_per_s[0], self.drag_per_s[1], 0.0])
        both = getattr(self.path, "derivatives", None)
        if callable(both):  # one evaluation for yaw, velocity and acceleration
            d = both(t, 2)
            accel_w, yaw, vel = d[2][:, :3], d[0][:, 3], d[1][:, :3]
        else:
            accel_w, yaw = self.path.acceleration(t), self.path.yaw_rad(t)
            vel = self.path.velocity(t) if np.any(mu) else None
        force_w = accel_w + gravity_w  # a_w - g_w
        vel_w = vel if np.any(mu) else None
        thrust = force_w
        for _ in range(_MAX_DRAG_ITERATIONS):
            roll_pitch = thrust_roll_pitch(thrust - gravity_w, yaw, self.gravity_mps2)
            rot_wr = euler_to_rotation(np.column_stack([roll_pitch, yaw]))
            if vel_w is None:
                return rot_wr
            drag_w = rot_wr.apply(-mu * rot_wr.inv().apply(vel_w))
            new = force_w - drag_w
            change = float(np.max(np.abs(new - thrust)))
            thrust = new
            if change < 1e-13 * self.gravity_mps2:
                break
        roll_pitch = thrust_roll_pitch(thrust - gravity_w, yaw, self.gravity_mps2)
        return euler_to_rotation(np.column_stack([roll_pitch, yaw]))

    def rotation(self, t_s: ArrayLike) -> Rotation:
        """Attitude of the IMU ``rot_wb = rot_wr rot_br^T``."""
        rot_wr = self.rotor_rotation(t_s)
        if not any(self.rotor_rotvec_rad):
            return rot_wr
        return rot_wr * self.rot_br.inv()

    def _lever_w(self, t: FloatArray) -> FloatArray:
        return np.asarray(self.rotation(t).apply(np.asarray(self.lever_arm_m)), dtype=np.float64).reshape(
            -1, 3
        )

    def position(self, t_s: ArrayLike) -> FloatArray:
        """Position of the IMU, world frame, m, (n, 3) (the CoM starts at the origin)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        pos = self.path.position(t)
        return pos + self._lever_w(t) if any(self.lever_arm_m) else pos

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """Velocity of the IMU, world frame, m/s, (n, 3)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        vel = self.path.velocity(t)
        if not any(self.lever_arm_m):
            return vel
        h = _LEVER_STEP_S
        return vel + (self._lever_w(t + h) - self._lever_w(t - h)) / (2.0 * h)

    def acceleration(self, t_s: ArrayLike) -> FloatArray:
        """Acceleration of the centre of mass (not of the IMU), world frame, m/s^2, (n, 3)."""
        return self.path.acceleration(t_s)

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Those of the path."""
        return self.path.moving_intervals()

    def meta(self) -> dict[str, Any]:
        """What a fitting test needs to know: the drag, lever arm, rotor rotation and the drawn parameters."""
        return {
            "model": "quadrotor",
            "drag_per_s": list(self.drag_per_s),
            "lever_arm_m": list(self.lever_arm_m),
            "rotor_rotvec_rad": list(self.rotor_rotvec_rad),
            "params": dict(self.params),
        }


@dataclass(frozen=True, eq=False)
class SinesPath:
    """Rest, then a never-stopping sum of sines in x, y, z and yaw (a :class:`FlightPath`).

    ``q_j(t) = sum_k amp[k, j] sin(omega[k, j] t + phase[k, j])`` for the columns j = x, y, z (m) and
    yaw (rad), multiplied by an envelope that is 0 until ``rest_s`` and rises to 1 over ``fade_s``
    along the minimum-snap ramp (so the start from rest is smooth). Use :meth:`random` for a
    flight scaled to a peak tilt.

    Attributes
    ----------
    duration_s : float
        Length, s.
    amp, omega, phase : (k, 4) float arrays
        Amplitudes (m, m, m, rad), angular frequencies (rad/s) and phases (rad) per component.
    rest_s, fade_s : float
        Rest at the start and the fade-in time, s.
    """

    duration_s: float
    amp: FloatArray
    omega: FloatArray
    phase: FloatArray
    rest_s: float = 3.0
    fade_s: float = 5.0

    def __post_init__(self) -> None:
        for name in ("amp", "omega", "phase"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            if arr.ndim != 2 or arr.shape[1] != 4 or not np.all(np.isfinite(arr)):
                raise SettingsError(f"SinesPath.{name} must be a finite (k, 4) array, got shape {arr.shape}")
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if not self.amp.shape == self.omega.shape == self.phase.shape:
            raise SettingsError("SinesPath: amp, omega and phase must have the same shape")
        if not (self.rest_s >= 0.0 and self.fade_s > 0.0 and self.duration_s > self.rest_s + self.fade_s):
            raise SettingsError(
                f"SinesPath needs rest_s >= 0, fade_s > 0 and duration_s > rest_s + fade_s, got "
                f"{self.rest_s!r}, {self.fade_s!r}, {self.duration_s!r}"
            )

    @classmethod
    def random(
        cls,
        rng: np.random.Generator,
        *,
        duration_s: float,
        tilt_max_deg: float = 25.0,
        components: int = 5,
        period_s: tuple[float, float] = (4.0, 20.0),
        climb_m: float = 0.3,
        yaw_rate_max_dps: float = 45.0,
        rest_s: float = 3.0,
        fade_s: float = 5.0,
        gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    ) -> SinesPath:
        """A random flight whose peak tilt (on a 20 Hz grid) is ``tilt_max_deg``.

        Horizontal components have periods in ``period_s``; height moves by about ``climb_m`` with
        periods of 10-40 s; yaw is a sum of three sines of periods 10-60 s whose rates add up to
        ``yaw_rate_max_dps``. The horizontal amplitudes are scaled (twice, the tilt being almost
        linear in them) so that the peak tilt is the target.
        """
        if not 0.0 < tilt_max_deg < 60.0:
            raise SettingsError(f"tilt_max_deg must be in (0, 60), got {tilt_max_deg!r}")
        k = int(components)
        omega = np.zeros((k, 4))
        amp = np.zeros((k, 4))
        omega[:, :2] = 2 * np.pi / rng.uniform(*period_s, (k, 2))
        amp[:, :2] = rng.uniform(0.3, 1.0, (k, 2)) / omega[:, :2] ** 2  # accelerations of similar size
        omega[:, 2] = 2 * np.pi / rng.uniform(10.0, 40.0, k)
        amp[:, 2] = climb_m / k * rng.uniform(0.5, 1.5, k)
        omega[:3, 3] = 2 * np.pi / rng.uniform(10.0, 60.0, min(3, k))
        weights = rng.uniform(0.5, 1.0, min(3, k))
        amp[:3, 3] = math.radians(yaw_rate_max_dps) * weights / weights.sum() / omega[:3, 3]
        phase = rng.uniform(-np.pi, np.pi, (k, 4))
        path = cls(duration_s, amp, omega, phase, rest_s, fade_s)
        grid = np.arange(0.0, duration_s, 0.05)
        target = math.tan(math.radians(tilt_max_deg))
        for _ in range(3):
            acc = path.acceleration(grid)
            tilt = np.hypot(acc[:, 0], acc[:, 1]) / (gravity_mps2 + acc[:, 2])
            amp = amp.copy()
            amp[:, :2] *= target / float(tilt.max())
            path = cls(duration_s, amp, omega, phase, rest_s, fade_s)
        return path

    def derivatives(self, t_s: ArrayLike, order: int = 2) -> list[FloatArray]:
        """Derivatives 0 .. ``order`` (<= 2) of ``envelope * q``, each (n, 4) (x, y, z, yaw).

        One evaluation of the sines for all orders (what :class:`Quadrotor` needs per call).
        """
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        e = septic_ramp((t - self.rest_s) / self.fade_s)
        env = [e[0][:, None], e[1][:, None] / self.fade_s, e[2][:, None] / self.fade_s**2]
        q = [np.zeros((t.size, 4)) for _ in range(order + 1)]
        for amp, omega, phase in zip(self.amp, self.omega, self.phase, strict=True):
            arg = t[:, None] * omega + phase
            s = np.sin(arg)
            q[0] += amp * s
            if order >= 1:
                q[1] += (amp * omega) * np.cos(arg)
            if order >= 2:
                q[2] -= (amp * omega**2) * s
        # Leibniz: (e q)^(k) = sum_i C(k, i) e^(i) q^(k - i)
        out: list[FloatArray] = []
        for k in range(order + 1):
            total = np.zeros((t.size, 4))
            for i in range(k + 1):
                total += math.comb(k, i) * env[i] * q[k - i]
            out.append(total)
        return out

    def _eval(self, t_s: ArrayLike, order: int) -> FloatArray:
        return np.asarray(self.derivatives(t_s, order)[order], dtype=np.float64)

    def position(self, t_s: ArrayLike) -> FloatArray:
        """CoM position, m, (n, 3); the origin until ``rest_s``."""
        return self._eval(t_s, 0)[:, :3]

    def velocity(self, t_s: ArrayLike) -> FloatArray:
        """CoM velocity, m/s, (n, 3)."""
        return self._eval(t_s, 1)[:, :3]

    def acceleration(self, t_s: ArrayLike) -> FloatArray:
        """CoM acceleration, m/s^2, (n, 3)."""
        return self._eval(t_s, 2)[:, :3]

    def yaw_rad(self, t_s: ArrayLike) -> FloatArray:
        """Yaw, rad, (n,); 0 until ``rest_s``."""
        return self._eval(t_s, 0)[:, 3]

    def moving_intervals(self) -> tuple[tuple[float, float], ...]:
        """Moving from ``rest_s`` to the end."""
        return ((self.rest_s, self.duration_s),)
