"""Quadrotor flights with parameters drawn per seed (issue 9): minimum-jerk moves, yaw, long flights, drag.

Every function takes ``seed`` (:func:`imunav.sim.simulate` passes its own) and draws each
parameter left at ``None`` from ``numpy.random.default_rng([seed, 9])`` -- a stream of its own, so
the flight does not change when the sensor errors do. The drawn values are in the motion's
``params`` (and so in the truth's ``meta["motion"]``). Every flight takes the rotor-drag options of
:class:`~imunav.sim.quad.Quadrotor` (``drag_per_s``, ``lever_arm_m``, ``rotor_rotvec_rad``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from imunav.errors import SettingsError
from imunav.sim.motion import Motion, Ramp
from imunav.sim.quad import Quadrotor, SinesPath

_STREAM = 9
_MIN_REST_S = 2.0


def _rng(seed: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), _STREAM])


def _pick(value: float | None, draw: float) -> float:
    """``value`` if given, else the drawn one (always draw, so later draws do not shift)."""
    return float(draw) if value is None else float(value)


def _check_rest(name: str, value: float, minimum: float) -> None:
    if not (math.isfinite(value) and value >= minimum):
        raise SettingsError(f"{name} must be >= {minimum:g} s, got {value!r}")


def _quad(path: Any, name: str, params: dict[str, Any], drag: dict[str, Any]) -> Quadrotor:
    return Quadrotor(path, name=name, params=params, **drag)


def quad_minjerk(
    *,
    seed: int = 0,
    distance_m: float | None = None,
    move_s: float | None = None,
    heading_deg: float | None = None,
    rest_before_s: float = 2.0,
    rest_after_s: float = 2.0,
    profile: str = "minjerk",
    drag_per_s: tuple[float, float] = (0.0, 0.0),
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotor_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Quadrotor:
    """Rest, a minimum-jerk move of 1-4 m in 4-8 s towards a random horizontal heading, rest; yaw 0.

    The body tilts with the thrust (about atan(a / g), 3-10 deg peak); at the two acceleration
    peaks the jerk is zero: tilt constant, gyro reads its bias, ``|f|`` about g.
    """
    rng = _rng(seed)
    params = {
        "distance_m": _pick(distance_m, rng.uniform(1.0, 4.0)),
        "move_s": _pick(move_s, rng.uniform(4.0, 8.0)),
        "heading_deg": _pick(heading_deg, rng.uniform(-180.0, 180.0)),
    }
    _check_rest("rest_before_s", rest_before_s, _MIN_REST_S)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    h = math.radians(params["heading_deg"])
    d = params["distance_m"]
    ramp = Ramp(rest_before_s, params["move_s"], (d * math.cos(h), d * math.sin(h), 0.0), profile)
    path = Motion(rest_before_s + params["move_s"] + rest_after_s, position_ramps=(ramp,))
    drag = {"drag_per_s": drag_per_s, "lever_arm_m": lever_arm_m, "rotor_rotvec_rad": rotor_rotvec_rad}
    return _quad(path, "quad-minjerk", params, drag)


def quad_yaw_translate(
    *,
    seed: int = 0,
    yaw_deg: float | None = None,
    yaw_s: float | None = None,
    hover_s: float | None = None,
    distance_m: float | None = None,
    move_s: float | None = None,
    rest_before_s: float = 2.0,
    rest_after_s: float = 2.0,
    drag_per_s: tuple[float, float] = (0.0, 0.0),
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotor_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Quadrotor:
    """Rest, yaw by 45-180 deg (either way) in 2-4 s at hover, 0-1 s hover, then a minimum-jerk move.

    The move (1-4 m in 4-8 s) goes forward along the new heading, turned by up to 45 deg.
    """
    rng = _rng(seed)
    params = {
        "yaw_deg": _pick(yaw_deg, rng.uniform(45.0, 180.0) * rng.choice([-1.0, 1.0])),
        "yaw_s": _pick(yaw_s, rng.uniform(2.0, 4.0)),
        "hover_s": _pick(hover_s, rng.uniform(0.0, 1.0)),
        "distance_m": _pick(distance_m, rng.uniform(1.0, 4.0)),
        "move_s": _pick(move_s, rng.uniform(4.0, 8.0)),
        "heading_offset_deg": float(rng.uniform(-45.0, 45.0)),
    }
    _check_rest("rest_before_s", rest_before_s, _MIN_REST_S)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    if params["hover_s"] < 0.0:
        raise SettingsError(f"hover_s must be >= 0, got {params['hover_s']!r}")
    yaw = math.radians(params["yaw_deg"])
    turn = Ramp(rest_before_s, params["yaw_s"], (0.0, 0.0, yaw), "minjerk")
    start = turn.stop_s + params["hover_s"]
    h = yaw + math.radians(params["heading_offset_deg"])
    d = params["distance_m"]
    move = Ramp(start, params["move_s"], (d * math.cos(h), d * math.sin(h), 0.0), "minjerk")
    path = Motion(move.stop_s + rest_after_s, position_ramps=(move,), attitude_ramps=(turn,))
    drag = {"drag_per_s": drag_per_s, "lever_arm_m": lever_arm_m, "rotor_rotvec_rad": rotor_rotvec_rad}
    return _quad(path, "quad-yaw-translate", params, drag)


def quad_legs_minjerk(
    *,
    seed: int = 0,
    legs: int = 3,
    rest_before_s: float = 2.0,
    rest_after_s: float = 2.0,
    drag_per_s: tuple[float, float] = (0.0, 0.0),
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotor_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Quadrotor:
    """``legs`` minimum-jerk legs (1-3 m, 3-6 s, random heading, +-0.3 m height) with stops.

    Between legs: a full stop of 1-2 s at rest, then a yaw (minimum jerk, 1.5-2.5 s) to face the next
    leg's heading; the first leg flies from yaw 0 (sideways or backwards).
    """
    if legs < 1:
        raise SettingsError(f"legs must be >= 1, got {legs!r}")
    _check_rest("rest_before_s", rest_before_s, _MIN_REST_S)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    rng = _rng(seed)
    position: list[Ramp] = []
    attitude: list[Ramp] = []
    drawn: list[dict[str, float]] = []
    start, yaw = rest_before_s, 0.0
    for i in range(legs):
        d, heading = rng.uniform(1.0, 3.0), rng.uniform(-np.pi, np.pi)
        leg_s, climb = rng.uniform(3.0, 6.0), rng.uniform(-0.3, 0.3)
        stop_s, yaw_s = rng.uniform(1.0, 2.0), rng.uniform(1.5, 2.5)
        if i > 0:
            start += stop_s
            turn = (heading - yaw + math.pi) % (2.0 * math.pi) - math.pi
            attitude.append(Ramp(start, yaw_s, (0.0, 0.0, turn), "minjerk"))
            yaw += turn
            start += yaw_s
        delta = (float(d * np.cos(heading)), float(d * np.sin(heading)), float(climb))
        position.append(Ramp(start, leg_s, delta, "minjerk"))
        drawn.append({"distance_m": float(d), "heading_rad": float(heading), "leg_s": float(leg_s)})
        start += leg_s
    path = Motion(start + rest_after_s, position_ramps=tuple(position), attitude_ramps=tuple(attitude))
    drag = {"drag_per_s": drag_per_s, "lever_arm_m": lever_arm_m, "rotor_rotvec_rad": rotor_rotvec_rad}
    return _quad(path, "quad-legs-minjerk", {"legs": drawn}, drag)


def quad_long_flight(
    *,
    seed: int = 0,
    duration_s: float = 3600.0,
    tilt_max_deg: float = 25.0,
    rest_s: float = 3.0,
    drag_per_s: tuple[float, float] = (0.0, 0.0),
    lever_arm_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    rotor_rotvec_rad: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Quadrotor:
    """Rest ``rest_s``, then a smooth flight that never stops (sum of sines, peak tilt ``tilt_max_deg``).

    Horizontal periods 4-20 s, height +-0.3 m, yaw rate up to 45 deg/s (:meth:`SinesPath.random`).
    For hours of samples simulate it with ``sampling="increment"`` (no 2 kHz oversampling; the
    motion is smooth at 100 Hz, the two modes differ by O(dt^2) coning / sculling).
    """
    _check_rest("rest_s", rest_s, _MIN_REST_S)
    path = SinesPath.random(_rng(seed), duration_s=duration_s, tilt_max_deg=tilt_max_deg, rest_s=rest_s)
    params = {"duration_s": float(duration_s), "tilt_max_deg": float(tilt_max_deg)}
    drag = {"drag_per_s": drag_per_s, "lever_arm_m": lever_arm_m, "rotor_rotvec_rad": rotor_rotvec_rad}
    return _quad(path, "quad-long-flight", params, drag)


def quad_drag_flight(
    *,
    seed: int = 0,
    duration_s: float = 120.0,
    tilt_max_deg: float = 20.0,
    drag_per_s: tuple[float, float] | None = None,
    lever_arm_m: tuple[float, float, float] | None = None,
    rotor_rotvec_rad: tuple[float, float, float] | None = None,
) -> Quadrotor:
    """A 120 s smooth flight with rotor drag, an IMU lever arm and a tilted rotor frame, all drawn.

    mu_x, mu_y in 0.1-0.3 /s; lever arm components in +-0.1 m; rotor frame rotated by up to 2 deg
    per axis. The truth's ``meta["motion"]`` holds them, so a fitting test can recover them.
    """
    rng = _rng(seed)
    mu = rng.uniform(0.1, 0.3, 2)
    arm = rng.uniform(-0.1, 0.1, 3)
    rotvec = np.radians(rng.uniform(-2.0, 2.0, 3))
    path = SinesPath.random(rng, duration_s=duration_s, tilt_max_deg=tilt_max_deg)
    params = {"duration_s": float(duration_s), "tilt_max_deg": float(tilt_max_deg)}
    drag = {
        "drag_per_s": tuple(mu) if drag_per_s is None else drag_per_s,
        "lever_arm_m": tuple(arm) if lever_arm_m is None else lever_arm_m,
        "rotor_rotvec_rad": tuple(rotvec) if rotor_rotvec_rad is None else rotor_rotvec_rad,
    }
    return _quad(path, "quad-drag-flight", params, drag)
