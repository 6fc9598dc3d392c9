"""Fuzzing every reader: whatever the bytes, only the project's errors escape, in bounded time (issue 11).

Each test starts from a small valid file of one format and lets hypothesis damage it (flip, cut,
insert, repeat bytes). ``read`` must return a log or raise an :class:`~imunav.errors.ImuNavError`;
any other exception is a bug. A reading that runs longer than ``LIMIT_S`` is interrupted by an
alarm signal and fails the test (pyulog and rosbags are Python, so the alarm reaches them).
"""

from __future__ import annotations

import signal
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from imunav.errors import ImuNavError, ImuNavWarning
from imunav.readers import read, read_truth
from imunav.records import ImuLog
from imunav.writers import write_euroc_imu

DATA = Path(__file__).parent / "data"
#: One damaged file must be refused or read within this (a few ms to ~0.3 s each, here).
LIMIT_S = 10.0


class Hang(Exception):  # noqa: N818 - raised by the alarm
    """The reader did not return within LIMIT_S."""


@contextmanager
def bounded(seconds: float) -> Iterator[None]:
    def alarm(_signum: int, _frame: object) -> None:
        raise Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


@st.composite
def damaged(draw: st.DrawFn, raw: bytes, keep: int = 0) -> bytes:
    """``raw`` with 1-4 edits past byte ``keep`` (the magic is kept so the same reader is tried)."""
    data = bytearray(raw)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["flip", "cut", "insert", "repeat", "zero"]))
        at = draw(st.integers(keep, max(keep, len(data) - 1)))
        if kind == "flip" and at < len(data):
            data[at] ^= draw(st.integers(1, 255))
        elif kind == "cut":
            del data[at:]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=64))
        elif kind == "repeat":
            data[at:] = bytes([draw(st.integers(0, 255))]) * draw(st.integers(1, 70_000))
        else:
            n = draw(st.integers(1, 4096))
            data[at : at + n] = bytes(len(data[at : at + n]))
    return bytes(data)


def _try(path: Path, reader: object = read) -> None:
    with warnings.catch_warnings(), bounded(LIMIT_S):
        warnings.simplefilter("ignore", ImuNavWarning)
        try:
            out = reader(path)  # type: ignore[operator]
        except ImuNavError:
            return
    assert out is not None


def _imu_log(n: int = 300) -> ImuLog:
    rng = np.random.default_rng(0)
    t = 1_400_000_000.0 + np.arange(n) / 100.0
    return ImuLog(
        t, 0.01 * rng.standard_normal((n, 3)), np.array([0, 0, 9.81]) + 0.02 * rng.standard_normal((n, 3))
    )


FUZZ = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    tmp = tmp_path_factory.mktemp("seeds")
    out = {"euroc": write_euroc_imu(_imu_log(), tmp / "imu.csv").read_bytes()}
    out["csv"] = (DATA / "xio_short_walk_12-16s.csv").read_bytes()[:20_000]
    out["ulog"] = (DATA / "sample_log_small.ulg").read_bytes()[:120_000]
    out["tum"] = b"".join(f"{1000 + k / 100:.2f} {k * 0.01} 0 0 0 0 0 1\n".encode() for k in range(200))
    try:
        from imunav.writers import write_ros2_bag

        bag = write_ros2_bag(_imu_log(), tmp / "bag2")
        out["db3"] = next(bag.glob("*.db3")).read_bytes()
        mcap = write_ros2_bag(_imu_log(), tmp / "bagm", storage="mcap")
        out["mcap"] = next(mcap.glob("*.mcap")).read_bytes()
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS1_NOETIC)
        ty = store.types
        path = tmp / "imu.bag"
        with Writer1(path) as writer:
            conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
            for k in range(200):
                msg = ty["sensor_msgs/msg/Imu"](
                    header=ty["std_msgs/msg/Header"](
                        seq=k,
                        stamp=ty["builtin_interfaces/msg/Time"](sec=1000 + k // 100, nanosec=k % 100 * 10**7),
                        frame_id="imu",
                    ),
                    orientation=ty["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    orientation_covariance=np.zeros(9),
                    angular_velocity=ty["geometry_msgs/msg/Vector3"](x=0.01, y=0.0, z=0.0),
                    angular_velocity_covariance=np.zeros(9),
                    linear_acceleration=ty["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.81),
                    linear_acceleration_covariance=np.zeros(9),
                )
                writer.write(
                    conn,
                    (1000 + k // 100) * 10**9 + k % 100 * 10**7,
                    store.serialize_ros1(msg, "sensor_msgs/msg/Imu"),
                )
        out["bag"] = path.read_bytes()
    except ImportError:
        pass
    return out


def _fuzz(
    seeds: dict[str, bytes], kind: str, suffix: str, tmp_path: Path, keep: int, reader: object = read
) -> None:
    if kind not in seeds:
        pytest.skip(f"no {kind} writer installed")
    raw = seeds[kind]

    @FUZZ
    @given(damaged(raw, keep))
    def check(data: bytes) -> None:
        path = tmp_path / f"fuzz{suffix}"
        path.write_bytes(data)
        _try(path, reader)

    check()


def test_fuzz_euroc_csv(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "euroc", ".csv", tmp_path, keep=0)


def test_fuzz_generic_csv(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "csv", ".csv", tmp_path, keep=0)


def test_fuzz_ulog(seeds: dict[str, bytes], tmp_path: Path) -> None:
    pytest.importorskip("pyulog")
    _fuzz(seeds, "ulog", ".ulg", tmp_path, keep=7)


def test_fuzz_ros1_bag(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "bag", ".bag", tmp_path, keep=13)


def test_fuzz_ros2_sqlite(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "db3", ".db3", tmp_path, keep=16)


def test_fuzz_ros2_mcap(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "mcap", ".mcap", tmp_path, keep=8)


def test_fuzz_truth_tum(seeds: dict[str, bytes], tmp_path: Path) -> None:
    _fuzz(seeds, "tum", ".tum", tmp_path, keep=0, reader=read_truth)
