"""CSV / EuRoC readers: unit recognition, fast-vs-reference parsing, bad input, repairs, real data."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from imunav.errors import DataQualityError, ImuNavWarning, ReaderError, SettingsError, UnitsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.readers import read
from imunav.readers.csvlog import read_csv
from imunav.readers.euroc import IMU_HEADER
from imunav.readers.fastcsv import parse_table
from imunav.records import ImuLog
from imunav.writers import write_euroc_imu

DATA = Path(__file__).parent / "data"
SHARED = Path(__file__).parents[1].parent / "shared" / "data"


def shared(rel: str) -> Path:
    path = SHARED / rel
    if not path.exists():
        pytest.skip(f"real data not available: {path} (see ../shared/data/SOURCES.md)")
    return path


def make_log(n: int = 400, rate: float = 200.0, t0: float = 0.0, seed: int = 0) -> ImuLog:
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) / rate
    gyro = rng.normal(0.0, 0.3, (n, 3))
    accel = rng.normal(0.0, 0.5, (n, 3)) + np.array([0.0, 0.0, 9.81])
    return ImuLog(t, gyro, accel)


def write_text(tmp_path: Path, text: str, name: str = "imu.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def simple_csv(
    header: str, rows: int = 50, t_scale: float = 1.0, g_scale: float = 1.0, a_scale: float = 1.0
) -> str:
    lines = [header]
    for k in range(rows):
        t = k * 0.01 * t_scale
        lines.append(f"{t!r},{0.1 * g_scale},{-0.2 * g_scale},{0.3 * g_scale},0.0,0.0,{9.81 * a_scale!r}")
    return "\n".join(lines) + "\n"


# --- EuRoC ------------------------------------------------------------------------------------


def test_euroc_roundtrip_epoch_stamps(tmp_path: Path) -> None:
    log = make_log(t0=1403715273.262142976)
    path = write_euroc_imu(log, tmp_path / "data.csv")
    assert path.read_text().splitlines()[0] == IMU_HEADER
    back = read(path)
    assert back.meta["format"] == "euroc"
    assert back.meta["units"] == {"time": "ns", "gyro": "rad/s", "accel": "m/s2"}
    # values are written with repr and parsed exactly by the fast scanner (<= 1 ulp by design)
    np.testing.assert_allclose(back.gyro_b_radps, log.gyro_b_radps, rtol=2.3e-16, atol=0)
    np.testing.assert_allclose(back.accel_b_mps2, log.accel_b_mps2, rtol=2.3e-16, atol=0)
    # stamps are integer ns: float64 spacing at 1.4e9 s is 2.4e-7 s, the ns rounding adds 5e-10 s
    np.testing.assert_allclose(back.t_s, log.t_s, rtol=0, atol=2.5e-7)


def test_euroc_roundtrip_small_times_exact(tmp_path: Path) -> None:
    log = make_log(t0=0.0)
    back = read(write_euroc_imu(log, tmp_path / "data.csv"))
    np.testing.assert_allclose(back.t_s, log.t_s, rtol=0, atol=1e-9)  # integer ns: exact to 0.5 ns


@pytest.mark.parametrize("layout", ["mav0/imu0/data.csv", "imu0/data.csv"])
def test_euroc_folder(tmp_path: Path, layout: str) -> None:
    target = tmp_path / "seq" / layout
    target.parent.mkdir(parents=True)
    log = make_log()
    write_euroc_imu(log, target)
    back = read(tmp_path / "seq")
    assert len(back) == len(log)
    assert back.meta["source"] == str(target)


def test_folder_that_is_nothing(tmp_path: Path) -> None:
    with pytest.raises(ReaderError, match=r"neither a EuRoC folder .* nor a ROS 2 bag"):
        read(tmp_path)


# --- unit recognition -------------------------------------------------------------------------


def test_xio_header_deg_s_and_g(tmp_path: Path) -> None:
    header = (
        "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),"
        "Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)"
    )
    path = write_text(tmp_path, "\n".join([header, "0,90,0,-180,0,0,1", "0.01,0,45,0,1,0,0"]) + "\n")
    log = read(path)
    np.testing.assert_allclose(log.gyro_b_radps[0], [math.pi / 2, 0, -math.pi], rtol=1e-15)
    np.testing.assert_allclose(log.accel_b_mps2[0], [0, 0, STANDARD_GRAVITY_MPS2], rtol=1e-15)
    assert log.meta["units_source"] == {"time": "header", "gyro": "header", "accel": "header"}


@pytest.mark.parametrize(
    ("unit", "scale"), [("s", 1.0), ("ms", 1e3), ("us", 1e6), ("ns", 1e9), ("sec", 1.0), ("µs", 1e6)]
)
def test_time_units_in_brackets(tmp_path: Path, unit: str, scale: float) -> None:
    text = simple_csv(
        f"t [{unit}],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s^2],ay [m/s^2],az [m/s^2]", t_scale=scale
    )
    log = read(write_text(tmp_path, text))
    np.testing.assert_allclose(np.diff(log.t_s), 0.01, rtol=1e-9)


def test_suffix_units_and_generic_names(tmp_path: Path) -> None:
    text = simple_csv(
        "time_ms,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_g,acc_y_g,acc_z_g", t_scale=1e3, a_scale=0.1
    )
    log = read(write_text(tmp_path, text))
    np.testing.assert_allclose(log.gyro_b_radps[0], np.radians([0.1, -0.2, 0.3]), rtol=1e-15)
    np.testing.assert_allclose(log.accel_b_mps2[0, 2], 0.981 * STANDARD_GRAVITY_MPS2, rtol=1e-15)
    np.testing.assert_allclose(log.t_s[1], 0.01, rtol=1e-12)


def test_units_from_user_flags(tmp_path: Path) -> None:
    path = write_text(tmp_path, simple_csv("t,wx,wy,wz,ax,ay,az", g_scale=180 / math.pi, t_scale=1e3))
    log = read(path, time_units="ms", gyro_units="deg/s", accel_units="m/s2")
    np.testing.assert_allclose(log.gyro_b_radps[0], [0.1, -0.2, 0.3], rtol=1e-14)
    assert log.meta["units_source"] == {"time": "user", "gyro": "user", "accel": "user"}


def test_missing_units_names_the_flags(tmp_path: Path) -> None:
    path = write_text(tmp_path, simple_csv("t,gx,gy,gz,ax [m/s2],ay [m/s2],az [m/s2]"))
    with pytest.raises(UnitsError) as info:
        read(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert "--time-units" in msg
    assert "--gyro-units" in msg
    assert "--accel-units" not in msg
    assert str(path) in msg


def test_user_unit_contradicting_header_raises(tmp_path: Path) -> None:
    path = write_text(
        tmp_path, simple_csv("t (s),gx (rad/s),gy (rad/s),gz (rad/s),ax (g),ay (g),az (g)", a_scale=1 / 9.81)
    )
    with pytest.raises(UnitsError, match=r"--gyro-units deg/s contradicts the header, which says rad/s"):
        read(path, gyro_units="deg/s")
    assert len(read(path, gyro_units="rad/s")) == 50  # agreeing with the header is fine


def test_unknown_user_unit(tmp_path: Path) -> None:
    path = write_text(tmp_path, simple_csv("t,gx,gy,gz,ax,ay,az"))
    with pytest.raises(UnitsError, match=r"unknown --gyro-units 'rpm': use rad/s or deg/s"):
        read(path, time_units="s", gyro_units="rpm", accel_units="g")


def test_unknown_written_unit(tmp_path: Path) -> None:
    path = write_text(tmp_path, simple_csv("t [s],gx [rpm],gy [rpm],gz [rpm],ax [g],ay [g],az [g]"))
    with pytest.raises(UnitsError, match=r"unit 'rpm' is not one imunav reads"):
        read(path)


def test_plausibility_warning_rad_vs_deg_and_g(tmp_path: Path) -> None:
    # deg/s data labelled rad/s, g data labelled m/s^2: flagged, not changed; the header says the
    # unit, so no flag is suggested (it would contradict the header: issue 11.9)
    text = simple_csv(
        "t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]", g_scale=150, a_scale=1 / 9.81
    )
    with pytest.warns(ImuNavWarning) as record:
        log = read(write_text(tmp_path, text))
    messages = " ".join(str(w.message) for w in record)
    assert "max |gyro| is 45 rad/s after reading it as rad/s" in messages
    assert "the header says rad/s: check the file" in messages
    assert "the header says m/s2: check the file" in messages
    assert "--gyro-units" not in messages
    assert "--accel-units" not in messages
    np.testing.assert_allclose(log.gyro_b_radps[0, 0], 15.0)  # unchanged
    assert any("median |accel|" in w for w in log.meta["warnings"])
    # units from the user: the flag is the way out, and it is named
    text = simple_csv("t,gx,gy,gz,ax,ay,az", g_scale=150, a_scale=1 / 9.81)
    with pytest.warns(ImuNavWarning) as record:
        read(write_text(tmp_path, text, "b.csv"), time_units="s", gyro_units="rad/s", accel_units="m/s2")
    messages = " ".join(str(w.message) for w in record)
    assert "give --gyro-units deg/s" in messages
    assert "give --accel-units g" in messages


def test_beyond_range_is_refused_with_the_unit_hint(tmp_path: Path) -> None:
    text = simple_csv("t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]", g_scale=300)
    with pytest.raises(
        DataQualityError,
        match=r"line 2 \(t=0.000000 s\), column 'gz \[rad/s\]': 90 rad/s "
        r"is beyond any IMU's range .*the header says rad/s",
    ):
        read(write_text(tmp_path, text))


def test_xsens_dot_layout_units(tmp_path: Path) -> None:
    header = "time,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z"
    rows = [f"{k / 120!r},1,2,3,0.1,0.2,9.8,{180.0},0,-90" for k in range(10)]
    log = read(write_text(tmp_path, "\n".join([header, *rows]) + "\n"))
    assert log.meta["format"] == "xsens-dot"
    np.testing.assert_allclose(log.gyro_b_radps[0], [math.pi, 0, -math.pi / 2], rtol=1e-15)
    np.testing.assert_allclose(log.accel_b_mps2[0], [0.1, 0.2, 9.8])
    # the layout's unit is a default, not a written unit: the user may override it
    # and 180 rad/s is refused as beyond any gyro's range, naming the flag that reads it as deg/s
    with pytest.raises(DataQualityError, match=r"180 rad/s is beyond .*give --gyro-units deg/s"):
        read(write_text(tmp_path, "\n".join([header, *rows]) + "\n", "b.csv"), gyro_units="rad/s")


def test_pandas_index_column_ignored(tmp_path: Path) -> None:
    header = ",time,Euler_X,Euler_Y,Euler_Z,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z"
    rows = [f"{k},{k / 120!r},1,2,3,0.1,0.2,9.8,1,2,3" for k in range(10)]
    log = read(write_text(tmp_path, "\n".join([header, *rows]) + "\n"))
    assert log.meta["format"] == "xsens-dot"
    np.testing.assert_allclose(log.t_s[1], 1 / 120)


# --- fast scanner vs the reference parser -----------------------------------------------------


def _texts() -> list[str]:
    rng = np.random.default_rng(7)
    vals = np.concatenate(
        [rng.normal(0, 1, 300), rng.normal(0, 1e-8, 100), rng.normal(0, 1e12, 100), rng.uniform(-1, 1, 100)]
    )
    texts = [repr(float(v)) for v in vals]
    texts += (
        [f"{v:.3e}" for v in vals[:100]] + [f"{v:.20f}" for v in vals[:50]] + [f"{v:+.6g}" for v in vals[:50]]
    )
    texts += [
        "0",
        "-0",
        "0.0",
        "1e0",
        "1E+3",
        "123456789012345678901234",
        "0.000000000000000000001234",
        "9007199254740993",
    ]
    texts += [
        "1403715273262142976",
        "18446744073709551615",
        "1e-300",
        "5e-324",
        "1.7976931348623157e308",
        ".5",
        "5.",
    ]
    return texts


def test_fast_scanner_agrees_with_float() -> None:
    texts = _texts()
    ncols = 4
    rows = [texts[i : i + ncols] for i in range(0, len(texts) - ncols + 1, ncols)]
    body = "\n".join(" , ".join(r) if k % 3 == 0 else ",".join(r) for k, r in enumerate(rows)) + "\r\n"
    data = ("a,b,c,d\n" + body).encode()
    start = data.index(b"\n") + 1
    kw = {"ncols": ncols, "wanted": [0, 1, 2, 3], "names": list("abcd"), "delim": ",", "source": "x"}
    fast = parse_table(data, start, 2, **kw)  # type: ignore[arg-type]
    slow = parse_table(data, start, 2, fast=False, **kw)  # type: ignore[arg-type]
    ref = np.array([[float(x) for x in r] for r in rows])
    np.testing.assert_array_equal(slow.values, ref)
    ulp = np.abs(fast.values - ref) / np.spacing(np.abs(ref))
    assert np.nanmax(ulp) <= 1.0  # by construction: exact or one residual-corrected rounding
    assert np.mean(fast.values == ref) > 0.99
    np.testing.assert_array_equal(fast.lines, slow.lines)


def test_fast_scanner_grows_its_output_past_the_first_lines_estimate() -> None:
    """Long lines first, short ones after: more rows than the first 64 kB suggest, read the same."""
    long = [f"{k},{0.1 + k:.25f},{-0.2:.25f},7,# {'x' * 300}" for k in range(400)]
    rows = long + [f"{k},1,2,3," for k in range(400, 40_000)]
    data = ("t,a,b,c,note\n" + "\n".join(rows) + "\n").encode()
    kw = {"ncols": 5, "wanted": [0, 1, 2, 3], "names": ["t", "a", "b", "c", "note"], "delim": ","}
    fast = parse_table(data, data.index(b"\n") + 1, 2, source="x", **kw)  # type: ignore[arg-type]
    slow = parse_table(data, data.index(b"\n") + 1, 2, source="x", fast=False, **kw)  # type: ignore[arg-type]
    assert fast.values.shape == (40_000, 4)
    np.testing.assert_array_equal(fast.values, slow.values)
    np.testing.assert_array_equal(fast.lines, slow.lines)


def test_fast_and_reference_readers_agree_on_fixture() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImuNavWarning)  # the 23 repeated rows, tested below
        fast = read_csv(DATA / "xio_short_walk_12-16s.csv")
        slow = read_csv(DATA / "xio_short_walk_12-16s.csv", fast=False)
    np.testing.assert_array_equal(fast.t_s, slow.t_s)
    np.testing.assert_allclose(fast.gyro_b_radps, slow.gyro_b_radps, rtol=2.3e-16, atol=0)
    np.testing.assert_allclose(fast.accel_b_mps2, slow.accel_b_mps2, rtol=2.3e-16, atol=0)


def test_whitespace_delimited_and_comments(tmp_path: Path) -> None:
    text = "# by hand\nt gx gy gz ax ay az\n0 1 2 3 4 5 6\n# pause\n0.5\t1 2 3 4 5 6\n\n1.0 1 2 3 4 5 6"
    log = read(write_text(tmp_path, text), time_units="s", gyro_units="rad/s", accel_units="m/s2")
    np.testing.assert_array_equal(log.t_s, [0, 0.5, 1.0])


# --- bad input --------------------------------------------------------------------------------

HEADER = "t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s2],ay [m/s2],az [m/s2]"


def _body(n: int = 20) -> list[str]:
    return [f"{k * 0.01!r},0.01,0.02,0.03,0.1,0.2,9.8" for k in range(n)]


def _one_line_error(path: Path, pattern: str, **kw: str) -> ReaderError:
    with pytest.raises(ReaderError, match=pattern) as info:
        read(path, **kw)
    assert "\n" not in str(info.value)
    assert str(path) in str(info.value)
    return info.value


def test_missing_file(tmp_path: Path) -> None:
    _one_line_error(tmp_path / "nope.csv", r"no such file or folder")


def test_empty_file(tmp_path: Path) -> None:
    _one_line_error(write_text(tmp_path, "\n \n"), r"file is empty")


def test_header_only(tmp_path: Path) -> None:
    _one_line_error(write_text(tmp_path, HEADER + "\n"), r"header only, no data rows")


def test_no_header(tmp_path: Path) -> None:
    _one_line_error(write_text(tmp_path, "\n".join(_body()) + "\n"), r"line 1 is numbers, not a header")


def test_unknown_columns_are_named(tmp_path: Path) -> None:
    err = _one_line_error(write_text(tmp_path, "foo,bar,baz\n1,2,3\n"), r"no column for t, gx.*columns found")
    assert "'foo', 'bar', 'baz'" in str(err)


@pytest.mark.parametrize(("bad", "what"), [("nan", "not a finite number"), ("abc", "'abc' is not a number")])
def test_bad_value_names_line_and_column(tmp_path: Path, bad: str, what: str) -> None:
    rows = _body()
    rows[5] = rows[5].replace("0.02", bad)
    err = _one_line_error(write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"), what)
    assert "line 7" in str(err)
    assert "gy [rad/s]" in str(err)


def test_wrong_field_count_mid_file(tmp_path: Path) -> None:
    rows = _body()
    rows[3] = "0.03,1,2"
    _one_line_error(
        write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"), r"line 5 has 3 fields, the header has 7"
    )


def test_time_backwards(tmp_path: Path) -> None:
    rows = _body()
    rows[10], rows[11] = rows[11], rows[10]
    _one_line_error(write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"), r"line 13: time goes backwards")


def test_duplicate_stamp_with_different_readings(tmp_path: Path) -> None:
    rows = _body()
    rows[8] = rows[7].replace("9.8", "9.7")
    _one_line_error(
        write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"), r"line 10 repeats the time stamp"
    )


def test_exact_repeated_row_is_dropped_with_warning(tmp_path: Path) -> None:
    rows = _body()
    rows.insert(8, rows[7])
    with pytest.warns(ImuNavWarning, match=r"dropped 1 exact repeated row"):
        log = read(write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"))
    assert len(log) == 20
    assert "line 10" in log.meta["warnings"][0]


@pytest.mark.parametrize("cut", ["0.2,0.01,0.02", "0.2,0.01,0.02,0.03,0.1,0.2,9.8e"])
def test_truncated_last_line_dropped(tmp_path: Path, cut: str) -> None:
    text = "\n".join([HEADER, *_body(), cut])  # no final newline: an interrupted write
    with pytest.warns(ImuNavWarning, match=r"dropped truncated last line 22"):
        log = read(write_text(tmp_path, text))
    assert len(log) == 20
    assert "truncated last line 22" in log.meta["warnings"][0]


def test_gap_flagged_not_failed(tmp_path: Path) -> None:
    rows = _body(40)
    rows = rows[:20] + [r.replace(r.split(",")[0], repr(float(r.split(",")[0]) + 1.0), 1) for r in rows[20:]]
    with pytest.warns(ImuNavWarning, match=r"1 gap\(s\)"):
        log = read(write_text(tmp_path, "\n".join([HEADER, *rows]) + "\n"))
    assert len(log) == 40
    (gap,) = log.meta["gaps"]
    assert gap == pytest.approx((0.19, 1.20))


def test_single_row(tmp_path: Path) -> None:
    _one_line_error(write_text(tmp_path, "\n".join([HEADER, *_body(1)]) + "\n"), r"only one data row")


def test_binary_file(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_bytes(b"\xff\xfe\x00\x01garbage")
    _one_line_error(path, r"not a text file")


def test_options_that_do_not_apply(tmp_path: Path) -> None:
    path = write_text(tmp_path, "\n".join([HEADER, *_body()]) + "\n")
    with pytest.raises(SettingsError, match=r"topic='/imu' applies to ROS bags only"):
        read(path, topic="/imu")
    with pytest.raises(SettingsError, match=r"multi_id=1 applies to ULog files only"):
        read(path, multi_id=1)


# --- shipped fixture and real data ------------------------------------------------------------


def test_xio_fixture() -> None:
    with pytest.warns(ImuNavWarning, match=r"dropped 23 exact repeated row"):
        log = read(DATA / "xio_short_walk_12-16s.csv")
    assert log.meta["units"] == {"time": "s", "gyro": "deg/s", "accel": "g"}
    assert 1500 < len(log) < 1600
    assert 390 < log.rate_hz < 410
    # the foot is at rest at 12 s: |specific force| ~ 1 g
    g = np.linalg.norm(log.accel_b_mps2[:100], axis=1).mean()
    assert g == pytest.approx(STANDARD_GRAVITY_MPS2, rel=0.03)


@pytest.mark.realdata
def test_real_euroc_v101() -> None:
    log = read(shared("euroc_V1_01_easy/imu0_data.csv"))
    assert len(log) == 29120
    assert log.rate_hz == pytest.approx(200.0, rel=1e-3)
    assert log.duration_s == pytest.approx(145.6, abs=0.01)
    ref = np.loadtxt(shared("euroc_V1_01_easy/imu0_data.csv"), delimiter=",", comments="#")
    np.testing.assert_allclose(log.gyro_b_radps, ref[:, 1:4], rtol=2.3e-16, atol=0)
    # stationary on the ground at the start: |a| ~ g
    assert np.linalg.norm(log.accel_b_mps2[:500], axis=1).mean() == pytest.approx(9.81, abs=0.2)


@pytest.mark.realdata
@pytest.mark.parametrize("name", ["short_walk.csv", "long_walk.csv"])
def test_real_xio(name: str) -> None:
    with pytest.warns(ImuNavWarning) as record:  # repeated rows, and in long_walk one gap
        log = read(shared(f"xio_gait_tracking_ngimu/{name}"))
    assert any("exact repeated row" in str(w.message) for w in record)
    assert log.duration_s == pytest.approx(41.6 if name == "short_walk.csv" else 70.7, abs=0.2)


@pytest.mark.realdata
def test_real_ansfl_all_imu_files() -> None:
    root = shared("ansfl_quadrotor_dji_phantom4_xsens_dot")
    files = sorted(root.glob("*/*/IMU*.csv"))
    assert len(files) == 46
    for f in files:
        if f.parent.name == "path_13" and f.parent.parent.name == "Horizontal":
            # a duplicate stamp with different (rounded-looking) readings: refused, not guessed
            with pytest.raises(ReaderError, match=r"line 4806 repeats the time stamp"):
                read(f)
            continue
        log = read(f)
        assert log.meta["format"] == "xsens-dot"
        assert log.rate_hz == pytest.approx(120.0, rel=1e-3)
        # in flight with rotor vibration (std of |a| about 3 m/s^2), so |a| is biased up from g
        assert np.median(np.linalg.norm(log.accel_b_mps2, axis=1)) == pytest.approx(9.8, abs=2.0)


def test_gzip_compressed_csv_reads_the_same_and_a_cut_one_is_one_line(tmp_path: Path) -> None:
    import gzip

    plain = DATA / "xio_short_walk_12-16s.csv"
    packed = tmp_path / "walk.csv.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImuNavWarning)  # the excerpt's repeated rows, as in the original
        a, b = read(plain), read(packed)
    np.testing.assert_array_equal(a.t_s, b.t_s)
    np.testing.assert_array_equal(a.gyro_b_radps, b.gyro_b_radps)
    np.testing.assert_array_equal(a.accel_b_mps2, b.accel_b_mps2)
    cut = tmp_path / "cut.csv.gz"
    cut.write_bytes(packed.read_bytes()[:300])
    with pytest.raises(ReaderError, match=r"cut\.csv\.gz: not a readable gzip file"):
        read(cut)
