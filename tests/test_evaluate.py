"""Known-answer tests of imunav.evaluate (association, alignment, metrics).

Tolerances: the trajectories here are built so that the answer is exact in real arithmetic; what
remains is float64 round-off through scipy rotations and interpolation, ~1e-12 relative, so 1e-9 m
and 1e-7 deg are tight enough to catch any real mistake (the smallest deliberate error is 1e-3).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imunav.errors import EvaluationError
from imunav.evaluate import (
    associate,
    evaluate,
    paper_accuracy_pct,
    umeyama,
    yaw_offset,
)
from imunav.frames import euler_to_quat_wxyz, quat_wxyz_to_euler
from imunav.records import GroundTruth, Trajectory
from imunav.report.evaluation import evaluation_markdown, plot_errors

Base = tuple[np.ndarray, np.ndarray, np.ndarray]

TOL_M = 1e-9
TOL_DEG = 1e-7


def _motion(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A 3-D figure-of-eight-ish path (m) and a smoothly varying attitude (rad)."""
    pos = np.stack([3.0 * np.sin(0.2 * t), 2.0 * np.sin(0.4 * t), 0.5 * t / t[-1] + 0.1 * np.sin(t)], axis=1)
    euler = np.stack([0.1 * np.sin(0.7 * t), 0.08 * np.cos(0.5 * t), 1.5 * np.sin(0.1 * t) + 0.3], axis=1)
    return pos, euler


def _traj(t: np.ndarray, pos: np.ndarray, euler: np.ndarray, **kw: object) -> Trajectory:
    n = t.size
    return Trajectory(
        t_s=t,
        pos_w_m=pos,
        vel_w_mps=np.gradient(pos, t, axis=0),
        euler_rad=euler,
        stationary=np.zeros(n, dtype=bool),
        method="test",
        **kw,  # type: ignore[arg-type]
    )


@pytest.fixture
def base() -> Base:
    t = 100.0 + np.arange(0.0, 60.0, 0.01)
    pos, euler = _motion(t)
    return t, pos, euler


def test_identical_trajectory_has_zero_error(base: Base) -> None:
    t, pos, euler = base
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler))
    for alignment in ("origin-yaw", "se3", "none"):
        rep = evaluate(_traj(t, pos, euler), truth, alignment=alignment)  # type: ignore[arg-type]
        assert rep.alignment == alignment
        assert rep.end_point_error_m < TOL_M
        assert rep.ate_m < TOL_M
        assert max(rep.pos_rmse_m) < TOL_M
        assert rep.att_rmse_deg is not None
        assert max(rep.att_rmse_deg) < TOL_DEG
        assert all(a is not None and abs(a - 100.0) < 1e-6 for a in rep.accuracy_pct)
        assert [d.horizon_s for d in rep.drift] == [1.0, 5.0, 10.0, 30.0]
        assert all(d.p90_m < TOL_M for d in rep.drift)
        assert rep.n_samples == t.size


def test_origin_yaw_removes_a_shift_and_a_yaw_exactly(
    base: Base,
) -> None:
    t, pos, euler = base
    rz = Rotation.from_euler("z", 37.0, degrees=True)
    offset = np.array([12.0, -4.0, 1.5])
    truth_rot = rz * Rotation.from_quat(euler_to_quat_wxyz(euler), scalar_first=True)
    truth = GroundTruth(t, rz.apply(pos) + offset, truth_rot.as_quat(scalar_first=True))
    traj = _traj(t, pos, euler)

    rep = evaluate(traj, truth)
    assert rep.alignment == "origin-yaw"
    assert "-37.000 deg" in rep.alignment_note
    assert rep.ate_m < TOL_M
    assert rep.att_rmse_deg is not None
    assert max(rep.att_rmse_deg) < TOL_DEG

    # without alignment the same data is far off: the test can fail
    raw = evaluate(traj, truth, alignment="none")
    assert raw.ate_m > 5.0
    assert raw.att_rmse_deg is not None
    assert raw.att_rmse_deg[2] == pytest.approx(37.0, abs=1e-6)
    # the drift metric re-initialises heading at each window start, so a pure yaw offset is no drift
    assert all(d.p90_m < TOL_M for d in raw.drift)


def test_origin_yaw_does_not_align_tilt(base: Base) -> None:
    """A roll error is observable from gravity: it must stay in the report.

    With pitch 0 a roll offset is a rotation about a horizontal axis: pure tilt, no yaw part.
    """
    t, pos, euler = base
    euler = euler.copy()
    euler[:, 1] = 0.0
    truth_euler = euler.copy()
    truth_euler[:, 0] -= math.radians(2.0)
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(truth_euler))
    rep = evaluate(_traj(t, pos, euler), truth)
    assert rep.tilt_rmse_deg == pytest.approx(2.0, rel=1e-6)
    assert rep.att_total_rmse_deg == pytest.approx(2.0, rel=1e-6)


def test_constant_velocity_error_gives_drift_v_times_h(
    base: Base,
) -> None:
    t, pos, euler = base
    v_err = np.array([0.03, -0.04, 0.0])  # |v| = 0.05 m/s
    ours = pos + (t - t[0])[:, None] * v_err
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler))
    rep = evaluate(_traj(t, ours, euler), truth, horizons_s=(1.0, 5.0, 10.0, 30.0, 100.0))
    assert rep.skipped_horizons_s == (100.0,)
    for d in rep.drift:
        # exact: a linear error is interpolated exactly; window ends fall on the 10 ms grid
        assert d.median_m == pytest.approx(0.05 * d.horizon_s, abs=1e-9)
        assert d.p90_m == pytest.approx(0.05 * d.horizon_s, abs=1e-9)
        assert d.n_windows > 1
        # re-initialising the velocity at the window start removes a constant velocity error
        assert d.p90_vel_reinit_m is not None
        assert d.p90_vel_reinit_m < 1e-9
    assert rep.end_point_error_m == pytest.approx(0.05 * (t[-1] - t[0]), abs=1e-9)
    assert rep.end_point_error_pct == pytest.approx(100 * rep.end_point_error_m / rep.truth_path_length_m)
    # RMSE of a linear ramp a*t over [0, T] is a*T/sqrt(3)
    ramp = (t - t[0])[:, None] * v_err
    assert rep.pos_rmse_m[0] == pytest.approx(float(np.sqrt(np.mean(ramp[:, 0] ** 2))), rel=1e-12)
    assert rep.ate_m == pytest.approx(0.05 * (t[-1] - t[0]) / math.sqrt(3), rel=1e-3)
    # the error a fixed time after the start (issues 9 and 10: +10 s, +30 s): v * h; None beyond
    assert rep.error_after(10.0) == pytest.approx(0.5, abs=1e-9)
    assert rep.error_after(30.0) == pytest.approx(1.5, abs=1e-9)
    assert rep.error_after(61.0) is None
    assert rep.as_dict()["error_after_m"] == {"10": rep.error_after(10.0), "30": rep.error_after(30.0)}


def test_constant_acceleration_error_gives_half_a_h_squared_with_velocity_reinit(base: Base) -> None:
    """An accelerometer bias b (m/s^2) in the world frame: drift over h from a re-initialised
    velocity is b h^2 / 2; without velocity re-initialisation the window-start velocity error
    b (t_i - t0) adds b (t_i - t0) h, so its median is larger."""
    t, pos, euler = base
    b = np.array([0.0, 0.02, 0.0])
    tau = (t - t[0])[:, None]
    ours = pos + 0.5 * b * tau**2
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler), vel_w_mps=np.gradient(pos, t, axis=0))
    traj = Trajectory(
        t_s=t,
        pos_w_m=ours,
        vel_w_mps=np.gradient(pos, t, axis=0) + b * tau,
        euler_rad=euler,
        stationary=np.zeros(t.size, dtype=bool),
    )
    rep = evaluate(traj, truth, horizons_s=(5.0, 10.0))
    for d in rep.drift:
        expected = 0.5 * 0.02 * d.horizon_s**2
        # 1e-6 m: np.gradient of the smooth truth path is second-order accurate (10 ms grid)
        assert d.median_vel_reinit_m == pytest.approx(expected, abs=1e-6)
        assert d.p90_vel_reinit_m == pytest.approx(expected, abs=1e-6)
        assert d.median_m > 2 * expected


@pytest.mark.parametrize(
    ("estimated", "true", "printed"),
    [(1.9625, 2.0, 98.12), (0.9624, 1.0, 96.24)],  # paper Table 1, KF-X and KF-Y
)
def test_paper_accuracy_formula(estimated: float, true: float, printed: float) -> None:
    acc = paper_accuracy_pct(estimated, true)
    assert acc is not None
    # the paper prints two decimals (truncated: 98.125 -> 98.12)
    assert math.floor(acc * 100 + 1e-9) / 100 == pytest.approx(printed, abs=1e-12)
    assert abs(acc - printed) < 0.01


def test_paper_accuracy_undefined_for_zero_displacement() -> None:
    assert paper_accuracy_pct(0.3, 0.0) is None
    assert paper_accuracy_pct(0.3, 0.05) is None
    assert paper_accuracy_pct(-1.0, 1.0) == pytest.approx(-100.0)  # not clipped


def test_accuracy_per_axis_in_report() -> None:
    t = np.linspace(0.0, 7.13, 714)
    s = t / t[-1]
    true = np.stack([2.0 * s, 1.0 * s, 0.0 * s], axis=1)
    ours = np.stack([1.9625 * s, 0.9624 * s, 0.01 * s], axis=1)
    euler = np.zeros_like(true)
    rep = evaluate(_traj(t, ours, euler), GroundTruth(t, true, euler_to_quat_wxyz(euler)))
    acc_x, acc_y, acc_z = rep.accuracy_pct
    assert acc_x == pytest.approx(98.125, abs=1e-9)
    assert acc_y == pytest.approx(96.24, abs=1e-9)
    assert acc_z is None


def test_no_overlap_names_both_ranges(base: Base) -> None:
    t, pos, euler = base
    truth = GroundTruth(t + 1000.0, pos)
    with pytest.raises(
        EvaluationError, match=r"100\.000000\.\.159\.990000 s.*1100\.000000\.\.1159\.990000 s"
    ):
        evaluate(_traj(t, pos, euler), truth)


def test_only_the_overlap_is_used_and_truth_is_interpolated(
    base: Base,
) -> None:
    """Truth at 20 Hz over part of the run; constant-rate yaw so Slerp is exact between samples."""
    t = 100.0 + np.arange(0.0, 60.0, 0.005)
    yaw_rate = 0.3
    euler = np.stack([np.full_like(t, 0.05), np.full_like(t, -0.02), yaw_rate * (t - t[0])], axis=1)
    pos = np.stack([0.5 * (t - t[0]), np.zeros_like(t), np.zeros_like(t)], axis=1)  # linear: exact interp
    tt = 110.0 + np.arange(0.0, 30.0, 0.05)
    e_tt = np.stack([np.full_like(tt, 0.05), np.full_like(tt, -0.02), yaw_rate * (tt - t[0])], axis=1)
    p_tt = np.stack([0.5 * (tt - t[0]), np.zeros_like(tt), np.zeros_like(tt)], axis=1)
    # the attitude is a rotation about a fixed axis only when roll = pitch = 0; use a yaw-only truth
    e_tt[:, :2] = 0.0
    euler[:, :2] = 0.0
    truth = GroundTruth(tt, p_tt, euler_to_quat_wxyz(e_tt))
    rep = evaluate(_traj(t, pos, euler), truth)
    assert rep.t_start_s == pytest.approx(110.0)
    assert rep.t_end_s == pytest.approx(tt[-1])
    assert rep.n_samples == int(np.sum((t >= tt[0]) & (t <= tt[-1])))
    assert rep.ate_m < TOL_M
    assert rep.att_rmse_deg is not None
    assert max(rep.att_rmse_deg) < 1e-6
    assert rep.skipped_horizons_s == (30.0,)  # span 29.95 s


def test_umeyama_recovers_a_known_rotation() -> None:
    rng = np.random.default_rng(4)
    src = rng.normal(size=(200, 3)) * [5.0, 3.0, 1.0]
    rot = Rotation.from_euler("ZYX", [70.0, -20.0, 35.0], degrees=True)
    trans = np.array([1.0, -2.0, 3.0])
    dst = rot.apply(src) + trans
    r, tr = umeyama(src, dst)
    np.testing.assert_allclose(r, rot.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(tr, trans, atol=1e-12)
    # with noise it is still a proper rotation, close to the truth
    r2, _ = umeyama(src, dst + rng.normal(scale=0.01, size=dst.shape))
    assert np.linalg.det(r2) == pytest.approx(1.0)
    angle = Rotation.from_matrix(r2 @ rot.as_matrix().T).magnitude()
    assert math.degrees(angle) < 0.05


def test_umeyama_refuses_a_line() -> None:
    src = np.outer(np.linspace(0, 1, 10), [1.0, 2.0, 3.0])
    with pytest.raises(EvaluationError, match="undetermined"):
        umeyama(src, src)


def test_se3_alignment_removes_a_rotation_about_any_axis(
    base: Base,
) -> None:
    t, pos, euler = base
    rot = Rotation.from_euler("xyz", [10.0, -5.0, 60.0], degrees=True)
    truth = GroundTruth(
        t,
        rot.apply(pos) + np.array([3.0, 2.0, 1.0]),
        (rot * Rotation.from_quat(euler_to_quat_wxyz(euler), scalar_first=True)).as_quat(scalar_first=True),
    )
    traj = _traj(t, pos, euler)
    se3 = evaluate(traj, truth, alignment="se3")
    assert se3.ate_m < 1e-8
    assert se3.att_rmse_deg is not None
    assert max(se3.att_rmse_deg) < 1e-6
    # origin-yaw only removes the yaw part: the 10/-5 deg tilt remains, as it should
    oy = evaluate(traj, truth)
    assert oy.tilt_rmse_deg is not None
    assert oy.tilt_rmse_deg > 5.0


def test_yaw_offset_matches_a_yaw_difference_and_survives_high_pitch() -> None:
    for pitch in (0.0, 0.6, 1.5):
        truth = Rotation.from_euler("ZYX", [0.4, pitch, 0.2])
        ours = Rotation.from_euler("z", 0.25) * truth
        assert float(yaw_offset(ours, truth)) == pytest.approx(0.25, abs=1e-12)


def test_gyro_bias_error(base: Base) -> None:
    t, pos, euler = base
    true_bias = np.tile([0.001, -0.002, 0.003], (t.size, 1))
    ours_bias = true_bias + np.array([0.0005, 0.0, -0.001])
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler), gyro_bias_b_radps=true_bias)
    rep = evaluate(_traj(t, pos, euler, gyro_bias_b_radps=ours_bias), truth)
    assert rep.gyro_bias_rmse_b_radps == pytest.approx((0.0005, 0.0, 0.001), abs=1e-15)
    assert rep.gyro_bias_final_err_b_radps == pytest.approx((0.0005, 0.0, -0.001), abs=1e-15)


def test_truth_without_attitude(base: Base) -> None:
    t, pos, euler = base
    rep = evaluate(_traj(t, pos, euler), GroundTruth(t, pos + 5.0))
    assert rep.att_rmse_deg is None
    assert "yaw not" in rep.alignment_note
    assert rep.ate_m < TOL_M


def test_report_serialises_and_plots(base: Base, tmp_path: Path) -> None:
    t, pos, euler = base
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler), meta={"source": "unit"})
    rep = evaluate(_traj(t, pos + 0.01 * np.sin(t)[:, None], euler), truth)
    d = json.loads(json.dumps(rep.as_dict(series=True)))
    assert d["alignment"] == "origin-yaw"
    assert len(d["t_s"]) == t.size
    assert "t_s" not in rep.as_dict()
    md = evaluation_markdown(rep)
    assert "origin-yaw" in md
    assert "unit" in md
    png = plot_errors(rep, tmp_path / "sub" / "err.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # frozen: the series cannot be modified in place
    with pytest.raises(ValueError, match="read-only"):
        rep.pos_err_w_m[0, 0] = 1.0


def test_associate_does_not_modify_inputs(base: Base) -> None:
    t, pos, euler = base
    truth = GroundTruth(t, pos, euler_to_quat_wxyz(euler))
    before = truth.pos_w_m.copy()
    assoc = associate(_traj(t, pos, euler), truth)
    np.testing.assert_array_equal(truth.pos_w_m, before)
    assert assoc.truth_rot is not None
    np.testing.assert_allclose(
        quat_wxyz_to_euler(assoc.truth_rot.as_quat(scalar_first=True)), euler, atol=1e-12
    )


def test_bad_alignment_name(base: Base) -> None:
    t, pos, euler = base
    with pytest.raises(ValueError, match="alignment must be one of"):
        evaluate(_traj(t, pos, euler), GroundTruth(t, pos), alignment="sim3")  # type: ignore[arg-type]
