"""``imunav live``: the streaming Navigator on the IMU messages of a live MAVLink stream.

A receiver thread reads the UDP datagrams as they arrive (so that nothing is dropped while the
navigator calibrates or loads its kernels) into a queue; the main thread splits them into
MAVLink packets, takes the IMU readings exactly as the ``.tlog`` reader does
(:mod:`imunav.readers.mavlink`: same messages, same FRD -> FLU conversion, same time line from
the messages' own stamps) and feeds them to :class:`~imunav.Navigator` one by one. Poses are
appended to a TUM file as they come (the samples of the static period once it is known), so
the file equals ``imunav run --causal`` of the same messages saved as a tlog (``--tlog`` saves
them). Lost messages are counted from the gaps in the MAVLink sequence numbers.
"""

from __future__ import annotations

import contextlib
import queue
import socket
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from imunav.errors import SettingsError
from imunav.readers.mavlink import IMU_MESSAGES, StampClock, TlogWriter, imu_sample, is_imu_msgid, packets

#: Receive buffer asked of the kernel (it may grant less): ~1 min of 200 Hz IMU packets.
RCVBUF_BYTES = 8 * 1024 * 1024


def parse_endpoint(text: str) -> tuple[str, int]:
    """``udpin:HOST:PORT`` (or ``udp:HOST:PORT``) -> ``(host, port)``; SettingsError otherwise."""
    kind, _, rest = text.partition(":")
    host, _, port = rest.rpartition(":")
    if kind not in ("udpin", "udp") or not host or not port.isdigit():
        raise SettingsError(f"--mavlink expects udpin:HOST:PORT (e.g. udpin:127.0.0.1:14550), got {text!r}")
    return host, int(port)


@dataclass
class LiveStats:
    """What arrived: packets, IMU samples navigated, losses by sequence gaps, bad packets."""

    datagrams: int = 0
    packets: int = 0
    imu_samples: int = 0
    lost: int = 0
    bad: int = 0
    out_of_order: int = 0
    other_imus: int = 0
    poses_written: int = 0
    message: str = ""
    last_t_s: float = float("nan")
    last_rest_t_s: float = float("nan")
    stationary: bool = False
    pos_w_m: tuple[float, float, float] = (float("nan"),) * 3
    calibrated: bool = False
    _seq: dict[tuple[int, int], int] = field(default_factory=dict)
    _arrivals: deque[float] = field(default_factory=deque)

    def count_seq(self, packet: bytes) -> None:
        """Count the packets missing between this one and the last of the same sender."""
        if packet[0] == 0xFD:
            seq, key = packet[4], (packet[5], packet[6])
        else:
            seq, key = packet[2], (packet[3], packet[4])
        prev = self._seq.get(key)
        if prev == seq:
            return  # the same packet again (a link that repeats): nothing lost
        if prev is not None:
            self.lost += (seq - prev - 1) % 256
        self._seq[key] = seq

    def rate_hz(self, now: float) -> float:
        """IMU samples per second over the last second."""
        while self._arrivals and self._arrivals[0] < now - 1.0:
            self._arrivals.popleft()
        return float(len(self._arrivals))

    def line(self, now: float) -> str:
        """The one-line status."""
        x, y, z = self.pos_w_m
        if not self.imu_samples:
            return f"waiting for IMU messages ({self.packets} other packets so far)"
        if not self.calibrated:
            where = "calibrating (keep still)"
        else:
            rest = "at rest" if self.stationary else "moving"
            since = self.last_t_s - self.last_rest_t_s
            where = f"pos ({x:+.3f}, {y:+.3f}, {z:+.3f}) m, {rest}, last rest update {since:.1f} s ago"
        counts = f"{self.imu_samples} samples, {self.lost} lost"
        return f"{self.rate_hz(now):5.0f} Hz  {counts}  t={self.last_t_s:.2f} s  {where}"


class _Receiver(threading.Thread):
    """Reads datagrams into a queue until stopped (the main thread may be busy for a while)."""

    def __init__(self, sock: socket.socket) -> None:
        super().__init__(daemon=True, name="imunav-live-rx")
        self.sock = sock
        self.inbox: queue.SimpleQueue[tuple[float, bytes]] = queue.SimpleQueue()
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            self.inbox.put((time.time(), data))


@contextlib.contextmanager
def _listen(host: str, port: int) -> Iterator[_Receiver]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RCVBUF_BYTES)
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise SettingsError(f"--mavlink udpin:{host}:{port}: cannot listen ({err.strerror or err})") from err
    sock.settimeout(0.1)
    rx = _Receiver(sock)
    rx.start()
    try:
        yield rx
    finally:
        rx.stop.set()
        rx.join(1.0)
        sock.close()


class _TumAppender:
    """TUM lines ``t x y z qx qy qz qw`` (repr floats, as :func:`imunav.write` writes them)."""

    def __init__(self, path: Path | None) -> None:
        self.fh: TextIO | None = path.open("w", encoding="utf-8") if path is not None else None
        self.last_flush = time.monotonic()

    def add(self, t_s: Any, pos_w_m: Any, euler_rad: Any) -> int:
        from imunav.frames import euler_to_quat_wxyz

        if self.fh is None:
            return len(np.atleast_1d(t_s))
        quat = euler_to_quat_wxyz(np.atleast_2d(euler_rad))
        table = np.column_stack([np.atleast_1d(t_s), np.atleast_2d(pos_w_m), quat[:, 1:4], quat[:, 0]])
        self.fh.write("".join(" ".join(map(repr, row)) + "\n" for row in table.tolist()))
        if time.monotonic() - self.last_flush > 0.5:
            self.fh.flush()
            self.last_flush = time.monotonic()
        return len(table)

    def close(self) -> None:
        if self.fh is not None:
            self.fh.close()


class _Session:
    """Packets -> IMU samples -> navigator -> poses, with the stats."""

    def __init__(self, nav: Any, imu_id: int | None, tum: _TumAppender, tlog: TlogWriter | None) -> None:
        from imunav.readers.mavlink import mavlink_parser

        self.nav, self.imu_id, self.tum, self.tlog = nav, imu_id, tum, tlog
        self.mav = mavlink_parser()
        self.stats = LiveStats()
        self.clock: StampClock | None = None
        self.start_s = -np.inf

    def datagram(self, wall: float, data: bytes) -> None:
        self.stats.datagrams += 1
        for msgid, pkt in packets(data):
            self.stats.packets += 1
            if self.tlog is not None:
                self.tlog.write(pkt, wall)
            self.stats.count_seq(pkt)
            if is_imu_msgid(msgid):
                self._imu(wall, pkt)

    def _imu(self, wall: float, pkt: bytes) -> None:
        try:
            sample = imu_sample(self.mav.decode(bytearray(pkt)))
        except Exception:  # pymavlink's MAVError: bad checksum or length
            self.stats.bad += 1
            return
        if sample is None:
            return
        st = self.stats
        if self.clock is None and (self.imu_id is None or sample.imu_id == self.imu_id):
            self.imu_id, st.message = sample.imu_id, sample.name
            _p, _f, per_s, wrap, _g, _a = IMU_MESSAGES[sample.name]
            self.clock = StampClock(per_s, wrap)
        if self.clock is None or sample.name != st.message or sample.imu_id != self.imu_id:
            st.other_imus += 1
            return
        gyro, accel = np.array(sample.gyro_b_radps), np.array(sample.accel_b_mps2)
        if not (np.isfinite(gyro).all() and np.isfinite(accel).all()):
            st.bad += 1  # a NaN reading (the tlog reader refuses the whole log for it) is skipped here
            return
        t = self.clock.seconds(sample.stamp, wall)
        if not t > st.last_t_s and st.imu_samples:
            st.out_of_order += 1  # a repeated or late packet: the navigator needs increasing time
            return
        state = self.nav.update(t, gyro, accel)
        st.imu_samples += 1
        st.last_t_s = t
        st._arrivals.append(time.monotonic())
        if not state.calibrated:
            return
        if not st.calibrated:  # calibration just ended: the static period's poses first
            st.calibrated = True
            self.start_s = self.nav.calibration.start_s
            back = self.nav.backfill()
            keep = back.t_s >= self.start_s  # navigate() starts at the static period, so do we
            st.poses_written += self.tum.add(back.t_s[keep], back.pos_w_m[keep], back.euler_rad[keep])
            rest = back.t_s[keep & back.stationary]
            if rest.size:
                st.last_rest_t_s = float(rest[-1])
        st.poses_written += self.tum.add(state.t_s, state.pos_w_m, state.euler_rad)
        st.stationary = bool(state.stationary)
        if state.stationary:
            st.last_rest_t_s = t
        st.pos_w_m = tuple(float(v) for v in state.pos_w_m)  # type: ignore[assignment]


def run_live(
    endpoint: str,
    *,
    output: str | Path | None = None,
    duration_s: float | None = None,
    method: str = "kf-zvc",
    preset: str = "quad",
    imu_id: int | None = None,
    tlog: str | Path | None = None,
    status: TextIO | None = None,
    status_every_s: float = 0.2,
    on_ready: Callable[[], None] | None = None,
) -> LiveStats:
    """Navigate the IMU messages arriving at ``endpoint`` until ``duration_s`` or Ctrl-C.

    Parameters
    ----------
    endpoint : str
        ``udpin:HOST:PORT`` to listen on.
    output : path-like, optional
        TUM file the poses are appended to as they are computed.
    duration_s : float, optional
        Stop after this many seconds of listening (default: until Ctrl-C).
    method, preset : str
        A streaming method (``kf-zvc``, ``kf``, ``eskf``) and the settings preset.
    imu_id : int, optional
        Which IMU (as ``read(..., imu_id=)``); default the first one heard.
    tlog : path-like, optional
        Save every packet received as a ``.tlog`` (what ``imunav run --causal`` can replay).
    status : text stream, optional
        Where the live status line goes (redrawn in place on a terminal, one line a second otherwise).
    on_ready : callable, optional
        Called once the socket listens.

    Returns
    -------
    LiveStats
        Counts (samples, lost, bad, out of order) and the last estimate.
    """
    from imunav.presets import get_preset
    from imunav.streaming import Navigator

    host, port = parse_endpoint(endpoint)
    nav = Navigator(method, settings=get_preset(preset))
    tum = _TumAppender(Path(output) if output is not None else None)
    writer = TlogWriter(tlog) if tlog is not None else None
    session = _Session(nav, imu_id, tum, writer)
    tty = status is not None and status.isatty()
    every = status_every_s if tty else max(status_every_s, 1.0)
    try:
        with _listen(host, port) as rx:
            if on_ready is not None:
                on_ready()
            t_end = time.monotonic() + duration_s if duration_s is not None else np.inf
            next_status = time.monotonic() + every
            try:
                while (now := time.monotonic()) < t_end:
                    with contextlib.suppress(queue.Empty):
                        session.datagram(*rx.inbox.get(timeout=0.05))
                    if status is not None and now >= next_status:
                        status.write(("\r" if tty else "") + session.stats.line(now) + ("" if tty else "\n"))
                        status.flush()
                        next_status = now + every
            except KeyboardInterrupt:
                pass  # Ctrl-C ends the session cleanly
            rx.stop.set()
            rx.join(1.0)
            while True:  # what was received before the end is navigated too
                try:
                    session.datagram(*rx.inbox.get_nowait())
                except queue.Empty:
                    break
    finally:
        tum.close()
        if writer is not None:
            writer.close()
    if status is not None and tty:
        status.write("\n")
    return session.stats
