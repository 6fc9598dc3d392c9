"""Rotations and kinematics (paper eq. 1-3) against hand-written matrices and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from imunav.frames import (
    body_rates_to_euler_rates,
    cumulative_rotation,
    euler_to_matrix,
    euler_to_quat_wxyz,
    euler_to_rotation,
    level_from_specific_force,
    quat_wxyz_to_euler,
    specific_force_to_world_accel,
)

angles = st.floats(-3.0, 3.0)
pitches = st.floats(-1.4, 1.4)


def eq3_corrected(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Paper eq. (3) with element (1,2) corrected from c(theta)s(psi) to c(phi)s(psi).

    The paper names roll theta and pitch phi in the text but uses phi for roll in the matrix;
    we write the matrix in (roll=phi, pitch=theta, yaw=psi) as its structure implies.
    """
    cf, sf = np.cos(roll), np.sin(roll)
    ct, st_ = np.cos(pitch), np.sin(pitch)
    cp, sp = np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [ct * cp, sf * st_ * cp - cf * sp, cf * st_ * cp + sf * sp],
            [ct * sp, sf * st_ * sp + cf * cp, cf * st_ * sp - sf * cp],
            [-st_, sf * ct, cf * ct],
        ]
    )


def eq3_as_printed(roll: float, pitch: float, yaw: float) -> np.ndarray:
    m = eq3_corrected(roll, pitch, yaw)
    m[0, 1] = np.sin(roll) * np.sin(pitch) * np.cos(yaw) - np.cos(pitch) * np.sin(yaw)
    return m


@settings(max_examples=200, deadline=None)
@given(angles, pitches, angles)
def test_rotation_matches_corrected_eq3_and_is_orthonormal(roll: float, pitch: float, yaw: float) -> None:
    rot = euler_to_matrix([roll, pitch, yaw])
    np.testing.assert_allclose(rot, eq3_corrected(roll, pitch, yaw), atol=1e-12)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-12)


def test_printed_eq3_is_not_a_rotation() -> None:
    """The typo is real: the printed matrix is not orthonormal once roll != pitch."""
    m = eq3_as_printed(0.3, 0.1, 0.7)
    assert np.max(np.abs(m @ m.T - np.eye(3))) > 1e-3


def test_quaternion_roundtrip_and_order() -> None:
    e = np.array([[0.1, -0.2, 0.3], [0.0, 0.0, np.pi / 2]])
    q = euler_to_quat_wxyz(e)
    np.testing.assert_allclose(q[1], [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)  # w first
    np.testing.assert_allclose(quat_wxyz_to_euler(q), e, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(angles, st.floats(-1.2, 1.2), angles, st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_euler_rates_match_finite_difference(roll: float, pitch: float, yaw: float, w: list[float]) -> None:
    """Rotating by body rates w for a tiny dt changes the Euler angles at the predicted rates."""
    dt = 1e-6
    rot = euler_to_rotation([roll, pitch, yaw])
    from scipy.spatial.transform import Rotation

    rot2 = rot * Rotation.from_rotvec(np.asarray(w) * dt)
    e1 = rot.as_euler("ZYX")[::-1]
    e2 = rot2.as_euler("ZYX")[::-1]
    diff = (e2 - e1 + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(diff / dt, body_rates_to_euler_rates([e1[0], e1[1], e1[2]], w), atol=2e-4)


def test_levelling_recovers_roll_pitch_and_world_accel_is_zero_at_rest() -> None:
    e = np.array([0.2, -0.15, 0.0])
    f_b = euler_to_matrix(e).T @ np.array([0, 0, 9.81])
    np.testing.assert_allclose(level_from_specific_force(f_b), e, atol=1e-12)
    acc_w = specific_force_to_world_accel(e[None, :], f_b[None, :], 9.81)
    np.testing.assert_allclose(acc_w, 0.0, atol=1e-12)


def test_cumulative_rotation_equals_sequential_product() -> None:
    rng = np.random.default_rng(1)
    v = 0.05 * rng.standard_normal((37, 3))
    from scipy.spatial.transform import Rotation

    rot0 = Rotation.from_euler("ZYX", [0.3, 0.1, -0.2])
    got = cumulative_rotation(rot0, v)
    r = rot0
    for k in range(1, 37):
        r = r * Rotation.from_rotvec(v[k])
        np.testing.assert_allclose(got[k].as_matrix(), r.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(got[0].as_matrix(), rot0.as_matrix(), atol=1e-15)


def test_scalar_rotation_kernels_match_scipy() -> None:
    """The numba steps the pipeline inlines (rotate_euler, rotate_rotvec, quat_*) against scipy (1e-12)."""
    from scipy.spatial.transform import Rotation

    from imunav.frames import (
        euler_to_quat,
        euler_to_rotation,
        level_from_specific_force,
        level_roll_pitch,
        quat_mul_rotvec,
        quat_rotate,
        quat_to_euler,
        rotate_euler,
        rotate_rotvec,
    )

    rng = np.random.default_rng(11)
    for _ in range(200):
        e = rng.uniform(-np.pi, np.pi, 3) * np.array([1.0, 0.45, 1.0])
        x = rng.normal(0.0, 5.0, 3)
        v = rng.normal(0.0, rng.choice([1e-4, 1e-2, 1.0]), 3)  # both branches of the series
        rot = euler_to_rotation(e)
        s, c = np.sin(e), np.cos(e)
        got = rotate_euler(s[0], c[0], s[1], c[1], s[2], c[2], *x)
        np.testing.assert_allclose(got, rot.apply(x), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            rotate_rotvec(*v, *x), Rotation.from_rotvec(v).apply(x), rtol=0, atol=1e-12
        )
        q = euler_to_quat(*e)
        np.testing.assert_allclose(quat_rotate(*q, *x), rot.apply(x), rtol=0, atol=1e-12)
        np.testing.assert_allclose(quat_to_euler(*q), e, rtol=0, atol=1e-12)
        q2 = quat_mul_rotvec(*q, *v)
        want = (rot * Rotation.from_rotvec(v)).apply(x)
        np.testing.assert_allclose(quat_rotate(*q2, *x), want, rtol=0, atol=1e-12)
        np.testing.assert_allclose(level_roll_pitch(*x), level_from_specific_force(x)[:2], rtol=0, atol=1e-15)
