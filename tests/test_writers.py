"""Writers: TUM and csv trajectories, JSON summaries, EuRoC IMU and TUM truth, read back by the readers."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from imunav.frames import euler_to_quat_wxyz, quat_wxyz_to_euler
from imunav.readers import read, read_truth
from imunav.records import Calibration, GroundTruth, ImuLog, Trajectory
from imunav.writers import CSV_HEADER, write, write_euroc_imu, write_summary, write_tum_truth


def _traj(n: int = 100, seed: int = 2) -> Trajectory:
    rng = np.random.default_rng(seed)
    euler = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1.2, 1.2, n), rng.uniform(-3, 3, n)])
    return Trajectory(
        1000.0 + np.arange(n) / 200.0,
        rng.normal(0, 5, (n, 3)),
        rng.normal(0, 1, (n, 3)),
        euler,
        rng.random(n) < 0.3,
    )


@pytest.mark.parametrize("suffix", [".tum", ".txt"])
def test_tum_trajectory_roundtrip(tmp_path: Path, suffix: str) -> None:
    traj = _traj()
    path = write(traj, tmp_path / f"traj{suffix}")
    lines = path.read_text().splitlines()
    assert len(lines) == len(traj)
    fields = lines[0].split(" ")
    assert len(fields) == 8  # evo's TUM: t x y z qx qy qz qw, space separated, no header
    q = euler_to_quat_wxyz(traj.euler_rad[0])
    assert [float(f) for f in fields[4:]] == [q[1], q[2], q[3], q[0]]
    back = read_truth(path)
    np.testing.assert_array_equal(back.t_s, traj.t_s)
    np.testing.assert_array_equal(back.pos_w_m, traj.pos_w_m)
    # the same rotation (q and -q alike): compare Euler angles; 1e-12 rad covers the quaternion round trip
    np.testing.assert_allclose(quat_wxyz_to_euler(back.quat_wxyz), traj.euler_rad, rtol=0, atol=1e-12)


def test_csv_trajectory(tmp_path: Path) -> None:
    traj = _traj()
    path = write(traj, tmp_path / "traj.csv")
    lines = path.read_text().splitlines()
    assert lines[0] == CSV_HEADER
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 0], traj.t_s)
    np.testing.assert_array_equal(table[:, 1:4], traj.pos_w_m)
    np.testing.assert_array_equal(table[:, 4:7], traj.vel_w_mps)
    np.testing.assert_array_equal(table[:, 7:10], traj.euler_rad)
    np.testing.assert_array_equal(table[:, 10], traj.stationary.astype(float))
    assert {line.rsplit(",", 1)[1] for line in lines[1:]} == {"0", "1"}


def test_csv_validity_columns(tmp_path: Path) -> None:
    """Issue 11: per-sample unaided_s, pos_std_m (3-D) and valid in the trajectory csv."""
    from fastlogs import rest_motion_log
    from imunav.pipeline import navigate
    from imunav.settings import NavSettings
    from imunav.validity import ValiditySettings

    settings = NavSettings(validity=ValiditySettings(max_unaided_s=2.0))  # the motion phases last 4 s
    traj = navigate(rest_motion_log(20_000, seed=1), settings=settings)
    assert traj.unaided_s is not None
    assert traj.pos_std_m is not None
    assert traj.valid is not None
    path = write(traj, tmp_path / "traj.csv")
    lines = path.read_text().splitlines()
    assert traj.vel_std_mps is not None  # the default method, eskf, has a velocity covariance
    assert lines[0] == CSV_HEADER + ",unaided_s,pos_std_m,valid,vel_std_mps"
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 10], traj.stationary)
    np.testing.assert_array_equal(table[:, 11], traj.unaided_s)
    np.testing.assert_allclose(table[:, 12], np.linalg.norm(traj.pos_std_m, axis=1), rtol=1e-15)
    np.testing.assert_array_equal(table[:, 13], traj.valid)
    np.testing.assert_allclose(table[:, 14], np.linalg.norm(traj.vel_std_mps, axis=1), rtol=1e-15)
    assert {line.split(",")[13] for line in lines[1:]} == {"0", "1"}
    assert read_truth(path).pos_w_m.shape == traj.pos_w_m.shape  # still reads as a trajectory


def test_unknown_suffix(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"use a \.tum, \.txt \(TUM\) or \.csv suffix, got '\.json'"):
        write(_traj(), tmp_path / "traj.json")


def test_summary_json_converts_numpy(tmp_path: Path) -> None:
    cal = Calibration(
        0.0,
        3.0,
        600,
        np.zeros(3),
        np.ones(3) * 1e-6,
        np.array([0, 0, 9.8]),
        np.ones(3) * 1e-4,
        9.8,
        np.zeros(3),
    )
    summary = {
        "rmse_m": np.float64(0.25),
        "n": np.int64(7),
        "ok": np.bool_(True),
        "vec": np.array([1.0, 2.0]),
        "nan": float("nan"),
        "inf": np.float32(np.inf),
        "path": Path("/x/y"),
        "nested": {1: (np.float32(0.5), [np.int32(3)])},
        "calibration": cal,
    }
    path = write_summary(summary, tmp_path / "s.json")
    back = json.loads(path.read_text())  # strict JSON: NaN/inf are null
    assert back["rmse_m"] == 0.25
    assert back["n"] == 7
    assert back["ok"] is True
    assert back["vec"] == [1.0, 2.0]
    assert back["nan"] is None
    assert back["inf"] is None
    assert back["path"] == "/x/y"
    assert back["nested"] == {"1": [0.5, [3]]}
    assert back["calibration"]["gravity_mps2"] == 9.8


def test_euroc_imu_writer_reads_back(tmp_path: Path) -> None:
    rng = np.random.default_rng(9)
    n = 500
    log = ImuLog(
        np.arange(n) * 0.005, rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) + np.array([0, 0, 9.81])
    )
    path = write_euroc_imu(log, tmp_path / "data.csv")
    stamps = [int(line.split(",")[0]) for line in path.read_text().splitlines()[1:]]
    assert stamps[:3] == [0, 5_000_000, 10_000_000]  # integer ns
    back = read(path)
    np.testing.assert_array_equal(back.gyro_b_radps, log.gyro_b_radps)
    np.testing.assert_array_equal(back.accel_b_mps2, log.accel_b_mps2)
    np.testing.assert_allclose(back.t_s, log.t_s, rtol=0, atol=1e-9)


def test_tum_truth_needs_attitude(tmp_path: Path) -> None:
    truth = GroundTruth(np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"has no quat_wxyz"):
        write_tum_truth(truth, tmp_path / "gt.tum")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_round_trip(tmp_path: Path, storage: str) -> None:
    from imunav.readers import read
    from imunav.sim import simulate
    from imunav.writers import write_ros2_bag

    log, _truth = simulate("yaw-turn", seed=3)
    part = log.slice(0, 120)
    back = read(write_ros2_bag(part, tmp_path / f"bag_{storage}", storage=storage))
    np.testing.assert_allclose(back.t_s, part.t_s, atol=5e-10)  # ns stamps
    np.testing.assert_array_equal(back.gyro_b_radps, part.gyro_b_radps)
    np.testing.assert_array_equal(back.accel_b_mps2, part.accel_b_mps2)
    assert back.meta["topic"] == "/imu"
    assert back.meta["frame_id"] == "imu_link"


# --- the numba float formatter behind the trajectory writers (issue 11: 10^7 poses took 95 s) ----------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from imunav._floattext import format_rows  # noqa: E402


def _text(
    table: np.ndarray, sep: str = " ", int_cols: tuple[int, ...] = (), chunk_rows: int = 1 << 16
) -> str:
    return b"".join(format_rows(table, sep, int_cols, chunk_rows=chunk_rows)).decode()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=40))
def test_formatter_reads_back_bit_for_bit(values: list[float]) -> None:
    """Every finite double (subnormals, huge, -0.0 included) reads back to itself via Python's float()."""
    table = np.array(values, dtype=np.float64).reshape(-1, 1)
    back = [float(x) for x in _text(table).splitlines()]
    assert np.array_equal(np.array(back), table[:, 0])
    assert [np.signbit(b) for b in back] == np.signbit(table[:, 0]).tolist()


def test_formatter_as_short_as_repr_on_typical_values() -> None:
    rng = np.random.default_rng(4)
    table = np.column_stack(
        [
            1.4e9 + np.arange(5000) / 200.0,
            rng.normal(0, 5, (5000, 3)),
            np.round(rng.normal(0, 1, (5000, 2)), 3),
        ]
    )
    text = _text(table)
    assert text.splitlines()[0].split(" ")[0] == repr(float(table[0, 0]))
    ours = len(text)
    python = sum(len(" ".join(map(repr, row))) + 1 for row in table.tolist())
    assert ours <= 1.01 * python  # within 1 % of the shortest representation (0.0001 % measured)


def test_formatter_chunks_and_integer_columns() -> None:
    rng = np.random.default_rng(5)
    table = rng.normal(size=(1000, 5))
    table[:, 1] = rng.random(1000) < 0.5  # a flag column between float columns
    table[:, 4] = rng.integers(0, 10**12, 1000)  # a count, last
    table[500, 2] = 1e300  # a value left to repr: the row is written by Python, the rest continues
    text = _text(table, ",", (1, 4), chunk_rows=7)
    lines = text.splitlines()
    assert len(lines) == 1000
    assert lines[500].split(",")[2] == "1e+300"
    words = [line.split(",") for line in lines]
    assert all(w[1] in ("0", "1") and "." not in w[4] for w in words)  # integers, no ".0"
    back = np.array([[float(x) for x in w] for w in words])
    np.testing.assert_array_equal(back, table)


def test_closed_form_quaternion_matches_frames() -> None:
    from imunav.writers import euler_zyx_to_quat_wxyz

    rng = np.random.default_rng(7)
    euler = np.column_stack(
        [rng.uniform(-np.pi, np.pi, 5000), rng.uniform(-1.5, 1.5, 5000), rng.uniform(-np.pi, np.pi, 5000)]
    )
    # same sign convention as scipy's (no canonical flip); 4 ulp of 1 covers the different operation order
    np.testing.assert_allclose(euler_zyx_to_quat_wxyz(euler), euler_to_quat_wxyz(euler), rtol=0, atol=1e-15)


def test_formatter_next_to_powers_of_ten() -> None:
    """log10 rounds up just below a power of ten; the digits must still be 17 significant ones."""
    edges = [10.0**j for j in range(-25, 17)]
    values = np.array([v for e in edges for v in (np.nextafter(e, 0), e, np.nextafter(e, np.inf))])
    values = np.concatenate([values, -values])
    back = [float(x) for x in _text(values.reshape(-1, 1)).splitlines()]
    np.testing.assert_array_equal(back, values)
