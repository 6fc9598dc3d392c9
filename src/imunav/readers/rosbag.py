"""ROS 1 ``.bag`` and ROS 2 bags (sqlite3 ``.db3`` / ``.mcap``, folder or file) with ``sensor_msgs/Imu``.

Bags are opened with :class:`rosbags.highlevel.AnyReader`. The Imu messages are decoded in bulk from
their raw bytes: after the variable-length ``header.frame_id`` the message has a fixed layout
(orientation, 9 covariances, angular_velocity, 9, linear_acceleration, 9; float64), so all messages
of one length are one numpy structured array. Messages that do not fit that layout (big-endian CDR,
other lengths) go through rosbags' deserializer; both paths are tested to agree.
A plain ROS 2 sqlite3 bag is read straight from its ``.db3`` file instead
(:mod:`imunav.readers.sqlitebag`: 3.6 M messages in ~1 s instead of ~8 s); anything unusual there
falls back to this path, which is tested to give the identical log.

Frames and units: ``sensor_msgs/Imu`` is in rad/s and m/s^2 in the message's ``frame_id`` which, by
ROS REP 103, is x forward, y left, z up - imunav's body convention, so no axis change is made.
Time is the header stamp; when every header stamp is zero the record time is used instead (flagged
in ``meta["time_source"]`` and with an :class:`~imunav.errors.ImuNavWarning`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from imunav.errors import ReaderError
from imunav.readers.common import build_imu_log, row_namer, warn
from imunav.readers.sqlitebag import copy_with_wal_applied, pending_wal, read_direct
from imunav.records import ImuLog

IMU_TYPE: Final = "sensor_msgs/msg/Imu"
_CDR_LE: Final = b"\x00\x01\x00\x00"
_FIELDS: Final = ("t", "gyro x", "gyro y", "gyro z", "accel x", "accel y", "accel z")


class Decoded:
    """Imu messages as arrays: stamps (n,) int64 ns, gyro (n, 3) rad/s, accel (n, 3) m/s^2, frame ids."""

    def __init__(self, n: int) -> None:
        self.stamp_ns = np.zeros(n, dtype=np.int64)
        self.gyro = np.zeros((n, 3), dtype=np.float64)
        self.accel = np.zeros((n, 3), dtype=np.float64)
        self.frame_ids: set[str] = set()
        #: element 0 of angular_velocity_covariance and linear_acceleration_covariance (-1: no data)
        self.cov0 = np.zeros((n, 2), dtype=np.float64)

    @classmethod
    def of(
        cls,
        stamp_ns: NDArray[np.int64],
        gyro: NDArray[np.float64],
        accel: NDArray[np.float64],
        frames: set[str],
        cov0: NDArray[np.float64],
    ) -> Decoded:
        """Wrap arrays decoded elsewhere (the direct sqlite3 path)."""
        out = cls(0)
        out.stamp_ns, out.gyro, out.accel, out.frame_ids, out.cov0 = stamp_ns, gyro, accel, frames, cov0
        return out


def _layout(ros2: bool, strlen: int) -> tuple[np.dtype[Any], int]:
    """Structured dtype of one Imu message whose frame_id field holds ``strlen`` bytes, and its size.

    ROS 1: seq u4, stamp (u4 sec, u4 nsec), frame_id (u4 len + bytes), then 37 packed float64.
    CDR (ROS 2): 4-byte encapsulation, stamp (i4 sec, u4 nanosec), frame_id (u4 len incl. NUL +
    bytes), padding to 8 bytes counted from after the encapsulation, then 37 float64.
    """
    pos = 16 + strlen
    if ros2:
        pos += -(pos - 4) % 8
    names = ["enc", "sec", "nsec", "slen", "gyro", "accel", "gcov0", "acov0"]
    formats: list[Any] = ["V4", "<i4" if ros2 else "<u4", "<u4", "<u4", ("<f8", 3), ("<f8", 3), "<f8", "<f8"]
    offsets = [0, 4, 8, 12, pos + 8 * 13, pos + 8 * 25, pos + 8 * 16, pos + 8 * 28]
    if strlen:
        names.append("frame")
        formats.append(f"S{strlen}")  # "S" drops the trailing NUL of the CDR string
        offsets.append(16)
    dtype = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": pos + 8 * 37})
    return dtype, pos + 8 * 37


def decode_fast(raws: list[bytes], *, ros2: bool) -> Decoded | None:
    """Decode Imu messages from their raw bytes with fixed offsets; None if any message does not fit."""
    n = len(raws)
    lengths = np.array(list(map(len, raws)), dtype=np.int64)
    out = Decoded(n)
    groups = np.unique(lengths)
    for length in groups:
        idx = np.flatnonzero(lengths == length)
        first = raws[int(idx[0])]
        if length < 16 or (ros2 and first[:4] != _CDR_LE):
            return None
        strlen = int.from_bytes(first[12:16], "little")
        dtype, size = _layout(ros2, strlen)
        if size != length:
            return None
        # one frame_id length (the common case): join the list as is, no per-message indexing
        joined = b"".join(raws) if groups.size == 1 else b"".join([raws[i] for i in idx.tolist()])
        arr = np.frombuffer(joined, dtype=dtype)
        if np.any(arr["slen"] != strlen) or (ros2 and np.any(arr["enc"] != np.void(_CDR_LE))):
            return None
        sec = arr["sec"].astype(np.int64)
        out.stamp_ns[idx] = sec * 1_000_000_000 + arr["nsec"].astype(np.int64)
        out.gyro[idx] = arr["gyro"]
        out.accel[idx] = arr["accel"]
        out.cov0[idx, 0] = arr["gcov0"]
        out.cov0[idx, 1] = arr["acov0"]
        names = np.unique(arr["frame"]).tolist() if strlen else [b""]
        out.frame_ids.update(name.decode("utf-8", "replace") for name in names)
    return out


def decode_slow(deserialize: Any, raws: list[bytes]) -> Decoded:
    """Decode with rosbags' deserializer (``AnyReader.deserialize``), one message at a time."""
    out = Decoded(len(raws))
    for k, raw in enumerate(raws):
        msg = deserialize(raw, IMU_TYPE)
        stamp = msg.header.stamp
        out.stamp_ns[k] = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        w, a = msg.angular_velocity, msg.linear_acceleration
        out.gyro[k] = (w.x, w.y, w.z)
        out.accel[k] = (a.x, a.y, a.z)
        out.cov0[k] = (msg.angular_velocity_covariance[0], msg.linear_acceleration_covariance[0])
        out.frame_ids.add(str(msg.header.frame_id))
    return out


def read_rosbag(
    path: str | Path,
    *,
    topic: str | None = None,
    fast: bool = True,
    direct: bool = True,
    on_duplicate: str = "error",
) -> ImuLog:
    """Read the ``sensor_msgs/Imu`` messages of one topic of a ROS 1 or ROS 2 bag.

    Parameters
    ----------
    path : path-like
        ROS 1 ``.bag`` file, ROS 2 bag folder (``metadata.yaml``), or a ``.db3`` / ``.mcap`` file.
    topic : str, optional
        The Imu topic; may be left out when the bag has exactly one.
    fast : bool
        Decode raw bytes at fixed offsets (False: rosbags' deserializer for every message).
    direct : bool
        With ``fast``, read a plain ROS 2 sqlite3 bag straight from its file
        (:mod:`imunav.readers.sqlitebag`; False: through rosbags' message iterator).
    on_duplicate : {"error", "first", "mean"}
        Repeated time stamps with different readings (see :func:`imunav.readers.read`).

    Returns
    -------
    ImuLog
        ``t_s`` (n,) s (header stamps, ROS time); ``gyro_b_radps`` (n, 3) rad/s and
        ``accel_b_mps2`` (n, 3) m/s^2 in the message frame (REP 103: x forward, y left, z up).
        ``meta`` has ``topic``, ``frame_id``, ``time_source`` (``header`` or ``record``) and ``decoder``
        (``sqlite-direct``, ``raw-offsets`` or ``rosbags``).

    Raises
    ------
    ReaderError
        Unreadable/corrupt bag, no Imu topic, several Imu topics and no ``topic``, unknown topic.
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    source = Path(path)
    if pending := pending_wal(source):
        return _read_with_wal(
            source, pending, topic=topic, fast=fast, direct=direct, on_duplicate=on_duplicate
        )
    found = read_direct(source, topic, imu_type=IMU_TYPE, choose=_choose_topic) if fast and direct else None
    if found is not None:
        got = Decoded.of(found.stamp_ns, found.gyro, found.accel, found.frame_ids, found.cov0)
        return _build(source, found.topic, got, found.record_ns, True, "sqlite-direct", on_duplicate)
    try:
        with AnyReader([source], default_typestore=get_typestore(Stores.LATEST)) as reader:
            topics = {name: info.msgtype for name, info in reader.topics.items()}
            topic = _choose_topic(source, topics, topic)
            conns = [c for c in reader.connections if c.topic == topic]
            raws: list[bytes] = []
            rec: list[int] = []
            for _, t_ns, raw in reader.messages(connections=conns):
                raws.append(raw)
                rec.append(t_ns)
            if not raws:
                raise ReaderError(f"{source}: topic {topic} has no messages")
            ros2 = bool(reader.is2)
            decoded = decode_fast(raws, ros2=ros2) if fast else None
            decoder = "raw-offsets"
            if decoded is None:
                decoded, decoder = decode_slow(reader.deserialize, raws), "rosbags"
    except ReaderError:
        raise
    except Exception as err:  # rosbags, sqlite3, mcap, struct errors on corrupt or truncated bags
        raise ReaderError(
            f"{source}: cannot read the bag, it may be truncated or corrupt ({_short(err)})"
        ) from err
    return _build(source, topic, decoded, np.asarray(rec, dtype=np.int64), ros2, decoder, on_duplicate)


def _read_with_wal(
    source: Path, pending: list[Path], *, topic: str | None, fast: bool, direct: bool, on_duplicate: str
) -> ImuLog:
    """Read a bag whose last messages are still in a ``-wal`` file, from a temporary copy with it applied."""
    import sqlite3
    import tempfile

    names = ", ".join(f"{p.name}-wal" for p in pending)
    with tempfile.TemporaryDirectory(prefix="imunav-wal-") as tmp:
        try:
            copy = copy_with_wal_applied(source, Path(tmp))
        except (OSError, sqlite3.Error) as err:
            raise ReaderError(
                f"{source}: its last messages are in {names} (a recording not closed cleanly), and applying "
                f"that write-ahead log to a temporary copy failed ({_short(err)}); "
                "free space in the temp folder or checkpoint a copy with sqlite3"
            ) from err
        try:
            log = read_rosbag(copy, topic=topic, fast=fast, direct=direct, on_duplicate=on_duplicate)
        except ReaderError as err:
            raise ReaderError(str(err).replace(str(copy), str(source))) from err
        inner = [w.replace(str(copy), str(source)) for w in log.meta.get("warnings", [])]
    note = (
        f"{source}: read the messages still in {names} (a recording not closed cleanly) "
        "by applying that write-ahead log to a temporary copy; the input was not changed"
    )
    warn(note, [])
    return log.with_meta(source=str(source), wal_applied=[str(p) for p in pending], warnings=[note, *inner])


def _build(
    source: Path,
    topic: str,
    decoded: Decoded,
    record_ns: NDArray[np.int64],
    ros2: bool,
    decoder: str,
    on_duplicate: str = "error",
) -> ImuLog:
    """Header stamps (or record times when every header stamp is zero) -> the checked ImuLog."""
    _check_rep145(source, topic, decoded.cov0)
    notes: list[str] = []
    stamp_ns = decoded.stamp_ns
    time_source = "header"
    if not np.any(stamp_ns):
        stamp_ns = record_ns
        time_source = "record"
        warn(f"{source}: every header stamp on {topic} is zero; using the bag's record time instead", notes)
    meta: dict[str, Any] = {
        "source": str(source),
        "format": "rosbag2" if ros2 else "rosbag1",
        "topic": topic,
        "frame_id": sorted(decoded.frame_ids)[0]
        if len(decoded.frame_ids) == 1
        else sorted(decoded.frame_ids),
        "time_source": time_source,
        "decoder": decoder,
        "units": {"time": "ns", "gyro": "rad/s", "accel": "m/s2"},
        "units_source": {"time": "message", "gyro": "message", "accel": "message"},
        "frame": "message frame_id, REP 103 (x forward, y left, z up) = imunav body axes",
    }
    return build_imu_log(
        source,
        _ns_to_s(stamp_ns),
        decoded.gyro,
        decoded.accel,
        meta,
        names=_FIELDS,
        name_row=row_namer(None, "message"),
        notes=notes,
        on_duplicate=on_duplicate,
    )


def _check_rep145(source: Path, topic: str, cov0: NDArray[np.float64]) -> None:
    """Refuse messages that say they carry no gyro or no accelerometer data (REP 145: covariance[0] = -1).

    Such a message holds zeros in that vector; navigating them would integrate zeros as if measured.
    """
    for j, (field, what) in enumerate(
        (("angular_velocity_covariance", "gyro"), ("linear_acceleration_covariance", "accelerometer"))
    ):
        none = np.flatnonzero(cov0[:, j] == -1.0)
        if none.size:
            raise ReaderError(
                f"{source}: {topic}: message {int(none[0]) + 1} has {field}[0] = -1, which by REP 145 "
                f"means it carries no {what} data ({none.size} of {cov0.shape[0]} messages); "
                "imunav needs both the gyro and the accelerometer in every message "
                "(a driver publishing them on separate topics must be merged first)"
            )


def _ns_to_s(stamp_ns: NDArray[np.int64]) -> NDArray[np.float64]:
    """Integer ns -> float s, exact seconds plus correctly rounded fraction."""
    sec = stamp_ns // 1_000_000_000
    return np.asarray(sec.astype(np.float64) + (stamp_ns - sec * 1_000_000_000) / 1e9, dtype=np.float64)


def _choose_topic(source: Path, topics: dict[str, str | None], topic: str | None) -> str:
    imu = sorted(name for name, typ in topics.items() if typ == IMU_TYPE)
    listing = ", ".join(f"{n} ({t})" for n, t in sorted(topics.items())) or "none"
    if topic is None:
        if not imu:
            raise ReaderError(f"{source}: no sensor_msgs/Imu topic; topics present: {listing}")
        if len(imu) > 1:
            raise ReaderError(f"{source}: several Imu topics ({', '.join(imu)}); choose one with --topic")
        return imu[0]
    if topic not in topics:
        raise ReaderError(f"{source}: no topic {topic!r}; topics present: {listing}")
    if topics[topic] != IMU_TYPE:
        raise ReaderError(
            f"{source}: topic {topic} is {topics[topic]}, not {IMU_TYPE}; "
            f"Imu topics: {', '.join(imu) or 'none'}"
        )
    return topic


def _short(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 160 else text[:160] + "..."
