"""PX4 ULog reader: FRD -> FLU conversion on real logs, instance selection, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imunav.errors import ImuNavWarning, ReaderError, UnitsError
from imunav.readers import read

DATA = Path(__file__).parent / "data"
SHARED = Path(__file__).parents[1].parent / "shared" / "data"
SMALL = DATA / "sample_log_small.ulg"

pytest.importorskip("pyulog")

from pyulog import ULog  # noqa: E402


def _read_quiet(path: Path, **kw: int) -> object:
    with pytest.warns(ImuNavWarning, match=r"gap"):  # this log has a 0.16 s gap at its start
        return read(path, **kw)


def test_small_log_frd_to_flu() -> None:
    log = _read_quiet(SMALL)
    raw = next(d for d in ULog(str(SMALL), ["sensor_combined"]).data_list if d.name == "sensor_combined").data
    assert log.meta["format"] == "ulog"
    assert "FRD" in log.meta["frame_conversion"]
    # exactly (x, -y, -z) of the stored FRD values, both vectors
    np.testing.assert_array_equal(log.gyro_b_radps[:, 0], raw["gyro_rad[0]"].astype(float))
    np.testing.assert_array_equal(log.gyro_b_radps[:, 1], -raw["gyro_rad[1]"].astype(float))
    np.testing.assert_array_equal(log.accel_b_mps2[:, 2], -raw["accelerometer_m_s2[2]"].astype(float))
    np.testing.assert_array_equal(log.t_s, raw["timestamp"] / 1e6)
    # near hover/landing the specific force points up in FLU: +g on z (descending about 1 m, so +-1 m/s^2)
    assert np.mean(log.accel_b_mps2[:, 2]) == pytest.approx(9.8, abs=1.0)


def test_multi_id(tmp_path: Path) -> None:
    assert _read_quiet(SMALL, multi_id=0).meta["multi_id"] == 0
    with pytest.raises(ReaderError, match=r"no sensor_combined multi_id 3; available: \[0\]"):
        read(SMALL, multi_id=3)


def test_units_fixed() -> None:
    with pytest.raises(UnitsError, match=r"--accel-units g contradicts the ulog format"):
        read(SMALL, accel_units="g")


def test_truncated_ulog_warns(tmp_path: Path) -> None:
    raw = SMALL.read_bytes()
    path = tmp_path / "cut.ulg"
    path.write_bytes(raw[: len(raw) // 2 + 7])
    with pytest.warns(ImuNavWarning) as record:
        log = read(path)
    assert any("ends inside a message (truncated)" in str(w.message) for w in record)
    assert 100 < len(log) < 1298
    assert any("truncated" in w for w in log.meta["warnings"])


@pytest.mark.parametrize(
    ("content", "pattern"),
    [
        (b"", r"file is empty"),
        (b"hello world, not a ulog", r"not a ULog \(no ULog header\)"),
        (b"ULog\x01\x12\x35\x01", r"not a readable ULog \(Invalid file format"),
    ],
)
def test_bad_ulog(tmp_path: Path, content: bytes, pattern: str) -> None:
    path = tmp_path / "bad.ulg"
    path.write_bytes(content)
    with pytest.raises(ReaderError, match=pattern) as info:
        read(path)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)


def test_ulog_without_sensor_combined(tmp_path: Path) -> None:
    path = tmp_path / "head.ulg"
    path.write_bytes(SMALL.read_bytes()[:3000])  # header and formats only
    with pytest.raises(ReaderError, match=r"no sensor_combined topic in this ULog"):
        read(path)


@pytest.mark.realdata
def test_bench_log_at_rest_reads_plus_g_on_z() -> None:
    path = SHARED / "px4_pyulog_samples" / "sample.ulg"
    if not path.exists():
        pytest.skip(f"real data not available: {path}")
    with pytest.warns(ImuNavWarning, match=r"gap"):
        log = read(path)
    assert log.rate_hz == pytest.approx(250.0, rel=0.01)
    rest = log.t_s - log.t_s[0] > 10.0  # SOURCES.md: moved by hand 2.4-6.3 s, at rest after
    f = log.accel_b_mps2[rest].mean(axis=0)
    # FLU at rest on a level bench: +9.8 on z (FRD would read -9.8); tilt/bias leave |x|,|y| < 1.5
    assert f[2] == pytest.approx(9.8, abs=0.3)
    assert np.linalg.norm(f) == pytest.approx(9.8, abs=0.3)
    assert np.abs(log.gyro_b_radps[rest]).mean() < 0.05  # rad/s, at rest
