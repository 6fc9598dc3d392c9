"""ROS 1 / ROS 2 bag reader: round trips through rosbags' writers, raw-offset vs deserializer, errors."""

from __future__ import annotations

import sqlite3
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from imunav.errors import ImuNavWarning, ReaderError, UnitsError
from imunav.readers import read
from imunav.readers.rosbag import read_rosbag

SHARED = Path(__file__).parents[1].parent / "shared" / "data"

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.rosbag2 import Writer as Writer2  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

IMU = "sensor_msgs/msg/Imu"
KINDS = ["ros1", "sqlite3", "mcap"]


def samples(n: int = 300, t0_ns: int = 1_700_000_000_123_456_789, seed: int = 1) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    return {
        "stamp_ns": t0_ns + np.arange(n, dtype=np.int64) * 5_000_000 + rng.integers(0, 1000, n),
        "gyro": rng.normal(0, 0.5, (n, 3)),
        "accel": rng.normal(0, 1.0, (n, 3)) + np.array([0, 0, 9.81]),
    }


def _imu_msg(
    store: Any,
    stamp_ns: int,
    gyro: np.ndarray,
    accel: np.ndarray,
    *,
    frame_id: str,
    seq: int,
    cov0: tuple[float, float] = (0.0, 0.0),
) -> Any:
    t = store.types
    time = t["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 10**9), nanosec=int(stamp_ns % 10**9))
    header_type = t["std_msgs/msg/Header"]
    header = (
        header_type(seq=seq, stamp=time, frame_id=frame_id)
        if "seq" in header_type.__dataclass_fields__
        else (header_type(stamp=time, frame_id=frame_id))
    )
    v3, quat = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
    cov = np.zeros(9, dtype=np.float64)
    gcov, acov = cov.copy(), cov.copy()
    gcov[0], acov[0] = cov0
    return t[IMU](
        header=header,
        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=cov,
        angular_velocity=v3(x=float(gyro[0]), y=float(gyro[1]), z=float(gyro[2])),
        angular_velocity_covariance=gcov,
        linear_acceleration=v3(x=float(accel[0]), y=float(accel[1]), z=float(accel[2])),
        linear_acceleration_covariance=acov,
    )


def write_bag(
    tmp_path: Path,
    kind: str,
    data: dict[str, Any],
    *,
    topics: tuple[str, ...] = ("/imu",),
    frame_id: str | list[str] = "imu_link",
    zero_stamps: bool = False,
    extra_string_topic: bool = False,
    order: np.ndarray | None = None,
    cov0: tuple[float, float] | None = None,
    cov0_from: int = 0,
) -> Path:
    """A bag with real sensor_msgs/Imu messages on ``topics`` written by rosbags' own writers.

    ``frame_id`` may be one per message; ``order`` is the order the messages are written in.
    """
    n = data["stamp_ns"].size
    if kind == "ros1":
        store = get_typestore(Stores.ROS1_NOETIC)
        path = tmp_path / "imu.bag"
        writer: Any = Writer1(path)
    else:
        store = get_typestore(Stores.ROS2_HUMBLE)
        path = tmp_path / f"bag_{kind}"
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    serialize = store.serialize_ros1 if kind == "ros1" else store.serialize_cdr
    with writer:
        conns = [writer.add_connection(tp, IMU, typestore=store) for tp in topics]
        if extra_string_topic:
            sconn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            writer.write(
                sconn,
                int(data["stamp_ns"][0]),
                serialize(store.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"),
            )
        for k in range(n) if order is None else order.tolist():
            stamp = 0 if zero_stamps else int(data["stamp_ns"][k])
            frame = frame_id if isinstance(frame_id, str) else frame_id[k]
            c0 = cov0 if cov0 is not None and k >= cov0_from else (0.0, 0.0)
            msg = _imu_msg(store, stamp, data["gyro"][k], data["accel"][k], frame_id=frame, seq=k, cov0=c0)
            raw = serialize(msg, IMU)
            for conn in conns:
                writer.write(conn, int(data["stamp_ns"][k]) + 1000, raw)  # record time 1 us after the stamp
    return path


def _expected_t(stamp_ns: np.ndarray) -> np.ndarray:
    return (stamp_ns // 10**9).astype(float) + (stamp_ns % 10**9) / 1e9


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("frame_id", ["imu_link", "", "a_longer_frame"])
def test_roundtrip(tmp_path: Path, kind: str, frame_id: str) -> None:
    data = samples()
    path = write_bag(tmp_path, kind, data, frame_id=frame_id)
    log = read(path)
    np.testing.assert_array_equal(log.gyro_b_radps, data["gyro"])  # float64 copied bit for bit
    np.testing.assert_array_equal(log.accel_b_mps2, data["accel"])
    np.testing.assert_array_equal(log.t_s, _expected_t(data["stamp_ns"]))
    assert log.meta["topic"] == "/imu"
    assert log.meta["frame_id"] == frame_id
    assert log.meta["time_source"] == "header"
    assert log.meta["decoder"] == ("sqlite-direct" if kind == "sqlite3" else "raw-offsets")
    assert log.meta["format"] == ("rosbag1" if kind == "ros1" else "rosbag2")


@pytest.mark.parametrize("kind", KINDS)
def test_fast_and_deserializer_agree(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path, kind, samples(seed=5), frame_id="odd")
    fast = read_rosbag(path)
    slow = read_rosbag(path, fast=False)
    assert slow.meta["decoder"] == "rosbags"
    np.testing.assert_array_equal(fast.t_s, slow.t_s)
    np.testing.assert_array_equal(fast.gyro_b_radps, slow.gyro_b_radps)
    np.testing.assert_array_equal(fast.accel_b_mps2, slow.accel_b_mps2)
    assert fast.meta["frame_id"] == slow.meta["frame_id"] == "odd"


def _assert_same_log(a: Any, b: Any) -> None:
    np.testing.assert_array_equal(a.t_s, b.t_s)
    np.testing.assert_array_equal(a.gyro_b_radps, b.gyro_b_radps)
    np.testing.assert_array_equal(a.accel_b_mps2, b.accel_b_mps2)
    assert {k: v for k, v in a.meta.items() if k != "decoder"} == {
        k: v for k, v in b.meta.items() if k != "decoder"
    }


def _db3(path: Path) -> Path:
    return next(path.glob("*.db3"))


@pytest.mark.parametrize(
    "case", ["imu_link", "", "a_longer_frame", "two-topics", "zero-stamps", "db3-file", "shuffled"]
)
def test_sqlite_direct_and_rosbags_paths_agree(tmp_path: Path, case: str) -> None:
    """The direct read of the .db3 file gives exactly the log rosbags' message iterator gives."""
    data = samples(seed=7)
    kw: dict[str, Any] = {}
    if case in {"imu_link", "", "a_longer_frame"}:
        kw["frame_id"] = case
    elif case == "two-topics":
        kw.update(topics=("/imu/a", "/imu/b"), extra_string_topic=True)
    elif case == "zero-stamps":
        kw["zero_stamps"] = True
    elif case == "shuffled":  # rows not in time order: both paths order by record time
        kw["order"] = np.random.default_rng(3).permutation(data["stamp_ns"].size)
    path = write_bag(tmp_path, "sqlite3", data, **kw)
    if case == "db3-file":
        path = _db3(path)
    topic = "/imu/b" if case == "two-topics" else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImuNavWarning)  # the zero-stamps case warns on both paths
        direct = read_rosbag(path, topic=topic)
        iterated = read_rosbag(path, topic=topic, direct=False)
    assert direct.meta["decoder"] == "sqlite-direct"
    assert iterated.meta["decoder"] == "raw-offsets"
    _assert_same_log(direct, iterated)
    np.testing.assert_array_equal(direct.gyro_b_radps, data["gyro"])


def test_sqlite_direct_deep_tree_small_pages(tmp_path: Path) -> None:
    """512-byte pages: a 3-level table B-tree (interior pages of interior pages) read the same."""
    path = write_bag(tmp_path, "sqlite3", samples(n=3000, seed=9))
    con = sqlite3.connect(_db3(path))
    con.execute("PRAGMA page_size = 512")
    con.execute("VACUUM")
    assert con.execute("PRAGMA page_size").fetchone() == (512,)
    con.close()
    direct = read_rosbag(path)
    assert direct.meta["decoder"] == "sqlite-direct"
    _assert_same_log(direct, read_rosbag(path, direct=False))


@pytest.mark.parametrize("case", ["frame-lengths-differ", "frames-differ", "overflow-pages"])
def test_sqlite_unusual_bags_fall_back_to_rosbags(tmp_path: Path, case: str) -> None:
    n = 200
    frames: str | list[str] = "x" * 400 if case == "overflow-pages" else "imu"
    if case == "frame-lengths-differ":
        frames = ["a" if k % 2 else "bb" for k in range(n)]
    elif case == "frames-differ":
        frames = ["ab" if k % 2 else "cd" for k in range(n)]
    path = write_bag(tmp_path, "sqlite3", samples(n=n), frame_id=frames)
    if case == "overflow-pages":  # a 716-byte message does not fit a 512-byte page
        con = sqlite3.connect(_db3(path))
        con.execute("PRAGMA page_size = 512")
        con.execute("VACUUM")
        con.close()
    log = read_rosbag(path)
    assert log.meta["decoder"] != "sqlite-direct"  # same-size messages of two frame_id lengths: rosbags
    _assert_same_log(log, read_rosbag(path, direct=False))


def test_sqlite_damaged_page_is_one_line_error(tmp_path: Path) -> None:
    path = write_bag(tmp_path, "sqlite3", samples(n=2000))
    db = _db3(path)
    raw = bytearray(db.read_bytes())
    page = len(raw) // 4096 // 2 * 4096  # a page in the middle of the messages table
    raw[page : page + 4096] = b"\xff" * 4096
    db.write_bytes(bytes(raw))
    with pytest.raises(ReaderError) as info:
        read(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg


@pytest.mark.parametrize("kind", ["sqlite3", "mcap"])
def test_ros2_storage_file_and_folder(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path, kind, samples())
    (store,) = [p for p in path.iterdir() if p.suffix in {".db3", ".mcap"}]
    assert len(read(store)) == 300  # the .db3 / .mcap file on its own


@pytest.mark.parametrize("kind", KINDS)
def test_zero_header_stamps_fall_back_to_record_time(tmp_path: Path, kind: str) -> None:
    data = samples()
    path = write_bag(tmp_path, kind, data, zero_stamps=True)
    with pytest.warns(
        ImuNavWarning, match=r"every header stamp on /imu is zero; using the bag's record time"
    ):
        log = read(path)
    assert log.meta["time_source"] == "record"
    np.testing.assert_array_equal(log.t_s, _expected_t(data["stamp_ns"] + 1000))


@pytest.mark.parametrize("kind", KINDS)
def test_topic_selection(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path, kind, samples(n=20), topics=("/imu/a", "/imu/b"), extra_string_topic=True)
    with pytest.raises(ReaderError, match=r"several Imu topics \(/imu/a, /imu/b\); choose one with --topic"):
        read(path)
    assert read(path, topic="/imu/b").meta["topic"] == "/imu/b"
    with pytest.raises(
        ReaderError, match=r"no topic '/nope'; topics present: .*/chatter \(std_msgs/msg/String\)"
    ):
        read(path, topic="/nope")
    with pytest.raises(ReaderError, match=r"topic /chatter is std_msgs/msg/String, not sensor_msgs/msg/Imu"):
        read(path, topic="/chatter")


def test_no_imu_topic(tmp_path: Path) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "bag"
    with Writer2(path, version=9) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        msg = store.types["std_msgs/msg/String"](data="x")
        writer.write(conn, 1, store.serialize_cdr(msg, "std_msgs/msg/String"))
    with pytest.raises(ReaderError, match=r"no sensor_msgs/Imu topic; topics present: /chatter"):
        read(path)


@pytest.mark.parametrize("kind", KINDS)
def test_truncated_or_corrupt_bag(tmp_path: Path, kind: str) -> None:
    path = write_bag(tmp_path, kind, samples())
    target = path if kind == "ros1" else next(p for p in path.iterdir() if p.suffix in {".db3", ".mcap"})
    raw = target.read_bytes()
    target.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ReaderError) as info:
        read(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert str(path) in msg


def test_garbage_bag(tmp_path: Path) -> None:
    path = tmp_path / "x.bag"
    path.write_bytes(b"not a bag at all")
    with pytest.raises(ReaderError, match=r"cannot read the bag"):
        read(path)
    empty = tmp_path / "e.bag"
    empty.write_bytes(b"")
    with pytest.raises(ReaderError, match=r"file is empty"):
        read(empty)


def test_units_for_bags_are_fixed(tmp_path: Path) -> None:
    path = write_bag(tmp_path, "ros1", samples(n=10))
    assert len(read(path, gyro_units="rad/s", accel_units="m/s2")) == 10
    with pytest.raises(
        UnitsError, match=r"--gyro-units deg/s contradicts the rosbag format, which is in rad/s"
    ):
        read(path, gyro_units="deg/s")
    with pytest.raises(UnitsError, match=r"--time-units does not apply"):
        read(path, time_units="s")


@pytest.mark.realdata
def test_real_robot_localization_bag() -> None:
    path = SHARED / "robot_localization_bags" / "test1.bag"
    if not path.exists():
        pytest.skip(f"real data not available: {path}")
    log = read(path)
    assert log.meta["topic"] == "/imu/data"
    assert log.meta["frame_id"] == "imu_link"
    assert len(log) == 11865
    assert log.rate_hz == pytest.approx(30.0, rel=0.02)
    # SOURCES.md: gravity on +y for this Husky IMU
    assert np.mean(log.accel_b_mps2[:, 1]) == pytest.approx(9.8, abs=0.3)
    slow = read_rosbag(path, fast=False)
    np.testing.assert_array_equal(log.gyro_b_radps, slow.gyro_b_radps)
    np.testing.assert_array_equal(log.t_s, slow.t_s)


def _bag_with_pending_wal(tmp_path: Path, kind_of_change: str) -> Path:
    """A bag of 300 messages whose last writes are still in its -wal file (recording not closed cleanly)."""
    import shutil

    path = write_bag(tmp_path, "sqlite3", samples(n=300))
    db = _db3(path)
    con = sqlite3.connect(db)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA wal_autocheckpoint=0")
    if kind_of_change == "delete":
        con.execute("DELETE FROM messages WHERE id > 250")
    else:  # the recorder's last 40 messages: rows written after the main file was last synced
        con.execute("CREATE TEMP TABLE keep AS SELECT * FROM messages WHERE id > 260")
        con.execute("DELETE FROM messages WHERE id > 260")
        con.commit()
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        con.execute("INSERT INTO messages SELECT * FROM keep")
    con.commit()
    wal = db.with_name(db.name + "-wal")
    shutil.copy(db, tmp_path / "pending-db")
    shutil.copy(wal, tmp_path / "pending-wal")  # closing would checkpoint and remove it
    con.close()
    shutil.copy(tmp_path / "pending-db", db)
    shutil.copy(tmp_path / "pending-wal", wal)
    return path


@pytest.mark.parametrize(("change", "expected"), [("delete", 250), ("append", 300)])
@pytest.mark.parametrize("direct", [True, False])
def test_sqlite_pending_write_ahead_log_is_read(
    tmp_path: Path, change: str, expected: int, direct: bool
) -> None:
    """The messages in a -wal file count (issue 11.3: they were dropped quietly, exit 0); input untouched."""
    path = _bag_with_pending_wal(tmp_path, change)
    db = _db3(path)
    before = {f.name: f.read_bytes() for f in path.iterdir()}
    if change == "append":  # the main file alone holds only the first 260
        assert sqlite3.connect(f"file:{db}?immutable=1", uri=True).execute(
            "SELECT count(*) FROM messages"
        ).fetchone() == (260,)
    with pytest.warns(ImuNavWarning, match=r"read the messages still in .*db3-wal"):
        log = read_rosbag(path, direct=direct)
    assert len(log) == expected
    data = samples(n=300)
    np.testing.assert_array_equal(log.gyro_b_radps, data["gyro"][:expected])
    assert log.meta["source"] == str(path)
    assert {f.name: f.read_bytes() for f in path.iterdir()} == before  # nothing written next to the input


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("cov0", "what"), [((-1.0, 0.0), "gyro"), ((0.0, -1.0), "accelerometer")])
@pytest.mark.parametrize("fast", [True, False])
def test_rep145_no_data_is_refused(
    tmp_path: Path, kind: str, cov0: tuple[float, float], what: str, fast: bool
) -> None:
    """Issue 11.8: covariance[0] = -1 (REP 145: no such data) was ignored and the zeros navigated."""
    path = write_bag(tmp_path, kind, samples(n=100), cov0=cov0, cov0_from=60)
    field = "angular_velocity_covariance" if what == "gyro" else "linear_acceleration_covariance"
    with pytest.raises(ReaderError, match=rf"message 61 has {field}\[0\] = -1, .*no {what} data \(40 of 100"):
        read_rosbag(path, fast=fast)
