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
    for cmd in ("run", "methods", "simulate", "evaluate", "reproduce", "demo"):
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
    tum = np.loadtxt(tmp_path / "t.tum")
    assert tum.shape[1] == 8
    np.testing.assert_allclose(np.linalg.norm(tum[:, 4:], axis=1), 1.0, atol=1e-9)  # qx qy qz qw
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["samples"] == 1851
    assert summary["method"] == "kf-zvc"
    assert len(list((tmp_path / "fig").glob("*.png"))) == 5
    csv = run("run", SAMPLE, "-o", tmp_path / "t.csv", "--method", "raw")
    assert csv.returncode == 0
    head = (tmp_path / "t.csv").read_text().splitlines()[0]
    assert head == "t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,roll_rad,pitch_rad,yaw_rad,stationary"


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
