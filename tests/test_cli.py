"""The real `imunav` entry point: outputs, help, and one clear line (exit 2) for bad input."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from imunav.apps.demo import sample_path

SAMPLE = sample_path() / "imu0.csv"
HEADER = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
HEADER += "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"


def _imunav() -> list[str]:
    script = Path(sys.executable).with_name("imunav")
    if script.exists():
        return [str(script)]
    found = shutil.which("imunav")
    return [found] if found else [sys.executable, "-m", "imunav.cli"]


def run(*args: str | Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*_imunav(), *map(str, args)], capture_output=True, text=True, timeout=300, check=False
    )


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *expected: str) -> None:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("imunav: error:")]
    assert len(lines) == 1, proc.stderr
    for text in expected:
        assert text in lines[0], lines[0]


def test_help_is_complete() -> None:
    top = run("--help")
    assert top.returncode == 0
    for cmd in ("run", "methods", "simulate", "evaluate", "compare", "reproduce", "demo"):
        assert cmd in top.stdout
        sub = run(cmd, "--help")
        assert sub.returncode == 0, sub.stderr
        assert "usage: imunav " + cmd in sub.stdout
    assert "--gyro-units" in run("run", "--help").stdout
    assert "paper-translation" in run("simulate", "--help").stdout


def test_run_writes_trajectory_summary_and_figures(tmp_path: Path) -> None:
    proc = run(
        "run", SAMPLE, "-o", tmp_path / "t.tum", "--summary", tmp_path / "s.json", "--plot", tmp_path / "fig"
    )
    assert proc.returncode == 0, proc.stderr
    for word in ("samples", "static", "gyro bias", "final pos", "distance", "stationary"):
        assert word in proc.stdout
    assert "preset     quad (chosen from the log: no gait" in proc.stdout  # no --preset: chosen, said
    tum = np.loadtxt(tmp_path / "t.tum")
    assert tum.shape[1] == 8
    np.testing.assert_allclose(np.linalg.norm(tum[:, 4:], axis=1), 1.0, atol=1e-9)  # qx qy qz qw
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["samples"] == 1851
    assert summary["method"] == "eskf"  # the default ("auto") for a log that is not a walk
    assert len(list((tmp_path / "fig").glob("*.png"))) == 5
    csv = run("run", SAMPLE, "-o", tmp_path / "t.csv", "--method", "raw", "--preset", "quad")
    assert "preset " not in csv.stdout  # forced: nothing to say
    assert csv.returncode == 0
    head = (tmp_path / "t.csv").read_text().splitlines()[0]
    assert head == (
        "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary,unaided_s,pos_std_m,valid"
    )
    assert "aiding     none" in csv.stdout  # raw: nothing bounds the drift, and the summary says so
    assert "validity   valid" in csv.stdout


def test_simulate_then_evaluate_against_its_truth(tmp_path: Path) -> None:
    sim = run("simulate", "paper-translation", "--seed", "2", "-o", tmp_path)
    assert sim.returncode == 0, sim.stderr
    assert run("run", tmp_path / "imu0.csv", "-o", tmp_path / "traj.tum").returncode == 0
    ev = run("evaluate", tmp_path / "traj.tum", "--truth", tmp_path / "truth.tum")
    assert ev.returncode == 0, ev.stderr
    assert "end" in ev.stdout.lower()
    ev_log = run("evaluate", tmp_path / "imu0.csv", "--truth", tmp_path / "truth.tum", "--method", "all")
    assert ev_log.returncode == 0, ev_log.stderr
    for name in ("raw", "lpf", "kf", "kf-zvc"):
        assert name in ev_log.stdout


def _rows(n: int, rate: float = 100.0) -> list[str]:
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        g = 0.002 * rng.standard_normal(3)
        a = np.array([0.0, 0.0, 9.81]) + 0.02 * rng.standard_normal(3)
        out.append(",".join([str(int(k * 1e9 / rate)), *(repr(float(v)) for v in (*g, *a))]))
    return out


@pytest.mark.parametrize(
    ("name", "content", "expected"),
    [
        ("empty.csv", "", ("empty",)),
        ("header.csv", HEADER + "\n", ("no data",)),
        (
            "nan.csv",
            "\n".join([HEADER, *_rows(300)[:150], "1500000000,nan,0,0,0,0,9.81", *_rows(300)[151:]]),
            ("nan",),
        ),
        ("back.csv", "\n".join([HEADER, *_rows(300)[:100], _rows(300)[50], *_rows(300)[101:]]), ("time",)),
        ("cols.csv", "foo,bar,baz\n1,2,3\n4,5,6\n", ("foo",)),
        ("short.csv", "\n".join([HEADER, *_rows(20)]), ("too short",)),
        ("units.csv", "t,gx,gy,gz,ax,ay,az\n" + "\n".join("0,0,0,0,0,0,9.8" for _ in range(3)), ("--",)),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    tmp_path: Path, name: str, content: str, expected: tuple[str, ...]
) -> None:
    path = tmp_path / name
    path.write_text(content)
    proc = run("run", path)
    assert_one_line_error(proc, *expected)
    low = proc.stderr.lower()
    assert name in proc.stderr or "calibrate" in low or "static" in low


def test_missing_file_and_bad_flags(tmp_path: Path) -> None:
    assert_one_line_error(run("run", tmp_path / "nope.csv"), "nope.csv")
    bad = run("run", SAMPLE, "--static", "3:1")
    assert bad.returncode == 2
    assert "START < END" in bad.stderr


def test_truncated_last_line_warns_and_goes_on(tmp_path: Path) -> None:
    rows = _rows(600)
    path = tmp_path / "cut.csv"
    path.write_text("\n".join([HEADER, *rows[:-1], rows[-1][: len(rows[-1]) // 2]]))
    proc = run("run", path)
    assert proc.returncode == 0, proc.stderr
    assert "imunav: warning:" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_demo_runs_on_the_embedded_data(tmp_path: Path) -> None:
    proc = run("demo", "-o", tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "sample_evaluation.md").is_file()
    assert (tmp_path / "xio_short_walk.md").is_file()
    assert (tmp_path / "reproduce" / "report.html").is_file()
    assert len(list((tmp_path / "sample_quad_legs" / "kf-zvc" / "figures").glob("*.png"))) == 5
    # the table is computed: kf-zvc's end error on the simulated flight is far below raw's
    rows = {
        r.split("|")[1].strip(): r for r in (tmp_path / "sample_evaluation.md").read_text().splitlines()[4:]
    }
    end = {name: float(rows[name].split("|")[2]) for name in ("raw", "kf-zvc")}
    assert end["kf-zvc"] < 0.1 * end["raw"]


def test_bag_topic_and_truth_overlap_errors_are_one_line(tmp_path: Path) -> None:
    from imunav.sim import simulate
    from imunav.writers import write_ros2_bag

    log, _truth = simulate("paper-translation", seed=1)
    bag = write_ros2_bag(log, tmp_path / "bag", topic="/imu/data")
    assert run("run", bag, "--topic", "/imu/data").returncode == 0
    assert_one_line_error(run("run", bag, "--topic", "/nope"), "/nope", "/imu/data")
    far = tmp_path / "far.tum"
    far.write_text("1000.0 0 0 0 0 0 0 1\n1001.0 1 0 0 0 0 0 1\n")
    assert_one_line_error(run("evaluate", bag, "--truth", far), "overlap")


# --- issue 11: output paths checked before the run, gaps, --static from the log start, new flags ------


@pytest.mark.parametrize(
    ("flags", "expected"),
    [
        (("-o", "{tmp}/t.json"), "use a .tum, .txt (TUM) or .csv suffix, got '.json'"),
        (("-o", "{tmp}"), "is a folder, not a file"),
        (("-o", "{tmp}/name"), "got no suffix"),
        (("-o", "{tmp}/no/such/t.tum"), "does not exist"),
        (("-o", "{input}"), "it would be overwritten"),
        (("--summary", "{input}"), "it would be overwritten"),
        (("-o", "{tmp}/a.tum", "--summary", "{tmp}/a.tum"), "-o and --summary name the same path"),
        (("--plot", "{input}"), "is a file, not a folder"),
    ],
)
def test_run_output_paths_are_checked_before_reading(
    tmp_path: Path, flags: tuple[str, ...], expected: str
) -> None:
    """Before: tracebacks (some after the whole run), or the input log overwritten."""
    log = tmp_path / "x.csv"
    shutil.copy(SAMPLE, log)
    before = log.read_bytes()
    proc = run("run", log, *(f.format(tmp=tmp_path, input=log) for f in flags))
    assert_one_line_error(proc, expected)
    assert "samples" not in proc.stdout  # refused before navigating
    assert log.read_bytes() == before


def test_reproduce_needs_one_seed_or_more(tmp_path: Path) -> None:
    proc = run("reproduce", "-o", tmp_path / "r", "--seeds", "0")
    assert proc.returncode == 2
    assert "--seeds: expected a whole number >= 1, got 0" in proc.stderr
    assert "Traceback" not in proc.stderr


def _with_gap(tmp_path: Path, at_s: float = 10.0, gap_s: float = 10.0) -> Path:
    lines = SAMPLE.read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        fields = line.split(",")
        t = int(fields[0])
        out.append(",".join([str(t + int(gap_s * 1e9) if t >= at_s * 1e9 else t), *fields[1:]]))
    path = tmp_path / "gap.csv"
    path.write_text("\n".join(out) + "\n")
    return path


def test_gap_in_motion_is_not_integrated_across(tmp_path: Path) -> None:
    """Before: warned, then integrated across 10 s (a gravity of 4.4 m/s^2 in the summary, 30 m off)."""
    proc = run("run", _with_gap(tmp_path), "--summary", tmp_path / "s.json", "-o", tmp_path / "t.tum")
    assert proc.returncode == 0, proc.stderr
    assert "IMU-only navigation does not integrate across a gap: navigated segment 1 of 2" in proc.stderr
    summary = json.loads((tmp_path / "s.json").read_text())
    assert [s["navigated"] for s in summary["segments"]] == [True, False]
    assert summary["segments"][0]["stop_s"] == pytest.approx(9.99)
    assert summary["segments"][1]["start_s"] == pytest.approx(20.0)
    tum = np.loadtxt(tmp_path / "t.tum")
    assert tum[-1, 0] == pytest.approx(9.99)  # the trajectory ends at the gap
    # the same samples without the gap give the same trajectory up to the gap
    plain = run("run", SAMPLE, "-o", tmp_path / "plain.tum")
    assert plain.returncode == 0
    ref = np.loadtxt(tmp_path / "plain.tum")
    assert summary["calibration"]["gravity_mps2"] == pytest.approx(9.78, abs=0.05)
    np.testing.assert_allclose(tum[:, 0], ref[: len(tum), 0])
    assert "segment 1 of 2 between gaps" in proc.stdout


def test_static_relative_to_the_log_start(tmp_path: Path) -> None:
    """``--static +0:+1.5`` is ``--static T0:T0+1.5`` for a log whose clock starts at T0."""
    lines = SAMPLE.read_text().splitlines()
    t0_ns = 1_403_715_273_262_142_976
    shifted = [lines[0]] + [
        ",".join([str(int(f[0]) + t0_ns), *f[1:]]) for f in (line.split(",") for line in lines[1:])
    ]
    path = tmp_path / "epoch.csv"
    path.write_text("\n".join(shifted) + "\n")
    rel = run("run", path, "--static", "+0:+1.5", "--summary", tmp_path / "rel.json")
    assert rel.returncode == 0, rel.stderr
    cal = json.loads((tmp_path / "rel.json").read_text())["calibration"]
    assert cal["start_s"] == pytest.approx(t0_ns / 1e9)
    assert cal["stop_s"] - cal["start_s"] == pytest.approx(1.5, abs=0.011)
    absolute = run("run", path, "--static", "0:1.5")
    assert_one_line_error(absolute, "static period 0.0:1.5 s holds 0 samples")


def test_rate_and_on_duplicate_flags(tmp_path: Path) -> None:
    rows = [r.split(",", 1)[1] for r in _rows(600)]
    path = tmp_path / "notime.csv"
    path.write_text(HEADER.split(",", 1)[1] + "\n" + "\n".join(rows) + "\n")
    assert_one_line_error(run("run", path), "--rate HZ")
    ok = run("run", path, "--rate", "100")
    assert ok.returncode == 0, ok.stderr
    assert "600 at 100.0 Hz" in ok.stdout
    dup = _rows(600)
    dup[300] = dup[299].split(",", 1)[0] + "," + dup[300].split(",", 1)[1]
    path = tmp_path / "dup.csv"
    path.write_text("\n".join([HEADER, *dup]) + "\n")
    assert_one_line_error(run("run", path), "--on-duplicate first")
    ok = run("run", path, "--on-duplicate", "mean")
    assert ok.returncode == 0, ok.stderr
    assert "kept the mean" in ok.stderr


def _with_value(tmp_path: Path, line: int, column: int, value: str) -> Path:
    lines = SAMPLE.read_text().splitlines()
    fields = lines[line - 1].split(",")
    fields[column] = value
    lines[line - 1] = ",".join(fields)
    path = tmp_path / "bad_value.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_absurd_accelerometer_value_is_refused_with_its_line(tmp_path: Path) -> None:
    """Issue 11.5: one 1e308 gave exit 0 and a final position of ~1e307 m."""
    proc = run("run", _with_value(tmp_path, 1002, 4, "1e308"))
    assert_one_line_error(proc, "line 1002", "a_RS_S_x", "1e+308", "beyond any IMU's range")


def test_gyro_spike_is_repaired_and_said(tmp_path: Path) -> None:
    """Issue 11.5: a gyro spike ended in 'pos_w_m has a non-finite value' blaming the units."""
    proc = run("run", _with_value(tmp_path, 1002, 1, "25.0"), "-o", tmp_path / "t.tum")
    assert proc.returncode == 0, proc.stderr
    assert "repaired 1 spike(s) in the gyro" in proc.stderr
    assert "line 1002" in proc.stderr
    assert np.isfinite(np.loadtxt(tmp_path / "t.tum")).all()


def test_run_prints_plausibility_warnings_in_the_summary(tmp_path: Path) -> None:
    import imunav
    from imunav.records import ImuLog
    from imunav.sim import write_simulation

    log, truth = imunav.simulate("quad-translation", seed=1)
    scaled = ImuLog(log.t_s, log.gyro_b_radps, 1.05 * log.accel_b_mps2, log.meta)  # |g| ~ 10.25 m/s^2
    write_simulation(scaled, truth, tmp_path)
    proc = run("run", tmp_path / "imu0.csv", "--summary", tmp_path / "s.json")
    assert proc.returncode == 0, proc.stderr
    assert "imunav: warning:" in proc.stderr
    assert "gravity measured in the static period is 10.2" in proc.stderr
    printed = [ln for ln in proc.stdout.splitlines() if ln.startswith("warning ")]
    assert len(printed) == 1
    assert "gravity measured" in printed[0]
    assert any("gravity measured" in w for w in json.loads((tmp_path / "s.json").read_text())["warnings"])


def test_run_motion_gravity_option_is_used_and_said(tmp_path: Path) -> None:
    """--motion-gravity turns the gyro filters' gravity aiding in motion on; the summary says so
    and counts the looks (the sample flight moves, so some pass the |f| test)."""
    proc = run("run", SAMPLE, "--method", "kf-zvc", "--motion-gravity", "--summary", tmp_path / "s.json")
    assert proc.returncode == 0, proc.stderr
    assert "in motion, the tilt from gravity when |f| is near g" in proc.stdout
    summary = json.loads((tmp_path / "s.json").read_text())
    assert "in motion, the tilt from gravity" in summary["aiding"]
    assert summary["motion_gravity"]["accepted"] > 0
    assert f"in motion  {summary['motion_gravity']['accepted']} samples taken as gravity" in proc.stdout
    plain = run("run", SAMPLE, "--method", "kf-zvc")
    assert "in motion" not in plain.stdout


def test_run_detector_option_is_used_and_named(tmp_path: Path) -> None:
    proc = run("run", SAMPLE, "--detector", "shoe", "--summary", tmp_path / "s.json")
    assert proc.returncode == 0, proc.stderr
    assert "(rest detector shoe)" in proc.stdout
    assert json.loads((tmp_path / "s.json").read_text())["detector"] == "shoe"
    assert "(rest detector std+mean)" in run("run", SAMPLE).stdout  # the default, named too
    bad = run("run", SAMPLE, "--detector", "glrt")
    assert bad.returncode == 2
    assert "invalid choice: 'glrt'" in bad.stderr
