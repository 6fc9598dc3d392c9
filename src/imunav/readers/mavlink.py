"""MAVLink telemetry logs (``.tlog``) and the IMU messages of a live MAVLink stream.

A ``.tlog`` (what QGroundControl, MAVProxy and Mission Planner record) is a chain of records:
an 8-byte big-endian wall-clock stamp (us since 1970, the ground station's clock) followed by
one MAVLink 1 or 2 packet. Packets are decoded with ``pymavlink`` (the ``common`` dialect, v2
parser, which reads v1 packets too); only the IMU messages are decoded, the others are skipped
by their length.

IMU messages, by preference (the first one the log has for the chosen IMU wins)
------------------------------------------------------------------------------
``HIGHRES_IMU``               ``xgyro..`` rad/s, ``xacc..`` m/s^2, ``time_usec``; IMU = its ``id`` field
``SCALED_IMU`` / ``2`` / ``3``  mrad/s and mG (1 mG = 9.80665e-3 m/s^2), ``time_boot_ms``; IMU 0 / 1 / 2
``RAW_IMU``                   mrad/s and mG as PX4 and ArduPilot fill it, ``time_usec``; IMU = ``id``

Both vectors are in the vehicle's FRD body frame (x forward, y right, z down) and become
imunav's FLU frame as for ULogs: ``(x, y, z) -> (x, -y, -z)``.

Time is the message's own stamp, not the log's wall clock (which is when the ground station got
the packet, with the link's jitter). ``time_boot_ms`` (uint32) wraps after 49.7 days: a step back
by more than half the range is a wrap and is unwrapped. Any other step back is a reset (the
vehicle rebooted): the samples after it continue the time line after a gap as long as the wall
clock says passed (at least the last step), and the reset is warned about and listed in
``meta["time_resets"]``.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO, Final

import numpy as np

from imunav.errors import ReaderError
from imunav.readers.common import build_imu_log, row_namer, warn
from imunav.records import ImuLog

FRD_TO_FLU: Final = np.array([1.0, -1.0, -1.0])
MILLI_G_MPS2: Final = 9.80665e-3
MILLI_RAD: Final = 1e-3
#: name -> (preference, stamp field, stamp counts per s, wrap of the raw stamp, gyro scale, accel scale)
IMU_MESSAGES: Final[dict[str, tuple[int, str, int, int | None, float, float]]] = {
    "HIGHRES_IMU": (0, "time_usec", 1_000_000, None, 1.0, 1.0),
    "SCALED_IMU": (1, "time_boot_ms", 1000, 2**32, MILLI_RAD, MILLI_G_MPS2),
    "SCALED_IMU2": (1, "time_boot_ms", 1000, 2**32, MILLI_RAD, MILLI_G_MPS2),
    "SCALED_IMU3": (1, "time_boot_ms", 1000, 2**32, MILLI_RAD, MILLI_G_MPS2),
    "RAW_IMU": (2, "time_usec", 1_000_000, None, MILLI_RAD, MILLI_G_MPS2),
}
_IMU_IDS: Final = {
    105: "HIGHRES_IMU",
    26: "SCALED_IMU",
    116: "SCALED_IMU2",
    129: "SCALED_IMU3",
    27: "RAW_IMU",
}
_FIXED_INSTANCE: Final = {"SCALED_IMU": 0, "SCALED_IMU2": 1, "SCALED_IMU3": 2}
_V1, _V2 = 0xFE, 0xFD
_STAMP: Final = struct.Struct(">Q")


def mavlink_parser() -> Any:
    """A pymavlink v2 ``common`` parser (reads MAVLink 1 and 2 packets), robust to bad bytes."""
    from pymavlink.dialects.v20 import common

    mav = common.MAVLink(None)
    mav.robust_parsing = True
    return mav


@dataclass(frozen=True)
class ImuSample:
    """One IMU reading of a MAVLink message, in imunav's body frame (FLU) and SI units."""

    name: str
    imu_id: int
    stamp: int
    gyro_b_radps: tuple[float, float, float]
    accel_b_mps2: tuple[float, float, float]


def imu_sample(msg: Any) -> ImuSample | None:
    """The IMU reading of a decoded pymavlink message (None for any other message)."""
    name = msg.get_type()
    spec = IMU_MESSAGES.get(name)
    if spec is None:
        return None
    _pref, stamp_field, _unit, _wrap, g_scale, a_scale = spec
    imu_id = _FIXED_INSTANCE.get(name, getattr(msg, "id", 0) or 0)
    gyro = (g_scale * msg.xgyro, -g_scale * msg.ygyro, -g_scale * msg.zgyro)  # FRD -> FLU
    accel = (a_scale * msg.xacc, -a_scale * msg.yacc, -a_scale * msg.zacc)
    return ImuSample(name, int(imu_id), int(getattr(msg, stamp_field)), gyro, accel)


@dataclass
class StampClock:
    """Raw message stamps -> seconds on one increasing time line (wraps unwrapped, resets bridged).

    Parameters
    ----------
    per_s : int
        Raw counts per second (1e6 for ``time_usec``, 1000 for ``time_boot_ms``); times are
        ``raw / per_s`` (a division, so a stamp reads as the same double as its decimal in a csv).
    wrap : int, optional
        Range of the raw field (2**32 for ``time_boot_ms``); None when it does not wrap.
    """

    per_s: int
    wrap: int | None = None
    resets: list[tuple[float, int, int]] = field(default_factory=list)
    _wraps: int = 0
    _offset_s: float = 0.0
    _prev_raw: int | None = None
    _prev_t: float = 0.0
    _prev_wall: float = 0.0
    _last_step: float = 0.0

    def seconds(self, raw: int, wall_s: float) -> float:
        """Time of a message with stamp ``raw`` that arrived (or was logged) at ``wall_s``."""
        unwrapped = raw + self._wraps * (self.wrap or 0)
        prev = self._prev_raw
        if prev is not None and unwrapped < prev:
            if self.wrap is not None and prev - unwrapped > self.wrap // 2:
                self._wraps += 1
                unwrapped += self.wrap
            else:  # the vehicle's clock restarted: continue after the gap the wall clock saw
                gap = max(wall_s - self._prev_wall, self._last_step)
                self._offset_s = self._prev_t + gap - unwrapped / self.per_s
                self.resets.append((self._prev_t, prev, raw))
        t = unwrapped / self.per_s + self._offset_s
        if prev is not None and t > self._prev_t:
            self._last_step = t - self._prev_t
        self._prev_raw, self._prev_t, self._prev_wall = unwrapped, t, wall_s
        return t


@dataclass
class _Scan:
    """IMU messages of a tlog and what was wrong with the rest."""

    samples: list[tuple[float, Any]] = field(default_factory=list)  # (wall s, decoded message)
    records: int = 0
    skipped_bytes: int = 0
    bad_crc: int = 0
    truncated: bool = False
    systems: set[int] = field(default_factory=set)


def _packet_size(data: bytes, p: int) -> tuple[int, int, int] | None:
    """(size, msgid, sysid) of the packet starting at ``p``, None when no packet starts there."""
    n = len(data)
    magic = data[p]
    if magic == _V2 and p + 10 <= n:
        size = 12 + data[p + 1] + (13 if data[p + 2] & 1 else 0)
        return size, data[p + 7] | (data[p + 8] << 8) | (data[p + 9] << 16), data[p + 5]
    if magic == _V1 and p + 6 <= n:
        return 8 + data[p + 1], data[p + 5], data[p + 3]
    return None


def _next_start(data: bytes, p: int) -> int:
    """The first record start after ``p``: 8 stamp bytes before a MAVLink magic byte (or len(data))."""
    s = p + 9
    while True:
        hits = [q for q in (data.find(b"\xfd", s), data.find(b"\xfe", s)) if q >= 0]
        if not hits:
            return len(data)
        q = min(hits)
        if q - 8 > p:
            return q - 8
        s = q + 1


def scan_tlog(data: bytes) -> _Scan:
    """Walk the records of a tlog; decode the IMU messages (checksum checked), skip the others."""
    mav = mavlink_parser()
    scan = _Scan()
    p, n = 0, len(data)
    while p < n:
        if p + 9 > n:
            scan.truncated = True
            break
        head = _packet_size(data, p + 8)
        if head is None:
            q = _next_start(data, p)
            scan.skipped_bytes += q - p
            p = q
            continue
        size, msgid, sysid = head
        end = p + 8 + size
        if end > n:
            scan.truncated = True
            break
        scan.records += 1
        if msgid in _IMU_IDS:
            try:
                msg = mav.decode(bytearray(data[p + 8 : end]))
            except Exception:  # pymavlink raises MAVError (bad checksum, bad length), struct.error
                scan.bad_crc += 1
            else:
                scan.samples.append((_STAMP.unpack_from(data, p)[0] * 1e-6, msg))
                scan.systems.add(sysid)
        p = end
    return scan


def _choose(
    source: Path, found: dict[tuple[int, str], int], imu_id: int | None
) -> tuple[int, str, list[int]]:
    ids = sorted({i for i, _ in found})
    if imu_id is None:
        imu_id = ids[0]
    elif imu_id not in ids:
        raise ReaderError(f"{source}: no IMU with id {imu_id}; available: {ids}")
    names = sorted((IMU_MESSAGES[nm][0], nm) for i, nm in found if i == imu_id)
    return imu_id, names[0][1], ids


def read_tlog(path: str | Path, *, imu_id: int | None = None, on_duplicate: str = "error") -> ImuLog:
    """Read the IMU messages of a MAVLink telemetry log, in imunav's body frame (FLU).

    Parameters
    ----------
    path : path-like
        The ``.tlog`` file.
    on_duplicate : {"error", "first", "mean"}
        Samples repeating a time stamp with different readings (see :func:`imunav.readers.read`).
    imu_id : int, optional
        Which IMU (``HIGHRES_IMU.id``, ``RAW_IMU.id``, ``SCALED_IMU``/``2``/``3`` = 0/1/2);
        default: the lowest id in the log (``meta["imu_ids"]`` lists them).

    Returns
    -------
    ImuLog
        ``t_s`` (n,) s from the messages' own stamps (unwrapped, resets bridged),
        ``gyro_b_radps`` (n, 3) rad/s and ``accel_b_mps2`` (n, 3) m/s^2 in FLU.

    Raises
    ------
    ReaderError
        Unreadable file, no IMU message, unknown ``imu_id``.
    """
    source = Path(path)
    try:
        data = source.read_bytes()
    except OSError as err:
        raise ReaderError(f"{source}: cannot read ({err.strerror or err})") from err
    if not data:
        raise ReaderError(f"{source}: file is empty")
    scan = scan_tlog(data)
    picked = [(wall, s) for wall, msg in scan.samples if (s := imu_sample(msg)) is not None]
    if not picked:
        what = f"{scan.records} MAVLink messages" if scan.records else "no MAVLink message"
        raise ReaderError(
            f"{source}: no HIGHRES_IMU, SCALED_IMU or RAW_IMU message ({what}; "
            "is it a MAVLink telemetry log?)"
        )
    found: dict[tuple[int, str], int] = {}
    for _, s in picked:
        found[s.imu_id, s.name] = found.get((s.imu_id, s.name), 0) + 1
    chosen_id, name, ids = _choose(source, found, imu_id)
    _pref, stamp_field, per_s, wrap, _g, _a = IMU_MESSAGES[name]
    clock = StampClock(per_s, wrap)
    rows = [(wall, s) for wall, s in picked if s.name == name and s.imu_id == chosen_id]
    t = np.array([clock.seconds(s.stamp, wall) for wall, s in rows])
    gyro = np.array([s.gyro_b_radps for _, s in rows], dtype=np.float64)
    accel = np.array([s.accel_b_mps2 for _, s in rows], dtype=np.float64)
    notes: list[str] = []
    _scan_warnings(source, scan, notes)
    for t_before, raw_before, raw_after in clock.resets:
        warn(
            f"{source}: {name}.{stamp_field} went back from {raw_before} to {raw_after} after "
            f"t={t_before:.3f} s (a reset); the samples after it continue after the logged wall-clock gap",
            notes,
        )
    meta: dict[str, Any] = {
        "source": str(source),
        "format": "mavlink",
        "message": name,
        "imu_id": chosen_id,
        "imu_ids": ids,
        "messages_found": {f"{nm}[{i}]": k for (i, nm), k in sorted(found.items())},
        "time_resets": [list(r) for r in clock.resets],
        "frame_conversion": "MAVLink FRD -> imunav FLU: (x, y, z) -> (x, -y, -z) for gyro and accel",
        "units": {"time": "us" if per_s == 1_000_000 else "ms", "gyro": "rad/s", "accel": "m/s2"},
        "units_source": {"time": name, "gyro": name, "accel": name},
    }
    return build_imu_log(
        source,
        t,
        gyro,
        accel,
        meta,
        names=(stamp_field, "xgyro", "ygyro", "zgyro", "xacc", "yacc", "zacc"),
        name_row=row_namer(None, f"{name} message"),
        notes=notes,
        check_units=False,
        on_duplicate=on_duplicate,
    )


def _scan_warnings(source: Path, scan: _Scan, notes: list[str]) -> None:
    if scan.truncated:
        warn(f"{source}: the log ends inside a record (truncated); the partial record was dropped", notes)
    if scan.skipped_bytes:
        warn(
            f"{source}: skipped {scan.skipped_bytes} byte(s) that are not MAVLink records (corrupt part)",
            notes,
        )
    if scan.bad_crc:
        warn(f"{source}: dropped {scan.bad_crc} IMU message(s) with a bad checksum or length", notes)
    if len(scan.systems) > 1:
        warn(f"{source}: IMU messages from several systems {sorted(scan.systems)}; all were read", notes)


class TlogWriter:
    """Append MAVLink packets to a ``.tlog`` (8-byte big-endian wall-clock us, then the packet)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fh: BinaryIO = self.path.open("wb")

    def write(self, packet: bytes, wall_s: float) -> None:
        """One record: the packet as received or sent, stamped ``wall_s`` (s since 1970)."""
        self._fh.write(_STAMP.pack(round(wall_s * 1e6)))
        self._fh.write(packet)

    def close(self) -> None:
        """Flush and close the file."""
        self._fh.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def packets(data: bytes) -> Iterator[tuple[int, bytes]]:
    """Split a datagram (or any byte run) into MAVLink packets: ``(msgid, packet bytes)``.

    Bytes that do not start a packet are skipped up to the next magic byte; a packet cut at the
    end is dropped (a UDP datagram holds whole packets).
    """
    p, n = 0, len(data)
    while p < n:
        head = _packet_size(data, p)
        if head is None:
            hits = [q for q in (data.find(b"\xfd", p + 1), data.find(b"\xfe", p + 1)) if q >= 0]
            if not hits:
                return
            p = min(hits)
            continue
        size, msgid, _sysid = head
        if p + size > n:
            return
        yield msgid, data[p : p + size]
        p += size


def is_imu_msgid(msgid: int) -> bool:
    """True for the message ids this reader takes IMU readings from."""
    return msgid in _IMU_IDS
