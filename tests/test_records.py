"""Records validate what they get and say what they got."""

from __future__ import annotations

import numpy as np
import pytest

from imunav import GroundTruth, ImuLog, RecordError, Trajectory


def test_imulog_rejects_bad_shapes_and_values() -> None:
    t = np.arange(5) * 0.01
    with pytest.raises(RecordError, match=r"gyro_b_radps of shape \(n, 3\), got \(5, 2\)"):
        ImuLog(t, np.zeros((5, 2)), np.zeros((5, 3)))
    with pytest.raises(RecordError, match=r"accel_b_mps2 of shape \(5, 3\).*got \(4, 3\)"):
        ImuLog(t, np.zeros((5, 3)), np.zeros((4, 3)))
    bad = np.zeros((5, 3))
    bad[2, 1] = np.nan
    with pytest.raises(RecordError, match=r"non-finite value \(nan\) at index \(2, 1\)"):
        ImuLog(t, bad, np.zeros((5, 3)))
    with pytest.raises(RecordError, match="strictly increasing: sample 3"):
        ImuLog(np.array([0, 1, 2, 1.5, 3.0]), np.zeros((5, 3)), np.zeros((5, 3)))
    with pytest.raises(RecordError, match="at least 2 samples"):
        ImuLog(np.array([0.0]), np.zeros((1, 3)), np.zeros((1, 3)))


def test_records_are_read_only_and_do_not_touch_inputs() -> None:
    t = np.arange(4) * 0.01
    gyro = np.ones((4, 3))
    log = ImuLog(t, gyro, np.zeros((4, 3)))
    with pytest.raises(ValueError, match="read-only"):
        log.gyro_b_radps[0, 0] = 5.0
    gyro[0, 0] = 2.0  # the caller's array stays theirs and writeable
    assert gyro.flags.writeable


def test_trajectory_and_truth_validation() -> None:
    t = np.arange(3) * 0.1
    z = np.zeros((3, 3))
    with pytest.raises(RecordError, match="stationary of dtype bool"):
        Trajectory(t, z, z, z, np.zeros(3))
    tr = Trajectory(t, z, z, z, np.zeros(3, bool))
    np.testing.assert_allclose(tr.quat_wxyz, [[1, 0, 0, 0]] * 3)
    with pytest.raises(RecordError, match="unit quaternions: row 1"):
        GroundTruth(t, z, quat_wxyz=np.array([[1, 0, 0, 0], [2, 0, 0, 0], [1, 0, 0, 0]], float))


def test_records_own_their_arrays() -> None:
    """Changing the caller's arrays after construction changes nothing in the record (failed before:
    the records held read-only views of the caller's writeable arrays)."""
    from imunav.records import Trajectory

    t = np.arange(5.0)
    g = np.zeros((5, 3))
    a = np.zeros((5, 3))
    log = ImuLog(t, g, a)
    g[0, 0] = 7.0
    t[1] = 0.5
    a[:] = 1.0
    assert log.gyro_b_radps[0, 0] == 0.0
    assert log.t_s[1] == 1.0
    assert not log.accel_b_mps2.any()
    pos = np.zeros((5, 3))
    mask = np.zeros(5, dtype=bool)
    traj = Trajectory(log.t_s, pos, pos, pos, mask)
    pos[2] = 3.0
    mask[0] = True
    assert not traj.pos_w_m.any()
    assert not traj.stationary.any()
    # arrays nothing can write to are shared, not copied (a record built from another record's)
    again = ImuLog(log.t_s, log.gyro_b_radps, log.accel_b_mps2)
    assert again.t_s is log.t_s
    assert np.shares_memory(log.slice(1).t_s, log.t_s)
