"""PX4 ULog (``.ulg``): the ``sensor_combined`` topic, converted from PX4's FRD body frame to FLU.

``sensor_combined`` holds ``timestamp`` (us, the gyro sample time), ``gyro_rad[0..2]`` (rad/s) and
``accelerometer_m_s2[0..2]`` (m/s^2, specific force) in the PX4 body frame x forward, y right,
z down (FRD). imunav's body frame is x forward, y left, z up (FLU), a rotation of pi about x, so
both vectors become ``(x, -y, -z)``; at rest and level the converted accelerometer reads about
+9.8 m/s^2 on z. The accelerometer sample time (``timestamp + accelerometer_timestamp_relative``)
differs from the gyro time by a fraction of a step and is not used.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav.errors import ReaderError
from imunav.readers.common import build_imu_log, row_namer, warn
from imunav.records import ImuLog

TOPIC: Final = "sensor_combined"
FRD_TO_FLU: Final = np.array([1.0, -1.0, -1.0])
_GYRO: Final = tuple(f"gyro_rad[{i}]" for i in range(3))
_ACCEL: Final = tuple(f"accelerometer_m_s2[{i}]" for i in range(3))


@kernel
def _walk_messages(buf: NDArray[np.uint8]) -> int:
    """Offset where the chain of ULog messages (u16 size, u8 type, payload) ends; > size if cut."""
    pos = 16  # file header: magic, version, timestamp
    n = buf.size
    while pos + 3 <= n:
        pos += 3 + (int(buf[pos]) | (int(buf[pos + 1]) << 8))
    return pos


class RunawayRead(Exception):  # noqa: N818 - a signal raised inside pyulog's loop, reworded by the caller
    """pyulog read far more than the file holds: it is looping on a corrupt file."""


class BoundedFile(io.RawIOBase):
    """A read-only file that stops a parser that re-reads the same bytes without end.

    pyulog recovers from a corrupt message by seeking back and stepping one byte; near the end of a
    file whose junk claims messages longer than what is left, that step goes back before where it
    started and the parser loops for ever (a ``ULog`` magic followed by a repeated byte is enough).
    Every read is counted: more than ``max_short_reads`` reads that hit the end of the file, or more
    bytes read than ``read_factor`` times the file size (+ 64 MiB), raise :class:`RunawayRead`.
    A sound log hits the end of the file once or twice and reads each byte about once.
    """

    def __init__(
        self, raw: io.BufferedReader, size: int, *, read_factor: int = 64, max_short_reads: int = 64
    ):
        super().__init__()
        self._raw = raw
        self._budget = read_factor * size + (64 << 20)
        self._short_left = max_short_reads

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._raw.seek(offset, whence)

    def tell(self) -> int:
        return self._raw.tell()

    def read(self, size: int | None = -1) -> bytes:
        data = self._raw.read(size)
        self._budget -= len(data)
        if size is not None and size > len(data) >= 0 and size > 0:
            self._short_left -= 1
        if self._budget < 0 or self._short_left < 0:
            raise RunawayRead
        return data

    def readinto(self, buffer: Any) -> int:
        data = self.read(len(buffer))
        buffer[: len(data)] = data
        return len(data)


def ends_mid_message(path: Path) -> bool:
    """True when the file stops inside a message: an interrupted write (pyulog drops it quietly)."""
    buf = np.fromfile(path, dtype=np.uint8)
    return bool(buf.size > 16 and _walk_messages(buf) != buf.size)


def read_ulog(path: str | Path, *, multi_id: int | None = None, on_duplicate: str = "error") -> ImuLog:
    """Read ``sensor_combined`` from a PX4 ULog, in imunav's body frame (FLU).

    Parameters
    ----------
    path : path-like
        The ``.ulg`` file.
    multi_id : int, optional
        Which ``sensor_combined`` instance, where the log has several (default: the only one).
    on_duplicate : {"error", "first", "mean"}
        Repeated time stamps with different readings (see :func:`imunav.readers.read`).

    Returns
    -------
    ImuLog
        ``t_s`` (n,) s (PX4 boot time), ``gyro_b_radps`` (n, 3) rad/s and ``accel_b_mps2`` (n, 3)
        m/s^2 in FLU: PX4's FRD ``(x, y, z)`` becomes ``(x, -y, -z)``, recorded in
        ``meta["frame_conversion"]``.

    Raises
    ------
    ReaderError
        Unreadable or corrupt log, no ``sensor_combined``, unknown ``multi_id``.
    """
    from pyulog import ULog

    source = Path(path)
    chatter = io.StringIO()  # pyulog prints its warnings; keep them for meta instead
    try:
        with source.open("rb") as fh, contextlib.redirect_stdout(chatter):  # closed even when pyulog fails
            ulog = ULog(BoundedFile(fh, os.fstat(fh.fileno()).st_size), [TOPIC])
    except RunawayRead as err:
        raise ReaderError(
            f"{source}: not a readable ULog (corrupt: the parser kept re-reading the same bytes, stopped)"
        ) from err
    except Exception as err:  # pyulog raises ULogException, TypeError, struct.error, ... on bad files
        raise ReaderError(f"{source}: not a readable ULog ({_short(err)})") from err
    instances = {d.multi_id: d for d in ulog.data_list if d.name == TOPIC}
    if not instances:
        raise ReaderError(f"{source}: no {TOPIC} topic in this ULog (is it a PX4 flight log?)")
    if multi_id is None:
        if len(instances) > 1:
            raise ReaderError(
                f"{source}: several {TOPIC} instances (multi_id {sorted(instances)}); "
                "choose one with multi_id"
            )
        multi_id = next(iter(instances))
    if multi_id not in instances:
        raise ReaderError(f"{source}: no {TOPIC} multi_id {multi_id}; available: {sorted(instances)}")
    data = instances[multi_id].data
    if missing := [f for f in ("timestamp", *_GYRO, *_ACCEL) if f not in data]:
        raise ReaderError(f"{source}: {TOPIC} lacks the fields {', '.join(missing)}")
    notes: list[str] = []
    if ends_mid_message(source):
        warn(f"{source}: the log ends inside a message (truncated); the partial message was dropped", notes)
    if ulog.file_corruption:
        warn(f"{source}: pyulog found a corrupt or truncated part and skipped it; the rest was read", notes)
    stamp_us = np.asarray(data["timestamp"], dtype=np.int64)
    gyro_frd = np.column_stack([np.asarray(data[f], dtype=np.float64) for f in _GYRO])
    accel_frd = np.column_stack([np.asarray(data[f], dtype=np.float64) for f in _ACCEL])
    meta: dict[str, Any] = {
        "source": str(source),
        "format": "ulog",
        "topic": TOPIC,
        "multi_id": multi_id,
        "frame_conversion": "PX4 FRD -> imunav FLU: (x, y, z) -> (x, -y, -z) for gyro and accel",
        "units": {"time": "us", "gyro": "rad/s", "accel": "m/s2"},
        "units_source": {"time": "ulog", "gyro": "ulog", "accel": "ulog"},
        "pyulog_messages": [line for line in chatter.getvalue().splitlines() if line.strip()][:20],
    }
    return build_imu_log(
        source,
        stamp_us / 1e6,
        gyro_frd * FRD_TO_FLU,
        accel_frd * FRD_TO_FLU,
        meta,
        names=("timestamp", *_GYRO, *_ACCEL),
        name_row=row_namer(None, "sample"),
        notes=notes,
        on_duplicate=on_duplicate,
    )


def _short(err: BaseException) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= 160 else text[:160] + "..."
