"""Named scenarios: the paper's three tests (§3.1-3.3) and quadrotor-like manoeuvres.

Every scenario is a function with keyword parameters only (good defaults) that returns a
:class:`~imunav.sim.motion.Motion` (or, for the quadrotor flights of :mod:`imunav.sim.flights`,
whose parameters are drawn per ``seed``, a :class:`~imunav.sim.quad.Quadrotor`) starting at rest at
the origin with yaw 0, with at least 2 s at rest first (so calibration has a static window; paper
§3.3 uses 200 samples) and, for most, a rest at the end. :data:`SCENARIOS` maps each name to
``(function, one-line description)``.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any, NamedTuple

from imunav.errors import SettingsError
from imunav.sim.flights import (
    quad_drag_flight,
    quad_legs_minjerk,
    quad_long_flight,
    quad_minjerk,
    quad_yaw_translate,
)
from imunav.sim.motion import Motion, MotionLike, Ramp, Vec3

_MIN_REST_S = 2.0


def _check_rest(name: str, value: float, minimum: float = _MIN_REST_S) -> None:
    if not (math.isfinite(value) and value >= minimum):
        raise SettingsError(f"{name} must be >= {minimum:g} s, got {value!r}")


def _check_positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise SettingsError(f"{name} must be > 0, got {value!r}")


def paper_static(*, duration_s: float = 10.0) -> Motion:
    """Paper §3.1: at rest, level, at (0, 0, 0) with (roll, pitch, yaw) = (0, 0, 0).

    Parameters
    ----------
    duration_s : float
        Length, s (10 s: 1001 samples at 100 Hz).
    """
    _check_positive("duration_s", duration_s)
    return Motion(duration_s, name="paper-static")


def paper_roll(
    *, roll_deg: float = 46.0, rest_before_s: float = 7.0, rotate_s: float = 3.0, rest_after_s: float = 3.0
) -> Motion:
    """Paper §3.2 (Fig. 5 c, d): from rest, roll about body X by 46° and hold.

    The paper's roll estimates at iterations 160 (0.011 rad by KF) and 645 (0.0459 rad) are still
    near 0 while the final roll is about 46°, so both iterations lie in the rest *before* the
    rotation: at 100 Hz the rotation starts at 7 s (sample 700), lasts 3 s and is followed by
    3 s at rest (13 s, 1301 samples).
    """
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("rotate_s", rotate_s)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    ramp = Ramp(rest_before_s, rotate_s, (math.radians(roll_deg), 0.0, 0.0))
    return Motion(rest_before_s + rotate_s + rest_after_s, attitude_ramps=(ramp,), name="paper-roll")


def paper_translation(
    *,
    target_m: tuple[float, float] = (2.0, 1.0),
    rest_before_s: float = 2.0,
    move_s: float = 3.5,
    duration_s: float = 7.12,
) -> Motion:
    """Paper §3.3: from rest at (0, 0) to (2, 1) m, level, then rest; 713 samples at 100 Hz.

    The sensor is carried level (no tilt), as in the paper's hand-moved test. Default timing:
    2 s rest (200 samples, the paper's calibration window), 3.5 s move (peak 1.4 m/s), 1.62 s rest.
    """
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("move_s", move_s)
    if rest_before_s + move_s > duration_s:
        raise SettingsError(
            f"rest_before_s + move_s = {rest_before_s + move_s:g} s exceeds duration_s = {duration_s:g} s"
        )
    dx, dy = (float(v) for v in target_m)
    ramp = Ramp(rest_before_s, move_s, (dx, dy, 0.0))
    return Motion(duration_s, position_ramps=(ramp,), name="paper-translation")


def quad_translation(
    *,
    distance_m: float = 2.0,
    heading_deg: float = 0.0,
    climb_m: float = 0.0,
    rest_before_s: float = 2.0,
    move_s: float = 4.0,
    rest_after_s: float = 2.0,
) -> Motion:
    """A quadrotor flies ``distance_m`` horizontally towards ``heading_deg`` (from the x axis), yaw held.

    Thrust stays along body z, so the body tilts by about atan(a_horizontal / g) to accelerate and
    back to decelerate (about 5.5° peak for 2 m in 4 s). ``climb_m`` adds a height change.
    """
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("move_s", move_s)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    h = math.radians(heading_deg)
    ramp = Ramp(rest_before_s, move_s, (distance_m * math.cos(h), distance_m * math.sin(h), climb_m))
    return Motion(
        rest_before_s + move_s + rest_after_s,
        position_ramps=(ramp,),
        thrust_aligned=True,
        name="quad-translation",
    )


_DEFAULT_LEGS: tuple[Vec3, ...] = ((2.0, 0.0, 0.0), (0.0, 1.5, 0.3), (-1.5, -1.0, -0.3))


def quad_legs(
    *,
    legs_m: tuple[Vec3, ...] = _DEFAULT_LEGS,
    leg_s: float = 3.5,
    stop_s: float = 2.0,
    rest_before_s: float = 2.0,
    rest_after_s: float = 2.0,
    face_heading: bool = True,
) -> Motion:
    """A quadrotor flies several legs (world displacements, m) with a full stop between them.

    With ``face_heading`` it yaws, during each leg, to face that leg's horizontal direction (turning
    the short way), so tilt and yaw rates combine. Defaults: three legs of 2, 1.5 and 1.8 m.
    """
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("leg_s", leg_s)
    _check_rest("stop_s", stop_s, 0.0)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    if not legs_m:
        raise SettingsError("legs_m must hold at least one leg")
    position: list[Ramp] = []
    attitude: list[Ramp] = []
    start, yaw = rest_before_s, 0.0
    for leg in legs_m:
        position.append(Ramp(start, leg_s, leg))
        if face_heading and math.hypot(leg[0], leg[1]) > 1e-9:
            heading = math.atan2(leg[1], leg[0])
            turn = (heading - yaw + math.pi) % (2.0 * math.pi) - math.pi
            if turn != 0.0:
                attitude.append(Ramp(start, leg_s, (0.0, 0.0, turn)))
            yaw += turn
        start += leg_s + stop_s
    duration = start - stop_s + rest_after_s
    return Motion(
        duration,
        position_ramps=tuple(position),
        attitude_ramps=tuple(attitude),
        thrust_aligned=True,
        name="quad-legs",
    )


def yaw_turn(
    *, yaw_deg: float = 90.0, rest_before_s: float = 2.0, turn_s: float = 3.0, rest_after_s: float = 2.0
) -> Motion:
    """Level turn in place about the vertical by ``yaw_deg`` (positive: counter-clockwise from above)."""
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("turn_s", turn_s)
    _check_rest("rest_after_s", rest_after_s, 0.0)
    ramp = Ramp(rest_before_s, turn_s, (0.0, 0.0, math.radians(yaw_deg)))
    return Motion(rest_before_s + turn_s + rest_after_s, attitude_ramps=(ramp,), name="yaw-turn")


def hover_still(*, duration_s: float = 60.0, roll_deg: float = 0.0, pitch_deg: float = 0.0) -> Motion:
    """A long rest (bias drift, detector false alarms), optionally with a fixed non-level tilt."""
    _check_positive("duration_s", duration_s)
    return Motion(
        duration_s, euler0_rad=(math.radians(roll_deg), math.radians(pitch_deg), 0.0), name="hover-still"
    )


def roll(
    *,
    roll_deg: float = 45.0,
    rest_before_s: float = 2.0,
    rotate_s: float = 2.0,
    hold_s: float = 3.0,
    and_back: bool = False,
) -> Motion:
    """Roll about body X by ``roll_deg`` (30-60° typical) and hold; with ``and_back`` roll back and rest."""
    _check_rest("rest_before_s", rest_before_s)
    _check_positive("rotate_s", rotate_s)
    _check_rest("hold_s", hold_s, 0.0)
    angle = math.radians(roll_deg)
    ramps = [Ramp(rest_before_s, rotate_s, (angle, 0.0, 0.0))]
    duration = rest_before_s + rotate_s + hold_s
    if and_back:
        ramps.append(Ramp(duration, rotate_s, (-angle, 0.0, 0.0)))
        duration += rotate_s + hold_s
    return Motion(duration, attitude_ramps=tuple(ramps), name="roll")


class ScenarioEntry(NamedTuple):
    """A registered scenario: the function making its motion and a one-line description."""

    function: Callable[..., MotionLike]
    description: str


#: Scenario name -> (function, one-line description), for :func:`imunav.sim.simulate` and the CLI.
SCENARIOS: Mapping[str, ScenarioEntry] = MappingProxyType(
    {
        "paper-static": ScenarioEntry(paper_static, "paper §3.1: 10 s at rest, level"),
        "paper-roll": ScenarioEntry(paper_roll, "paper §3.2: 7 s rest, roll 46° in 3 s, 3 s rest"),
        "paper-translation": ScenarioEntry(
            paper_translation, "paper §3.3: (0,0) -> (2,1) m level, 713 samples at 100 Hz"
        ),
        "quad-translation": ScenarioEntry(quad_translation, "quadrotor flies 2 m, tilting to accelerate"),
        "quad-legs": ScenarioEntry(quad_legs, "quadrotor flies 3 legs with stops, yawing to face each leg"),
        "yaw-turn": ScenarioEntry(yaw_turn, "level turn in place by 90° in 3 s"),
        "hover-still": ScenarioEntry(hover_still, "60 s at rest (bias drift, detector false alarms)"),
        "roll": ScenarioEntry(roll, "roll about X by 45° in 2 s and hold"),
        "quad-minjerk": ScenarioEntry(
            quad_minjerk, "per seed: minimum-jerk move of 1-4 m in 4-8 s, thrust tilt"
        ),
        "quad-yaw-translate": ScenarioEntry(
            quad_yaw_translate, "per seed: yaw 45-180° at hover, then a minimum-jerk move"
        ),
        "quad-legs-minjerk": ScenarioEntry(
            quad_legs_minjerk, "per seed: 3 minimum-jerk legs, stops, yaw to face each leg"
        ),
        "quad-long-flight": ScenarioEntry(
            quad_long_flight, "per seed: 1 h smooth flight, never stops, tilt up to 25°"
        ),
        "quad-drag-flight": ScenarioEntry(
            quad_drag_flight, "per seed: 120 s flight with rotor drag, lever arm, rotor tilt"
        ),
    }
)


def get_scenario(name: str, **kwargs: Any) -> MotionLike:
    """The motion of scenario ``name`` with keyword parameters ``kwargs``.

    Raises
    ------
    SettingsError
        Unknown name (the message lists the known ones) or a parameter the scenario does not take.
    """
    entry = SCENARIOS.get(name)
    if entry is None:
        raise SettingsError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}")
    try:
        inspect.signature(entry.function).bind(**kwargs)
    except TypeError as err:
        raise SettingsError(f"scenario {name!r}: {err}") from err
    return entry.function(**kwargs)
