"""Motions: ramp calculus, kinematic consistency, thrust alignment, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, euler_to_rotation
from imunav.sim import Motion, MotionLike, Ramp
from imunav.sim.motion import septic_ramp, thrust_roll_pitch

G = STANDARD_GRAVITY_MPS2


def test_septic_ramp_derivatives_match_finite_differences() -> None:
    tau = np.linspace(0.01, 0.99, 99)
    h = 1e-6
    s_plus, ds_plus, _ = septic_ramp(tau + h)
    s_minus, ds_minus, _ = septic_ramp(tau - h)
    _s, ds, dds = septic_ramp(tau)
    np.testing.assert_allclose((s_plus - s_minus) / (2 * h), ds, atol=1e-7)
    np.testing.assert_allclose((ds_plus - ds_minus) / (2 * h), dds, atol=1e-6)
    assert np.all(np.diff(septic_ramp(tau)[0]) > 0)  # monotonic: no overshoot
    np.testing.assert_array_equal(septic_ramp(np.array([-1.0, 2.0]))[0], [0.0, 1.0])


def test_velocity_and_acceleration_are_derivatives_of_position() -> None:
    motion = Motion(
        8.0,
        position_ramps=(Ramp(1.0, 3.0, (2.0, -1.0, 0.5)), Ramp(2.5, 4.0, (0.0, 1.0, 0.0))),
        thrust_aligned=True,
    )
    t = np.linspace(0.0, 8.0, 801)
    h = 1e-5
    np.testing.assert_allclose(
        (motion.position(t + h) - motion.position(t - h)) / (2 * h), motion.velocity(t), atol=1e-8
    )
    np.testing.assert_allclose(
        (motion.velocity(t + h) - motion.velocity(t - h)) / (2 * h), motion.acceleration(t), atol=1e-7
    )
    assert motion.moving_intervals() == ((1.0, 6.5),)  # overlapping ramps merge
    assert isinstance(motion, MotionLike)


@settings(max_examples=30, deadline=None)
@given(
    ax=st.floats(-5.0, 5.0),
    ay=st.floats(-5.0, 5.0),
    az=st.floats(-5.0, 5.0),
    yaw=st.floats(-math.pi, math.pi),
)
def test_thrust_attitude_puts_body_z_along_thrust(ax: float, ay: float, az: float, yaw: float) -> None:
    roll, pitch = thrust_roll_pitch(np.array([[ax, ay, az]]), np.array([yaw]), G)[0]
    rot = euler_to_rotation(np.array([roll, pitch, yaw]))
    f_b = rot.inv().apply(np.array([ax, ay, az + G]))
    np.testing.assert_allclose(f_b[:2], 0.0, atol=1e-12)
    assert f_b[2] > 0.0
    assert f_b[2] == pytest.approx(math.hypot(ax, ay, az + G), rel=1e-12)


def test_stationary_is_outside_the_open_moving_intervals() -> None:
    motion = Motion(6.0, attitude_ramps=(Ramp(2.0, 1.0, (0.5, 0.0, 0.0)),))
    np.testing.assert_array_equal(
        motion.stationary(np.array([0.0, 2.0, 2.5, 3.0, 5.0])), [True, True, False, True, True]
    )


@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda: Motion(0.0), "duration_s"),
        (lambda: Motion(2.0, position_ramps=(Ramp(1.5, 1.0, (1.0, 0.0, 0.0)),)), "after the motion"),
        (lambda: Ramp(-1.0, 1.0, (1.0, 0.0, 0.0)), "start_s"),
        (lambda: Ramp(0.0, 0.0, (1.0, 0.0, 0.0)), "duration_s"),
        (lambda: Ramp(0.0, 1.0, (1.0, 0.0)), "delta"),  # type: ignore[arg-type]
        (lambda: Motion(3.0, euler0_rad=(0.1, 0.0, 0.0), thrust_aligned=True), "level"),
        (
            lambda: Motion(3.0, attitude_ramps=(Ramp(0.0, 1.0, (0.1, 0.0, 0.0)),), thrust_aligned=True),
            "yaw only",
        ),
    ],
)
def test_bad_motions_raise(build: object, match: str) -> None:
    with pytest.raises(SettingsError, match=match):
        build()  # type: ignore[operator]


def test_thrust_cannot_point_down() -> None:
    motion = Motion(2.0, position_ramps=(Ramp(0.0, 0.4, (0.0, 0.0, -2.0)),), thrust_aligned=True)
    with pytest.raises(SettingsError, match="thrust"):
        motion.rotation(np.linspace(0.0, 2.0, 101))
