"""Direct read of the Imu messages of a ROS 2 sqlite3 bag: the file's table B-tree walked in numba.

rosbags hands out messages one Python tuple at a time (3.6 M messages: ~5 s), and its storage
open counts the messages per topic with a join that builds a temporary index (~1 s). A single
``SELECT timestamp, data`` through ``sqlite3`` is no cure: 3.6 M rows still cost ~2.4 s in Python
objects (``group_concat`` of the blobs: ~2.3 s). So the common case is read here from the database
file itself: ``sqlite3`` answers the small questions (tables, columns, topic ids, root page, row
count), then :func:`_walk_leaves` walks the ``messages`` table B-tree of the memory-mapped file in
rowid order (documented file format, https://www.sqlite.org/fileformat2.html) and returns, for the
rows of one topic, the record timestamp and where the ``data`` blob lies in the file; all messages
of one length are then decoded at fixed offsets like :func:`imunav.readers.rosbag.decode_fast`.

Anything this path does not expect - compression, mcap, a storage plugin or metadata it does not
know, a table layout other than rosbag2's, payloads spilling to overflow pages, messages of
different lengths, big-endian CDR, frame ids of different lengths, a page that does not parse, a
file shorter than its header says, an ambiguous topic - returns None, and the caller reads the
bag with rosbags, which also words every error. Rows come in rosbags' order: ``ORDER BY
timestamp`` through the timestamp index, ties in rowid order (a stable sort when the rowid order
is not already time order). Tested against the rosbags path in tests/test_readers_rosbag.py.
"""

from __future__ import annotations

import mmap
import sqlite3
import sys
from collections.abc import Callable
from pathlib import Path, PurePath
from typing import Final, NamedTuple

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.errors import ReaderError

_HEADER: Final = b"SQLite format 3\x00"
_MAX_DEPTH: Final = 64
_COLUMNS: Final = ["id", "topic_id", "timestamp", "data"]
_LEAF_TABLE, _INTERIOR_TABLE = 13, 5


@kernel(inline="always")
def _varint(buf: NDArray[np.uint8], p: int, end: int) -> tuple[int, int]:
    """SQLite varint at ``buf[p]`` (1-9 bytes, big-endian): (value, next offset); next = -1 past ``end``."""
    v = 0
    for i in range(9):
        if p >= end:
            return 0, -1
        b = int(buf[p])
        p += 1
        if i == 8:
            return (v << 8) | b, p
        v = (v << 7) | (b & 0x7F)
        if b < 0x80:
            return v, p
    return v, p


@kernel(inline="always")
def _int_size(st: int) -> int:
    """Bytes of an integer record value of serial type ``st`` (1-6; 8 and 9 are the constants 0, 1)."""
    if st <= 4:
        return st
    if st == 5:
        return 6
    return 8 if st == 6 else 0


@kernel(inline="always")
def _be_int(buf: NDArray[np.uint8], p: int, size: int) -> int:
    """Signed big-endian integer of ``size`` bytes."""
    v = 0
    for i in range(size):
        v = (v << 8) | int(buf[p + i])
    if size < 8 and v >= 1 << (8 * size - 1):
        v -= 1 << (8 * size)
    return v


@kernel(inline="always")
def _le(buf: NDArray[np.uint8], p: int, size: int) -> np.uint64:
    """Unsigned little-endian integer of ``size`` (<= 8) bytes."""
    v = np.uint64(0)
    for i in range(size):
        v |= np.uint64(buf[p + i]) << np.uint64(8 * i)
    return v


@kernel
def _read_imu(  # noqa: PLR0911 - one return per way a page can be unexpected
    buf: NDArray[np.uint8],
    page_size: int,
    usable: int,
    root: int,
    topic_id: int,
    stamp_ns: NDArray[np.int64],
    record_ns: NDArray[np.int64],
    gyro: NDArray[np.uint64],
    accel: NDArray[np.uint64],
    cov0: NDArray[np.uint64],
) -> tuple[int, int, int]:
    """Imu messages of ``topic_id`` in the table B-tree at page ``root``: (rows, reason, first offset).

    The B-tree is walked in rowid order. Columns are rosbag2's (id = rowid, topic_id, timestamp,
    data); each ``data`` blob of the topic must be a little-endian CDR ``sensor_msgs/Imu`` of one
    fixed layout (the first message's frame_id length, the same frame_id bytes in every message).
    Header stamps go to ``stamp_ns``, record stamps to ``record_ns``, and the raw float64 bits of
    angular_velocity and linear_acceleration to the (n, 3) ``gyro`` / ``accel`` (uint64 views), and
    element 0 of their covariances to the (n, 2) ``cov0`` (-1 there: no such data, REP 145).
    Every offset is checked against its page, so a damaged file gives a reason, never a bad read.
    Reasons (0 = read): 1 page number out of the file, 2 not a table B-tree page, 3 cell outside
    its page, 4 payload on overflow pages, 5 record not (NULL, int, int, blob), 6 more rows than
    ``count(*)``, 7 too deep or a cycle, 8 a message of another length or layout, 9 frame ids differ.
    ``first offset`` is where the first message starts (its frame_id names the frame).
    """
    npages = buf.size // page_size
    stack_page = np.zeros(_MAX_DEPTH, dtype=np.int64)
    stack_next = np.zeros(_MAX_DEPTH, dtype=np.int64)
    sp = 0
    stack_page[0] = root
    visits = 0
    n = 0
    cap = stamp_ns.size
    first = -1
    length = 0
    flen = 0
    gyro_at = 0
    accel_at = 0
    while sp >= 0:
        pg = stack_page[sp]
        if pg < 1 or pg > npages:
            return n, 1, first
        base = (pg - 1) * page_size
        h = base + (100 if pg == 1 else 0)
        end = base + usable
        kind = int(buf[h])
        ncell = (int(buf[h + 3]) << 8) | int(buf[h + 4])
        if kind == _INTERIOR_TABLE:
            i = stack_next[sp]
            if i > ncell:
                sp -= 1
                continue
            if i < ncell:
                q = h + 12 + 2 * i
                if q + 2 > end:
                    return n, 3, first
                cp = base + ((int(buf[q]) << 8) | int(buf[q + 1]))
            else:
                cp = h + 8  # the right-most child pointer in the page header
            if cp < h or cp + 4 > end:
                return n, 3, first
            child = _be_int(buf, cp, 4) & 0xFFFFFFFF
            stack_next[sp] = i + 1
            visits += 1
            if sp + 1 >= _MAX_DEPTH or visits > npages:
                return n, 7, first
            sp += 1
            stack_page[sp] = child
            stack_next[sp] = 0
            continue
        if kind != _LEAF_TABLE:
            return n, 2, first
        if h + 8 + 2 * ncell > end:
            return n, 3, first
        for i in range(ncell):
            q = h + 8 + 2 * i
            cp = base + ((int(buf[q]) << 8) | int(buf[q + 1]))
            if cp < h + 8 or cp >= end:
                return n, 3, first
            size, cp = _varint(buf, cp, end)
            _rowid, cp = _varint(buf, cp, end) if cp >= 0 else (0, -1)
            if cp < 0:
                return n, 3, first
            if size > usable - 35:
                return n, 4, first
            if cp + size > end:
                return n, 3, first
            rec_end = cp + size
            hsize, q = _varint(buf, cp, rec_end)
            hend = cp + hsize
            if q < 0 or hsize < 5 or hend > rec_end:
                return n, 5, first
            st0, q = _varint(buf, q, hend)
            st1, q = _varint(buf, q, hend) if q >= 0 else (0, -1)
            st2, q = _varint(buf, q, hend) if q >= 0 else (0, -1)
            st3, q = _varint(buf, q, hend) if q >= 0 else (0, -1)
            if q < 0 or st0 != 0 or not (1 <= st1 <= 9 and st1 != 7) or not (1 <= st2 <= 9 and st2 != 7):
                return n, 5, first
            if st3 < 12 or st3 % 2 != 0:
                return n, 5, first
            p = hend
            s1 = _int_size(st1)
            s2 = _int_size(st2)
            blob = (st3 - 12) // 2
            if p + s1 + s2 + blob > rec_end:
                return n, 5, first
            tid = 0 if st1 == 8 else (1 if st1 == 9 else _be_int(buf, p, s1))
            if tid != topic_id:
                continue
            p += s1
            stamp = 0 if st2 == 8 else (1 if st2 == 9 else _be_int(buf, p, s2))
            p += s2
            if n >= cap:
                return n, 6, first
            if first < 0:  # the layout of the first message: CDR string length at 12, data from pos
                if blob < 16:
                    return n, 8, first
                flen = 4 + int(_le(buf, p + 12, 4))
                pos = 12 + flen
                pos += (8 - (pos - 4) % 8) % 8
                gyro_at, accel_at, length = pos + 8 * 13, pos + 8 * 25, pos + 8 * 37
                first = p
            if blob != length or buf[p] != 0 or buf[p + 1] != 1 or buf[p + 2] != 0 or buf[p + 3] != 0:
                return n, 8, first
            for j in range(flen):  # the string length and the frame_id bytes of the first message
                if buf[p + 12 + j] != buf[first + 12 + j]:
                    return n, 9 if j >= 4 else 8, first
            sec = np.int64(np.int32(np.uint32(_le(buf, p + 4, 4))))
            stamp_ns[n] = sec * 1_000_000_000 + np.int64(_le(buf, p + 8, 4))
            record_ns[n] = stamp
            for c in range(3):
                gyro[n, c] = _le(buf, p + gyro_at + 8 * c, 8)
                accel[n, c] = _le(buf, p + accel_at + 8 * c, 8)
            cov0[n, 0] = _le(buf, p + gyro_at + 24, 8)
            cov0[n, 1] = _le(buf, p + accel_at + 24, 8)
            n += 1
        sp -= 1
    return n, 0, first


class _Unsupported(Exception):  # noqa: N818 - a signal, not an error shown to anyone
    """This bag is not the common case: read it with rosbags."""


class Direct(NamedTuple):
    """What :func:`read_direct` read: topic, stamps (n,) int64 ns, gyro and accel (n, 3), frame ids."""

    topic: str
    stamp_ns: NDArray[np.int64]
    record_ns: NDArray[np.int64]
    gyro: NDArray[np.float64]
    accel: NDArray[np.float64]
    frame_ids: set[str]
    cov0: NDArray[np.float64]


Chooser = Callable[[Path, dict[str, str | None], str | None], str]


def storage_files(source: Path) -> tuple[list[Path], dict[str, str | None]] | None:  # noqa: PLR0911
    """The sqlite3 files of a ROS 2 bag and its topics (name -> type), or None if not the plain case.

    A folder's ``metadata.yaml`` is read as rosbags reads it (version <= 9, storage ``sqlite3``,
    no compression, cdr); a bare ``.db3`` file lists the topics of its ``topics`` table.
    """
    if source.is_dir():
        from ruamel.yaml import YAML

        try:
            info = YAML(typ="safe").load((source / "metadata.yaml").read_text())[
                "rosbag2_bagfile_information"
            ]
            mode = str(info.get("compression_mode", "") or "").lower()
            if info["version"] > 9 or info["storage_identifier"] != "sqlite3" or mode not in {"", "none"}:
                return None
            files = [source / PurePath(x).name for x in info["relative_file_paths"]]
            topics: dict[str, str | None] = {}
            for x in info["topics_with_message_count"]:
                tm = x["topic_metadata"]
                if tm["serialization_format"] != "cdr" or tm["name"] in topics:
                    return None
                topics[tm["name"]] = tm["type"]
        except Exception:  # unreadable or unexpected metadata: rosbags words the error
            return None
        return (files, topics) if all(f.is_file() for f in files) else None
    if source.suffix != ".db3":
        return None
    con = _connect(source)
    try:
        rows = con.execute("SELECT name, type, serialization_format FROM topics ORDER BY id").fetchall()
    finally:
        con.close()
    if len({r[0] for r in rows}) != len(rows) or any(r[2] != "cdr" for r in rows):
        return None
    return [source], {r[0]: r[1] for r in rows}


def pending_wal(source: Path) -> list[Path]:
    """The ``.db3`` files of a ROS 2 bag (folder or file) that have a non-empty ``-wal`` file beside them.

    A recording that was not closed cleanly (killed recorder, power loss, still running) keeps its
    last messages in ``NAME.db3-wal``; both rosbags and the direct walker open the database
    immutable and would not see them.
    """
    dbs = sorted(source.glob("*.db3")) if source.is_dir() else [source] if source.suffix == ".db3" else []
    out = []
    for db in dbs:
        wal = db.with_name(db.name + "-wal")
        if wal.is_file() and wal.stat().st_size > 0:
            out.append(db)
    return out


def copy_with_wal_applied(source: Path, into: Path) -> Path:
    """A copy of the bag in folder ``into`` with every pending ``-wal`` checkpointed into its ``.db3``.

    The input is never written: the ``.db3`` and its ``-wal`` are copied, and SQLite itself replays
    the log into the copy (``PRAGMA wal_checkpoint(TRUNCATE)``). Returns the path to read instead
    of ``source`` (a folder or a ``.db3`` file, as ``source``).
    """
    import shutil

    if source.is_dir():
        target = into / source.name
        target.mkdir()
        for f in source.iterdir():
            if f.is_file() and not f.name.endswith("-shm"):
                shutil.copy2(f, target / f.name)
    else:
        target = into / source.name
        shutil.copy2(source, target)
        wal = source.with_name(source.name + "-wal")
        shutil.copy2(wal, target.with_name(target.name + "-wal"))
    for db in pending_wal(target):
        con = sqlite3.connect(db)
        try:
            busy, _log, _done = con.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()
            con.execute("PRAGMA journal_mode=DELETE")
        finally:
            con.close()
        if busy:
            raise ReaderError(f"{source}: cannot apply the pending write-ahead log of {db.name}")
    return target


def _connect(path: Path) -> sqlite3.Connection:
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro&immutable=1", uri=True)


Rows = tuple[
    NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64], str, NDArray[np.float64]
]


def _file_rows(path: Path, topic: str, imu_type: str) -> Rows | None:
    """(header stamps, record stamps, gyro, accel, frame id) of the topic in one file, rosbags' order.

    None when the file has no such topic; raises :class:`_Unsupported` for anything unusual.
    """
    wal = path.with_name(path.name + "-wal")
    if wal.is_file() and wal.stat().st_size > 0:
        raise _Unsupported  # pages still in the write-ahead log (a recording not closed cleanly)
    con = _connect(path)
    try:
        tables = {
            r[0]: r[1] for r in con.execute("SELECT name, rootpage FROM sqlite_master WHERE type='table'")
        }
        if "messages" not in tables or "topics" not in tables:
            raise _Unsupported
        if [r[1] for r in con.execute("PRAGMA table_info(messages)")][:4] != _COLUMNS:
            raise _Unsupported
        ids = [
            r[0]
            for r in con.execute("SELECT id, type, serialization_format FROM topics WHERE name = ?", (topic,))
            if r[1] == imu_type and r[2] == "cdr"
        ]
        if len(ids) != 1:
            if ids:
                raise _Unsupported
            return None
        (count,) = con.execute("SELECT count(*) FROM messages").fetchone()
    finally:
        con.close()
    with path.open("rb") as fh:
        try:
            mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except ValueError as err:  # an empty file
            raise _Unsupported from err
    buf = np.frombuffer(mm, dtype=np.uint8)
    if buf.size < 100 or bytes(buf[:16]) != _HEADER:
        raise _Unsupported
    page_size = int.from_bytes(bytes(buf[16:18]), "big")
    page_size = 65536 if page_size == 1 else page_size
    usable = page_size - int(buf[20])
    header_pages = int.from_bytes(bytes(buf[28:32]), "big")
    valid = bytes(buf[24:28]) == bytes(buf[92:96])
    if page_size < 512 or usable < 480 or (valid and header_pages * page_size > buf.size):
        raise _Unsupported  # truncated, or not a database file this walker knows
    stamp = np.empty(count, dtype=np.int64)
    record = np.empty(count, dtype=np.int64)
    gyro = np.empty((count, 3), dtype=np.float64)
    accel = np.empty((count, 3), dtype=np.float64)
    cov0 = np.empty((count, 2), dtype=np.float64)
    n, reason, first = _read_imu(
        buf, page_size, usable, int(tables["messages"]), int(ids[0]), stamp, record,
        gyro.view(np.uint64), accel.view(np.uint64), cov0.view(np.uint64),
    )  # fmt: skip
    if reason:
        raise _Unsupported
    if n == 0:
        return None
    flen = int.from_bytes(bytes(buf[first + 12 : first + 16]), "little")
    frame = bytes(buf[first + 16 : first + 16 + flen]).rstrip(b"\x00").decode("utf-8", "replace")
    del buf
    stamp, record, gyro, accel, cov0 = stamp[:n], record[:n], gyro[:n], accel[:n], cov0[:n]
    if n > 1 and np.any(record[1:] < record[:-1]):
        order = np.argsort(record, kind="stable")  # the timestamp index: ties in rowid order
        stamp, record, gyro, accel, cov0 = stamp[order], record[order], gyro[order], accel[order], cov0[order]
    return stamp, record, gyro, accel, frame, cov0


def read_direct(source: Path, topic: str | None, *, imu_type: str, choose: Chooser) -> Direct | None:
    """Imu messages of a plain ROS 2 sqlite3 bag read from its files, or None (read it with rosbags).

    ``choose(source, topics, topic)`` is the reader's topic chooser; when it raises (no Imu topic,
    several, unknown), None is returned too, so rosbags' path reports the error as always.
    """
    if sys.byteorder != "little":
        return None
    try:
        found = storage_files(source)
        if found is None:
            return None
        files, topics = found
        topic = choose(source, topics, topic)
        parts = [r for f in files if (r := _file_rows(f, topic, imu_type)) is not None]
    except (_Unsupported, ReaderError, sqlite3.Error, OSError, ValueError):
        return None
    if not parts:
        return None
    if len(parts) == 1:
        stamp, record, gyro, accel, _, cov0 = parts[0]
    else:
        stamp = np.concatenate([p[0] for p in parts])
        record = np.concatenate([p[1] for p in parts])
        gyro = np.concatenate([p[2] for p in parts])
        accel = np.concatenate([p[3] for p in parts])
        cov0 = np.concatenate([p[5] for p in parts])
    return Direct(topic, stamp, record, gyro, accel, {p[4] for p in parts}, cov0)
