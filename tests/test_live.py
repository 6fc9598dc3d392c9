"""imunav live: real pymavlink senders on loopback; the poses equal run --causal of the same messages."""

from __future__ import annotations

import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from fastlogs import rest_motion_log
from helpers import CLI_CHILD, CLI_ENV
from imunav import navigate, read
from imunav.apps.live import LiveStats, parse_endpoint, run_live
from imunav.cli import main
from imunav.errors import SettingsError
from imunav.readers.truth import read_truth
from mavlogs import encoder, imu_packets


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def send(port: int, packets: list[bytes], rate_hz: float | None, tlog: Path | None = None) -> None:
    """Send with pymavlink's UDP link, one packet per 1/rate_hz s of wall clock; save what was sent."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1)
    sent = []
    t0 = time.monotonic()
    for k, pkt in enumerate(packets):
        if rate_hz is not None:
            delay = t0 + k / rate_hz - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        conn.write(pkt)
        sent.append((time.time(), pkt))
    conn.close()
    if tlog is not None:
        with tlog.open("wb") as fh:
            for wall, pkt in sent:
                fh.write(round(wall * 1e6).to_bytes(8, "big") + pkt)


def _live_in_thread(port: int, tmp_path: Path, duration_s: float) -> tuple[threading.Thread, list[LiveStats]]:
    ready = threading.Event()
    result: list[LiveStats] = []

    def target() -> None:
        result.append(
            run_live(
                f"udpin:127.0.0.1:{port}",
                output=tmp_path / "live.tum",
                tlog=tmp_path / "received.tlog",
                duration_s=duration_s,
                on_ready=ready.set,
            )
        )

    th = threading.Thread(target=target)
    th.start()
    assert ready.wait(30)
    return th, result


def _compare_with_causal_run(live_tum: Path, tlog: Path) -> float:
    got = read_truth(live_tum)
    ref = navigate(read(tlog), "kf-zvc", causal=True)
    assert len(got) == len(ref)  # every pose, from the start of the static period on
    np.testing.assert_array_equal(got.t_s, ref.t_s)
    return float(np.max(np.abs(got.pos_w_m - ref.pos_w_m)))


def test_short_stream_equals_run_causal(tmp_path: Path) -> None:
    log = rest_motion_log(1000, 200.0, seed=2, rest_s=1.0)  # 5 s in real time
    packets, _ = imu_packets(log)
    port = _free_port()
    th, result = _live_in_thread(port, tmp_path, duration_s=6.5)
    send(port, packets, 200.0, tmp_path / "sent.tlog")
    th.join(120)  # (a cold numba cache compiles the navigator's kernels first)
    assert not th.is_alive(), "the live run did not end"
    assert result, "the live run returned nothing"
    stats = result[0]
    assert (stats.imu_samples, stats.lost, stats.bad, stats.message) == (1000, 0, 0, "HIGHRES_IMU")
    # the same numbers as the causal batch run: the streaming kernel is the batch kernel (~1e-12)
    assert _compare_with_causal_run(tmp_path / "live.tum", tmp_path / "sent.tlog") <= 1e-9
    assert (tmp_path / "received.tlog").read_bytes().count(b"\xfd") >= 1000


def test_lost_bad_and_repeated_packets_are_counted(tmp_path: Path) -> None:
    log = rest_motion_log(600, 200.0, seed=3)
    packets, _ = imu_packets(log)
    dropped = {100, 101, 102, 350, 599 - 1}
    corrupt = bytearray(packets[200])
    corrupt[20] ^= 0xFF  # a payload byte: the checksum fails
    packets[200] = bytes(corrupt)
    mav = encoder()
    mav.seq = 400 % 256  # type: ignore[attr-defined]
    nan = float("nan")
    packets[400] = bytes(
        mav.highres_imu_encode(  # type: ignore[attr-defined]
            7_000_000, nan, 0.0, -9.8, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1013.0, 0.0, 0.0, 25.0, 0x3F, 0
        ).pack(mav)
    )
    stream = [p for k, p in enumerate(packets) if k not in dropped]
    stream.insert(300, stream[299])  # one packet arrives twice
    port = _free_port()
    th, result = _live_in_thread(port, tmp_path, duration_s=3.0)
    send(port, stream, 2000.0)
    th.join(120)
    assert not th.is_alive(), "the live run did not end"
    assert result, "the live run returned nothing"
    stats = result[0]
    assert (stats.lost, stats.bad, stats.out_of_order) == (len(dropped), 2, 1)
    assert stats.imu_samples == 600 - len(dropped) - 2


def test_bad_endpoints() -> None:
    assert parse_endpoint("udpin:127.0.0.1:14550") == ("127.0.0.1", 14550)
    for bad in ("tcp:127.0.0.1:5760", "udpin:127.0.0.1", "127.0.0.1:14550"):
        with pytest.raises(SettingsError, match="udpin:HOST:PORT"):
            parse_endpoint(bad)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        assert main(["live", "--mavlink", f"udpin:127.0.0.1:{port}", "--duration", "1"]) == 2
    assert main(["live", "--mavlink", "udpin:127.0.0.1:x", "--duration", "1"]) == 2


def test_sixty_seconds_at_200_hz_in_real_time(tmp_path: Path) -> None:
    """The issue's acceptance: 60 s of 200 Hz HIGHRES_IMU on loopback, Ctrl-C, <= 1 mm, none lost."""
    log = rest_motion_log(12_000, 200.0, seed=7, rest_s=3.0)
    packets, _ = imu_packets(log)
    port = _free_port()
    args = ["live", "--mavlink", f"udpin:127.0.0.1:{port}", "-o", str(tmp_path / "live.tum")]
    pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE, "text": True}
    proc = subprocess.Popen([*CLI_CHILD, *args], env=CLI_ENV, **pipes)
    assert proc.stdout is not None
    assert proc.stdout.readline().startswith("listening")
    send(port, packets, 200.0, tmp_path / "sent.tlog")
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert "12000 IMU samples (HIGHRES_IMU)" in out
    assert "lost 0 (sequence gaps), 0 bad, 0 out of order" in out
    assert "wrote      12000 poses" in out
    assert _compare_with_causal_run(tmp_path / "live.tum", tmp_path / "sent.tlog") <= 1e-3  # the 1 mm
    assert "Hz" in err  # the status line was shown
