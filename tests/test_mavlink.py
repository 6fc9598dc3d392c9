"""MAVLink telemetry logs: tlogs written with pymavlink read as the same samples as a csv of them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pymavlink")

from fastlogs import rest_motion_log
from imunav import navigate, read
from imunav.cli import main
from imunav.errors import ImuNavWarning, ReaderError, SettingsError
from mavlogs import MG, float32_log, heartbeat, imu_packets, write_tlog


def _log(n: int = 3000, rate_hz: float = 200.0, seed: int = 3) -> object:
    return float32_log(rest_motion_log(n, rate_hz, seed=seed))


def _write_csv(log: object, path: Path) -> Path:
    rows = np.column_stack([log.t_s, log.gyro_b_radps, log.accel_b_mps2])  # type: ignore[attr-defined]
    lines = ["t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s^2],ay [m/s^2],az [m/s^2]"]
    lines += [",".join(repr(float(v)) for v in row) for row in rows]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def test_tlog_and_csv_of_the_same_samples_give_identical_trajectories(tmp_path: Path) -> None:
    log = _log()
    packets, _ = imu_packets(log, t0_us=0)
    mixed = [p for k, p in enumerate(packets) for p in ((heartbeat(), p) if k % 50 == 0 else (p,))]
    tlog = read(write_tlog(tmp_path / "flight.tlog", mixed))
    csv = read(_write_csv(log, tmp_path / "flight.csv"))
    assert tlog.meta["format"] == "mavlink"
    assert tlog.meta["message"] == "HIGHRES_IMU"
    np.testing.assert_array_equal(tlog.t_s, csv.t_s)
    np.testing.assert_array_equal(tlog.gyro_b_radps, csv.gyro_b_radps)
    np.testing.assert_array_equal(tlog.accel_b_mps2, csv.accel_b_mps2)
    a, b = navigate(tlog), navigate(csv)
    # the bound, 1 um; the inputs are bit-equal, so the trajectories are too
    assert np.max(np.abs(a.pos_w_m - b.pos_w_m)) <= 1e-6
    assert np.max(np.abs(a.pos_w_m)) > 0.01  # it moved: the comparison is not between two zeros


def test_pymavlink_reads_the_same_messages(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The tlog format (stamp + packet) as pymavlink's own reader sees it: same values, FRD."""
    monkeypatch.setenv("MAVLINK20", "1")
    from pymavlink import mavutil

    log = _log(400)
    path = write_tlog(tmp_path / "f.tlog", imu_packets(log)[0])
    conn = mavutil.mavlink_connection(str(path), dialect="common")
    ref = []
    while (m := conn.recv_match(type="HIGHRES_IMU")) is not None:
        ref.append((m.time_usec, m.xgyro, m.ygyro, m.zgyro, m.xacc, m.yacc, m.zacc))
    conn.close()
    got = read(path)
    ref_a = np.array(ref, dtype=np.float64)
    assert ref_a.shape == (400, 7)
    np.testing.assert_array_equal(got.t_s, ref_a[:, 0] / 1e6)
    np.testing.assert_array_equal(got.gyro_b_radps, ref_a[:, 1:4] * [1, -1, -1])  # FRD -> FLU
    np.testing.assert_array_equal(got.accel_b_mps2, ref_a[:, 4:7] * [1, -1, -1])


@pytest.mark.parametrize("kind", ["SCALED_IMU", "RAW_IMU"])
def test_scaled_and_raw_imu_are_milli_g_and_milli_rad(tmp_path: Path, kind: str) -> None:
    log = _log(600)
    got = read(write_tlog(tmp_path / "f.tlog", imu_packets(log, kind)[0]))
    assert got.meta["message"] == kind
    # integers in mG / mrad/s: quantisation half a count, 0.5 mG = 4.9e-3 m/s^2, 0.5e-3 rad/s
    np.testing.assert_allclose(got.accel_b_mps2, log.accel_b_mps2, rtol=0, atol=0.5 * MG + 1e-12)
    np.testing.assert_allclose(got.gyro_b_radps, log.gyro_b_radps, rtol=0, atol=0.5e-3 + 1e-12)
    assert np.mean(got.accel_b_mps2[:, 2]) == pytest.approx(9.81, abs=0.05)  # +g up in FLU


def test_highres_preferred_and_imu_id_selects(tmp_path: Path) -> None:
    log = _log(500)
    other = float32_log(rest_motion_log(500, 200.0, seed=9))
    p0, _ = imu_packets(log, imu_id=0)
    p1, _ = imu_packets(other, imu_id=1)
    scaled, _ = imu_packets(log, "SCALED_IMU")
    path = write_tlog(tmp_path / "f.tlog", [p for trio in zip(scaled, p0, p1, strict=True) for p in trio])
    first = read(path)
    assert (first.meta["message"], first.meta["imu_id"], first.meta["imu_ids"]) == ("HIGHRES_IMU", 0, [0, 1])
    np.testing.assert_array_equal(first.gyro_b_radps, log.gyro_b_radps)
    second = read(path, imu_id=1)
    np.testing.assert_array_equal(second.gyro_b_radps, other.gyro_b_radps)
    with pytest.raises(ReaderError, match=r"no IMU with id 4; available: \[0, 1\]"):
        read(path, imu_id=4)
    with pytest.raises(SettingsError, match="imu_id=1 applies to MAVLink logs only"):
        read(_write_csv(log, tmp_path / "f.csv"), imu_id=1)


def test_time_boot_ms_wrap_is_unwrapped(tmp_path: Path) -> None:
    log = _log(800)
    # start 1 s before the uint32 ms field wraps (49.7 days after boot)
    packets, raw = imu_packets(log, "SCALED_IMU", t0_us=(2**32 - 1000) * 1000)
    assert raw.min() < 1000 < raw.max()  # the field did wrap inside the log
    got = read(write_tlog(tmp_path / "f.tlog", packets))
    assert np.all(np.diff(got.t_s) > 0)
    since_start_ms = (raw - raw[0]) % 2**32  # what the stamps say once unwrapped
    np.testing.assert_allclose(got.t_s - got.t_s[0], since_start_ms / 1e3, rtol=0, atol=1e-6)
    assert got.meta["time_resets"] == []


def test_time_reset_continues_after_the_wall_clock_gap(tmp_path: Path) -> None:
    log = _log(800)
    a, _ = imu_packets(log.slice(0, 400), t0_us=900_000_000)
    b, _ = imu_packets(log.slice(0, 400), t0_us=1_000)  # rebooted: boot time starts again
    path = tmp_path / "f.tlog"
    write_tlog(path, a + b)  # wall clock at 200 Hz throughout: a 5 ms step across the reset
    with pytest.warns(ImuNavWarning, match="went back from 901995000 to 1000"):
        got = read(path)
    assert len(got) == 800
    assert np.all(np.diff(got.t_s) > 0)
    assert got.t_s[400] - got.t_s[399] == pytest.approx(0.005, abs=1e-6)
    assert len(got.meta["time_resets"]) == 1


def test_corrupt_and_truncated_tlogs(tmp_path: Path) -> None:
    log = _log(600)
    data = write_tlog(tmp_path / "ok.tlog", imu_packets(log)[0]).read_bytes()
    bad = bytearray(data)
    bad[30_000:30_040] = bytes(40)  # a run of zeros over a few records
    p = tmp_path / "bad.tlog"
    p.write_bytes(bytes(bad[: len(bad) - 7]))  # and cut inside the last record
    with pytest.warns(ImuNavWarning) as record:
        got = read(p)
    texts = " ".join(str(w.message) for w in record)
    assert "truncated" in texts
    assert "skipped" in texts or "bad checksum" in texts
    assert 590 <= len(got) < 600
    assert np.all(np.isin(got.t_s, read(tmp_path / "ok.tlog").t_s))  # no invented sample
    (tmp_path / "noise.tlog").write_bytes(np.random.default_rng(0).bytes(5000).replace(b"\xfd", b"\x00"))
    with pytest.raises(ReaderError, match="no HIGHRES_IMU, SCALED_IMU or RAW_IMU message"):
        read(tmp_path / "noise.tlog")
    (tmp_path / "empty.tlog").write_bytes(b"")
    with pytest.raises(ReaderError, match="file is empty"):
        read(tmp_path / "empty.tlog")


def test_cli_run_tlog(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = _log(2000)
    path = write_tlog(tmp_path / "f.tlog", imu_packets(log, imu_id=2)[0])
    out = tmp_path / "f.tum"
    assert main(["run", str(path), "--imu-id", "2", "-o", str(out)]) == 0
    assert "[mavlink]" in capsys.readouterr().out
    assert len(out.read_text().splitlines()) == 2000
    assert main(["run", str(path), "--imu-id", "0"]) == 2
    assert "no IMU with id 0" in capsys.readouterr().err
