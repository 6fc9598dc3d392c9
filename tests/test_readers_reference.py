"""The suite's reference readers on the real recordings: PX4 EKF2 attitude and wheel odometry.

Each is checked against physics, not against a copy of its own code: the EKF2 attitude must rotate
the accelerometer's specific force at rest onto world +z (a wrong NED/FRD -> NWU/FLU conversion or
quaternion order puts >= 2 m/s^2 of it horizontal), and a driving robot's odometry heading must be
its direction of travel (a scalar-last misread is off by ~100 deg). Skipped without ../shared/data.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from imunav.errors import ImuNavWarning, ReaderError
from imunav.readers import read
from imunav.readers.odometry import read_odometry_truth
from imunav.readers.px4truth import read_px4_attitude_truth

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
ULG = DATA / "px4_pyulog_samples" / "sample.ulg"
BAGS = DATA / "robot_localization_bags"
ODOM = {"test1": "/husky_velocity_controller/odom", "test2": "/jackal_velocity_controller/odom"}

pytestmark = pytest.mark.realdata


def _need(path: Path) -> None:
    if not path.exists():
        pytest.skip(f"{path} not present (see ../shared/data/SOURCES.md)")


def test_px4_attitude_levels_the_specific_force_at_rest() -> None:
    """First 2 s (on the bench): rot_wb @ accel_b averages to (0, 0, +g).

    Tolerance 0.3 m/s^2 horizontal (1.7 deg of EKF2 tilt error); observed 0.02. Unconverted
    NED/FRD gives 2.2 m/s^2 horizontal and a scalar-last misread 4.9.
    """
    _need(ULG)
    truth = read_px4_attitude_truth(ULG)
    assert np.all(np.diff(truth.t_s) > 0)
    assert truth.quat_wxyz is not None
    np.testing.assert_allclose(np.linalg.norm(truth.quat_wxyz, axis=1), 1.0, atol=1e-6)
    assert not np.any(truth.pos_w_m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImuNavWarning)  # the log's sample gaps
        log = read(ULG)
    rest = (log.t_s >= truth.t_s[0]) & (log.t_s < truth.t_s[0] + 2.0)
    rot_wb = Slerp(truth.t_s, Rotation.from_quat(truth.quat_wxyz, scalar_first=True))(log.t_s[rest])
    f_w = rot_wb.apply(log.accel_b_mps2[rest]).mean(axis=0)
    assert np.hypot(f_w[0], f_w[1]) < 0.3
    assert f_w[2] == pytest.approx(9.8, abs=0.3)


@pytest.mark.parametrize("bag", sorted(ODOM))
def test_odometry_heading_is_the_direction_of_travel(bag: str) -> None:
    """While moving (> 0.2 m/s), median |heading - atan2(vy, vx)| < 5 deg; observed <= 0.02 deg."""
    path = BAGS / f"{bag}.bag"
    _need(path)
    truth = read_odometry_truth(path, ODOM[bag])
    assert np.all(np.diff(truth.t_s) > 0)
    assert truth.quat_wxyz is not None
    vel = np.gradient(truth.pos_w_m, truth.t_s, axis=0)
    moving = np.hypot(vel[:, 0], vel[:, 1]) > 0.2
    assert moving.sum() > 100
    fwd = Rotation.from_quat(truth.quat_wxyz, scalar_first=True).apply([1.0, 0.0, 0.0])
    diff = np.arctan2(fwd[:, 1], fwd[:, 0]) - np.arctan2(vel[:, 1], vel[:, 0])
    diff_deg = np.degrees(np.angle(np.exp(1j * diff)))
    assert np.median(np.abs(diff_deg[moving])) < 5.0


def test_odometry_on_a_missing_topic_names_the_topics() -> None:
    path = BAGS / "test2.bag"
    _need(path)
    with pytest.raises(ReaderError, match=r"no message on '/odom'.*/jackal_velocity_controller/odom"):
        read_odometry_truth(path, "/odom")
