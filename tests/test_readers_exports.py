"""Real exports and hostile csv text (issue 11): repairs that are announced, flags for what needs a choice."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from imunav.errors import ImuNavWarning, ReaderError, SettingsError
from imunav.readers import read

SHARED = Path(__file__).parents[1].parent / "shared" / "data"
HEADER = "t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]"


def _rows(n: int = 200, rate: float = 100.0, t0: float = 0.0, seed: int = 0) -> list[list[float]]:
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        g = 0.01 * rng.standard_normal(3)
        a = np.array([0.0, 0.0, 9.81]) + 0.02 * rng.standard_normal(3)
        out.append([t0 + k / rate, *g.tolist(), *a.tolist()])
    return out


def _csv(path: Path, rows: list[list[float]], header: str = HEADER, *, end: str = "\n") -> Path:
    lines = [header] + [",".join(repr(float(v)) for v in r) for r in rows]
    path.write_text(end.join(lines) + end, encoding="utf-8")
    return path


# --- numbers Python's float() takes but a logger never writes (issue 11.9) ----------------------


@pytest.mark.parametrize("bad", ["1_0.5", "\u0661\u0662", "\uff11.5", "0x1p3"])
def test_underscore_and_non_ascii_digits_are_not_numbers(tmp_path: Path, bad: str) -> None:
    rows = _rows(20)
    path = _csv(tmp_path / "a.csv", rows)
    lines = path.read_text(encoding="utf-8").splitlines()
    fields = lines[5].split(",")
    fields[1] = bad
    lines[5] = ",".join(fields)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ReaderError, match=rf"line 6, column 'gx \[rad/s\]': '{bad}' is not a number"):
        read(path)


def test_cr_only_line_ends_read_with_a_warning(tmp_path: Path) -> None:
    """Before: 'no column for ...' (the whole file was one header line)."""
    rows = _rows(50)
    path = _csv(tmp_path / "mac.csv", rows, end="\r")
    with pytest.warns(ImuNavWarning, match=r"lines end in CR only"):
        log = read(path)
    assert len(log) == 50
    np.testing.assert_array_equal(log.gyro_b_radps[:, 0], [r[1] for r in rows])


def test_trailing_spreadsheet_junk_dropped_with_a_warning(tmp_path: Path) -> None:
    """Before: 'line 202 has 2 fields, the header has 7' for a footer a spreadsheet appended."""
    path = _csv(tmp_path / "sheet.csv", _rows(200))
    with path.open("a", encoding="utf-8") as fh:
        fh.write(",,,,,,\nTotal,200\nExported by LibreOffice,,,,,,\n")
    with pytest.warns(ImuNavWarning, match=r"dropped 3 trailing non-data line\(s\) from line 202"):
        log = read(path)
    assert len(log) == 200
    assert any("trailing non-data" in w for w in log.meta["warnings"])


def test_junk_in_the_middle_is_still_an_error(tmp_path: Path) -> None:
    path = _csv(tmp_path / "mid.csv", _rows(200))
    lines = path.read_text().splitlines()
    lines.insert(100, "Total,200")
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ReaderError, match=r"line 101 has 2 fields, the header has 7"):
        read(path)


# --- a 2^32 us clock wrap -------------------------------------------------------------------------


def test_32_bit_microsecond_clock_wrap_is_unwrapped(tmp_path: Path) -> None:
    """Before: 'time goes backwards' (fatal)."""
    rows = _rows(300)
    wrap = 2**32
    start = wrap - 150 * 10_000  # the counter passes 2^32 us after 150 samples at 100 Hz
    lines = ["t_us,gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]"]
    for k, r in enumerate(rows):
        stamp = (start + k * 10_000) % wrap
        lines.append(",".join([str(stamp), *(repr(v) for v in r[1:])]))
    path = tmp_path / "wrap.csv"
    path.write_text("\n".join(lines) + "\n")
    with pytest.warns(ImuNavWarning, match=r"unwrapped 1 32-bit clock wrap\(s\) .*first at line 152"):
        log = read(path)
    np.testing.assert_allclose(np.diff(log.t_s), 0.01, rtol=0, atol=1e-9)
    assert log.t_s[0] == pytest.approx(start / 1e6)


# --- no time column: --rate HZ ------------------------------------------------------------------


def test_no_time_column_needs_a_rate(tmp_path: Path) -> None:
    rows = _rows(100)
    header = "gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]"
    path = tmp_path / "notime.csv"
    path.write_text(header + "\n" + "\n".join(",".join(repr(v) for v in r[1:]) for r in rows) + "\n")
    with pytest.raises(ReaderError, match=r"no column for t; .*give their rate \(--rate HZ\)"):
        read(path)
    with pytest.warns(ImuNavWarning, match=r"no time column; times are sample number / 50 Hz"):
        log = read(path, rate_hz=50.0)
    np.testing.assert_allclose(log.t_s, np.arange(100) / 50.0)
    np.testing.assert_array_equal(log.accel_b_mps2[:, 2], [r[6] for r in rows])
    with pytest.raises(ReaderError, match=r"has a time column 't \[s\]'; a sample rate \(--rate\) is only"):
        read(_csv(tmp_path / "t.csv", rows), rate_hz=50.0)
    with pytest.raises(SettingsError, match=r"positive number of Hz"):
        read(path, rate_hz=-1.0)


# --- repeated stamps with different readings: --on-duplicate ------------------------------------


def _duplicated(tmp_path: Path) -> tuple[Path, list[list[float]]]:
    rows = _rows(100)
    rows[41][0] = rows[40][0]  # same stamp, different readings (as in 8 of the ANSFL files)
    return _csv(tmp_path / "dup.csv", rows), rows


def test_duplicate_stamps_error_names_the_flag(tmp_path: Path) -> None:
    path, _ = _duplicated(tmp_path)
    with pytest.raises(
        ReaderError, match=r"line 43 repeats the time stamp 0\.4 of line 42 .*--on-duplicate first"
    ):
        read(path)


def test_duplicate_stamps_first_and_mean(tmp_path: Path) -> None:
    path, rows = _duplicated(tmp_path)
    with pytest.warns(
        ImuNavWarning, match=r"1 repeated time stamp\(s\) with different readings, kept the first"
    ):
        first = read(path, on_duplicate="first")
    assert len(first) == 99
    np.testing.assert_array_equal(first.gyro_b_radps[40], rows[40][1:4])
    with pytest.warns(ImuNavWarning, match=r"kept the mean"):
        mean = read(path, on_duplicate="mean")
    np.testing.assert_allclose(
        mean.gyro_b_radps[40], np.mean([rows[40][1:4], rows[41][1:4]], axis=0), rtol=1e-15
    )
    np.testing.assert_array_equal(mean.gyro_b_radps[41], rows[42][1:4])
    with pytest.raises(SettingsError, match=r"on_duplicate must be one of error, first, mean"):
        read(path, on_duplicate="last")


@pytest.mark.realdata
def test_real_ansfl_duplicates_read_with_the_flag() -> None:
    path = SHARED / "ansfl_quadrotor_dji_phantom4_xsens_dot/Horizontal/path_13/IMU_1.csv"
    if not path.exists():
        pytest.skip(f"real data not available: {path} (see ../shared/data/SOURCES.md)")
    with pytest.raises(ReaderError, match=r"line 4806 repeats .*--on-duplicate"):
        read(path)
    with pytest.warns(ImuNavWarning, match=r"kept the first reading"):
        log = read(path, on_duplicate="first")
    assert log.rate_hz == pytest.approx(120.0, rel=1e-3)
