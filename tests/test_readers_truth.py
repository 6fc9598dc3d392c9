"""Ground-truth readers: TUM round trip, EuRoC state csv, ANSFL NED -> ENU, imunav csv, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from imunav.errors import ReaderError
from imunav.readers import read_truth
from imunav.readers.truth import ned_attitude_to_quat_wxyz
from imunav.records import GroundTruth, Trajectory
from imunav.writers import write_csv, write_tum_truth

SHARED = Path(__file__).parents[1].parent / "shared" / "data"


def shared(rel: str) -> Path:
    path = SHARED / rel
    if not path.exists():
        pytest.skip(f"real data not available: {path} (see ../shared/data/SOURCES.md)")
    return path


def _truth(n: int = 50, t0: float = 1403715273.26214) -> GroundTruth:
    rng = np.random.default_rng(3)
    q = Rotation.random(n, random_state=4).as_quat()  # x y z w
    return GroundTruth(t0 + np.arange(n) * 0.05, rng.normal(0, 3, (n, 3)), np.roll(q, 1, axis=1))


def _rot(quat_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(quat_wxyz, -1, axis=-1))


def test_tum_roundtrip_and_quaternion_order(tmp_path: Path) -> None:
    truth = _truth()
    path = write_tum_truth(truth, tmp_path / "gt.tum")
    first = path.read_text().splitlines()[0].split()
    assert float(first[7]) == truth.quat_wxyz[0, 0]  # TUM has qw last
    back = read_truth(path)
    np.testing.assert_array_equal(back.t_s, truth.t_s)  # repr round-trips exactly
    np.testing.assert_array_equal(back.pos_w_m, truth.pos_w_m)
    np.testing.assert_allclose(back.quat_wxyz, truth.quat_wxyz, rtol=0, atol=1e-15)  # renormalised on read


def test_tum_with_comment_header(tmp_path: Path) -> None:
    path = tmp_path / "gt.txt"
    path.write_text(
        "# timestamp(s) tx ty tz qx qy qz qw\n1.0 1 2 3 0 0 0 1\n"
        "2.0 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n"
    )
    gt = read_truth(path)
    np.testing.assert_allclose(gt.quat_wxyz[1], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    np.testing.assert_allclose(gt.euler_rad[1], [0, 0, np.pi / 2])


def test_euroc_state_csv(tmp_path: Path) -> None:
    header = (
        "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
        "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], "
        "b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], "
        "b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]"
    )
    rows = [
        "1403715524907143168,0.5,2.0,0.97,1,0,0,0,0.1,0.2,0.3,-0.002,0.02,0.07,-0.01,0.1,0.09",
        "1403715524912143104,0.6,2.1,0.98,0,1,0,0,0.1,0.2,0.3,-0.002,0.02,0.07,-0.01,0.1,0.09",
    ]
    path = tmp_path / "data.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    gt = read_truth(path)
    np.testing.assert_allclose(gt.t_s, [1403715524.907143168, 1403715524.912143104], rtol=0, atol=2.5e-7)
    np.testing.assert_array_equal(gt.quat_wxyz, [[1, 0, 0, 0], [0, 1, 0, 0]])  # already scalar first
    np.testing.assert_array_equal(gt.vel_w_mps[0], [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(gt.gyro_bias_b_radps[0], [-0.002, 0.02, 0.07])
    np.testing.assert_array_equal(gt.accel_bias_b_mps2[0], [-0.01, 0.1, 0.09])
    folder = tmp_path / "seq" / "mav0" / "state_groundtruth_estimate0"
    folder.mkdir(parents=True)
    (folder / "data.csv").write_text(path.read_text())
    assert len(read_truth(tmp_path / "seq")) == 2


@pytest.mark.parametrize(
    ("heading", "pitch", "roll", "x_b_in_w", "z_b_in_w"),
    [
        (0.0, 0.0, 0.0, [0, 1, 0], [0, 0, 1]),  # nose north, level: body x = world y (North), z up
        (90.0, 0.0, 0.0, [1, 0, 0], [0, 0, 1]),  # nose east
        (0.0, 30.0, 0.0, [0, np.cos(np.radians(30)), 0.5], None),  # nose up 30 deg
        (0.0, 0.0, 30.0, None, [0.5, 0, np.cos(np.radians(30))]),  # right wing down: the roof tilts east
    ],
)
def test_ned_attitude_conversion(
    heading: float, pitch: float, roll: float, x_b_in_w: list[float] | None, z_b_in_w: list[float] | None
) -> None:
    rot = _rot(ned_attitude_to_quat_wxyz(np.array([heading]), np.array([pitch]), np.array([roll]))[0])
    if x_b_in_w is not None:
        np.testing.assert_allclose(rot.apply([1, 0, 0]), x_b_in_w, atol=1e-12)
    if z_b_in_w is not None:
        np.testing.assert_allclose(rot.apply([0, 0, 1]), z_b_in_w, atol=1e-12)


def test_ansfl_gt_csv(tmp_path: Path) -> None:
    header = (
        "time,distance(meters),speed(m/s), compass_heading(degrees), pitch(degrees), roll(degrees),"
        "height_above_takeoff(meters),North,East,Down"
    )
    rows = ["0.0,0.4,0.15,90.0,0.0,0.0,4.7,0.0,0.0,0.0", "0.1,0.5,0.2,90.0,0.0,0.0,4.8,1.0,2.0,-0.5"]
    path = tmp_path / "GT.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    gt = read_truth(path)
    np.testing.assert_array_equal(gt.pos_w_m[1], [2.0, 1.0, 0.5])  # ENU = (East, North, -Down)
    np.testing.assert_allclose(_rot(gt.quat_wxyz[0]).apply([1, 0, 0]), [1, 0, 0], atol=1e-12)  # heading east
    assert "ENU" in gt.meta["frame"]


def test_imunav_csv_truth(tmp_path: Path) -> None:
    n = 20
    rng = np.random.default_rng(0)
    traj = Trajectory(
        np.arange(n) * 0.01,
        rng.normal(size=(n, 3)),
        rng.normal(size=(n, 3)),
        rng.uniform(-1, 1, (n, 3)),
        np.zeros(n, bool),
    )
    gt = read_truth(write_csv(traj, tmp_path / "truth.csv"))
    np.testing.assert_array_equal(gt.pos_w_m, traj.pos_w_m)
    np.testing.assert_array_equal(gt.vel_w_mps, traj.vel_w_mps)
    np.testing.assert_allclose(gt.euler_rad, traj.euler_rad, atol=1e-12)


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", r"file is empty"),
        ("1 2 3\n", r"not a known ground-truth layout"),
        ("1 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n", r"line 2 goes back in time"),
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 2\n", r"quat_wxyz must be unit quaternions"),
        ("1 0 0 0 0 0 0 1\n2 0 0 nan 0 0 0 1\n", r"line 2 has a non-finite value"),
        ("1 0 0 0 0 0 0 1\n2 0 0 x 0 0 0 1\n", r"line 2, column 'z': 'x' is not a number"),
    ],
)
def test_bad_truth(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "gt.tum"
    path.write_text(text)
    with pytest.raises(ReaderError, match=pattern) as info:
        read_truth(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_missing_truth(tmp_path: Path) -> None:
    with pytest.raises(ReaderError, match=r"no such file"):
        read_truth(tmp_path / "nope.tum")
    with pytest.raises(ReaderError, match=r"a folder without a EuRoC ground truth csv"):
        read_truth(tmp_path)


@pytest.mark.realdata
def test_real_truth_files() -> None:
    tum = read_truth(shared("euroc_V1_01_easy/groundtruth_20hz_tum.txt"))
    assert len(tum) == 2895
    # SOURCES.md: end point 0.4 m from the start
    assert np.linalg.norm(tum.pos_w_m[-1] - tum.pos_w_m[0]) == pytest.approx(0.4, abs=0.1)
    state = read_truth(shared("euroc_V1_02_medium/state_groundtruth_estimate0_data.csv"))
    assert state.gyro_bias_b_radps is not None
    assert state.accel_bias_b_mps2 is not None
    assert state.t_s[-1] - state.t_s[0] == pytest.approx(83.5, abs=0.5)
    ansfl = read_truth(shared("ansfl_quadrotor_dji_phantom4_xsens_dot/StraightLine/path_1/GT.csv"))
    np.testing.assert_array_equal(ansfl.pos_w_m[0], [0, 0, 0])  # relative to the segment start
    # the speed column should match the horizontal speed from differentiated positions (10 Hz, RTK)
    speed = np.linalg.norm(np.diff(ansfl.pos_w_m[:, :2], axis=0), axis=1) / np.diff(ansfl.t_s)
    assert np.median(speed) > 2.0  # SOURCES.md: every segment in flight at 3-8 m/s
