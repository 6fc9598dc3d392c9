"""imunav batch on a real Dask cluster: a mixed fleet with broken logs, resume, sweeps, Ctrl-C."""

from __future__ import annotations

import csv
import gzip
import io
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("dask.distributed")
pytest.importorskip("pymavlink")

from fastlogs import rest_motion_log
from helpers import CLI_CHILD, CLI_ENV
from imunav import navigate, read
from imunav.apps.batch import COLUMNS, Progress, find_inputs
from imunav.apps.sweep import apply, parse_sets
from imunav.cli import main
from imunav.errors import SettingsError
from imunav.presets import get_preset
from imunav.writers import write_euroc_imu, write_ros2_bag
from mavlogs import float32_log, imu_packets, write_tlog

ULOG = Path(__file__).parent / "data" / "sample_log_small.ulg"


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """One LocalCluster of 2 worker processes for the module (started once: ~3 s)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        yield cluster.scheduler_address


def _small(seed: int, n: int = 1200, rate_hz: float = 100.0) -> object:
    return rest_motion_log(n, rate_hz, seed=seed, rest_s=4.0)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, str]]:
    """56 inputs in six formats (6 of them broken), plus files that are not inputs."""
    root = tmp_path_factory.mktemp("fleet")
    expect: dict[str, str] = {}
    for k in range(20):
        p = root / f"campaign/day{k % 3}/imu{k:02d}.csv"
        p.parent.mkdir(parents=True, exist_ok=True)
        write_euroc_imu(_small(k), p)  # type: ignore[arg-type]
        expect[p.relative_to(root).as_posix()] = "ok"
    for k in range(10):
        p = root / f"px4/flight{k}.tlog"
        p.parent.mkdir(parents=True, exist_ok=True)
        write_tlog(p, imu_packets(float32_log(_small(100 + k)))[0])  # type: ignore[arg-type]
        expect[p.relative_to(root).as_posix()] = "ok"
    for k in range(8):
        p = write_ros2_bag(_small(200 + k), root / f"ros/run{k}")  # type: ignore[arg-type]
        expect[p.relative_to(root).as_posix()] = "ok"  # the bag folder is one input, not its .db3
    for k in range(5):
        p = root / f"euroc/seq{k}"
        (p / "mav0/imu0").mkdir(parents=True)
        write_euroc_imu(_small(300 + k), p / "mav0/imu0/data.csv")  # type: ignore[arg-type]
        (p / "mav0/sensor.yaml").write_text("rate_hz: 100\n")
        expect[p.relative_to(root).as_posix()] = "ok"
    for k in range(3):
        shutil.copy(ULOG, root / f"px4/real{k}.ulg")
        expect[f"px4/real{k}.ulg"] = "ok"
    for k in range(4):
        plain = root / f"tmp{k}.csv"
        write_euroc_imu(_small(400 + k), plain)  # type: ignore[arg-type]
        (root / f"campaign/zipped{k}.csv.gz").write_bytes(gzip.compress(plain.read_bytes()))
        plain.unlink()
        expect[f"campaign/zipped{k}.csv.gz"] = "ok"
    broken = {
        "campaign/empty.csv": b"",
        "campaign/header_only.csv": b"#timestamp [ns],w_RS_S_x [rad s^-1]\n",
        "px4/garbage.ulg": b"not a ulog at all",
        "px4/noise.tlog": bytes(4000),
        "ros/cut.bag": b"#ROSBAG V2.0\n" + bytes(50),
        "ros/lonely.db3": b"SQLite format 3\x00" + bytes(100),
    }
    for name, data in broken.items():
        (root / name).write_bytes(data)
        expect[name] = "error"
    for name in ("README.md", "campaign/params.yaml", "px4/plot.png", "notes.txt"):
        (root / name).write_text("not a log\n")
    return root, expect


def _table(out: Path) -> list[dict[str, str]]:
    with (out / "summary.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_fleet_summary_statuses_and_resume(
    fleet: tuple[Path, dict[str, str]], scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    root, expect = fleet
    assert len(expect) >= 50
    out = tmp_path / "out"
    assert main(["batch", str(root), "-o", str(out), "--scheduler", scheduler]) == 1
    rows = _table(out)
    assert list(rows[0]) == list(COLUMNS)
    assert {r["input"]: r["status"] for r in rows} == expect  # every input once, the right status
    for r in rows:
        if r["status"] == "ok":
            tum = out / (r["input"] + ".tum")
            assert len(tum.read_text().splitlines()) == int(r["samples"]) > 1000
            assert r["error"] == ""
        else:
            assert r["error"]
            assert "\n" not in r["error"]
            assert not (out / (r["input"] + ".tum")).exists()
        assert (out / (r["input"] + ".json")).is_file()
    # the numbers are those of imunav run on the same file
    one = next(r for r in rows if r["input"] == "px4/flight3.tlog")
    ref = navigate(read(root / "px4/flight3.tlog"))
    assert float(one["final_x_m"]) == ref.pos_w_m[-1, 0]
    assert one["format"] == "mavlink"
    text = capsys.readouterr().out
    assert "ran 56, skipped 0" in text
    md = (out / "summary.md").read_text()
    assert "56 runs: 50 ok, 6 failed" in md
    assert "`px4/noise.tlog`" in md

    stamps = {p: p.stat().st_mtime_ns for p in out.rglob("*.tum")}
    assert main(["batch", str(root), "-o", str(out), "--scheduler", scheduler]) == 1
    assert "ran 0, skipped 56" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*.tum")} == stamps  # a rerun did no work
    assert _table(out) == rows

    changed = root / "campaign/day1/imu04.csv"
    os.utime(changed, (time.time() + 5, time.time() + 5))  # newer than its outputs
    assert main(["batch", str(root), "-o", str(out), "--scheduler", scheduler]) == 1
    assert "ran 1, skipped 55" in capsys.readouterr().out


def test_inputs_files_globs_and_folders(fleet: tuple[Path, dict[str, str]]) -> None:
    root, _ = fleet
    by_glob = find_inputs([str(root / "px4" / "*.tlog"), str(root / "ros")])
    names = sorted(p.relative_to(root).as_posix() for p in by_glob)
    assert names == sorted(
        [f"px4/flight{k}.tlog" for k in range(10)]
        + ["px4/noise.tlog"]
        + [f"ros/run{k}" for k in range(8)]
        + ["ros/cut.bag"]
        + ["ros/lonely.db3"]
    )
    assert find_inputs([str(root / "euroc/seq1/mav0")]) == [(root / "euroc/seq1/mav0").resolve()]
    with pytest.raises(SettingsError, match="no such file"):
        find_inputs([str(root / "nope")])
    with pytest.raises(SettingsError, match="matches nothing"):
        find_inputs([str(root / "*.nothing")])
    with pytest.raises(SettingsError, match="no log found"):
        find_inputs([str(root / "README.md"), str(root / "campaign/params.yaml")])


def test_sweep_rows_equal_direct_runs(
    fleet: tuple[Path, dict[str, str]], scheduler: str, tmp_path: Path
) -> None:
    root, _ = fleet
    inputs = [str(root / "campaign/day0/imu00.csv"), str(root / "px4/flight1.tlog")]
    sets = ["--set", "stationary.window_s=0.2,0.3", "--set", "accel_kf.k=1,100"]
    out = tmp_path / "sweep"
    # the paper's method: the swept accelerometer-filter settings are its own
    assert (
        main(["batch", *inputs, "-o", str(out), "--scheduler", scheduler, "--method", "kf-zvc", *sets]) == 0
    )
    rows = _table(out)
    assert len(rows) == 2 * 2 * 2
    assert list(rows[0])[-2:] == ["stationary.window_s", "accel_kf.r_factor"]
    finals = set()
    for r in rows:
        override = (
            ("stationary.window_s", float(r["stationary.window_s"])),
            ("accel_kf.r_factor", float(r["accel_kf.r_factor"])),
        )
        ref = navigate(read(root / r["input"]), "kf-zvc", apply(get_preset("quad"), override))
        assert float(r["final_x_m"]) == ref.pos_w_m[-1, 0]
        finals.add((r["input"], r["stationary.window_s"], round(float(r["final_x_m"]), 6)))
    # the window changes the result on each input by more than a um: the sweep is not a no-op
    assert len({(i, w) for i, w, _ in finals}) == len(finals) == 4
    assert main(["batch", *inputs, "-o", str(out), "--set", "accel_kf.q=1"]) == 2
    assert main(["batch", *inputs, "-o", str(out), "--set", "stationary.window_s=abc"]) == 2
    with pytest.raises(SettingsError, match=r"valid: accel_kf.beta, accel_kf.r_factor"):
        parse_sets(["accel_kf.q=1"], get_preset("quad"))
    assert parse_sets(["zvc.detrend=false,true"], get_preset("quad")) == [("zvc.detrend", [False, True])]


def test_local_cluster_all_ok_exit_zero(fleet: tuple[Path, dict[str, str]], tmp_path: Path) -> None:
    root, _ = fleet
    out = tmp_path / "one"
    assert main(["batch", str(root / "euroc"), "-o", str(out), "--workers", "1"]) == 0
    assert [r["status"] for r in _table(out)] == ["ok"] * 5
    assert main(["batch", str(root / "euroc"), "-o", str(tmp_path / "zero"), "--workers", "0"]) == 2
    assert main(["batch", str(tmp_path / "missing"), "-o", str(out)]) == 2


def test_ctrl_c_leaves_a_consistent_summary(scheduler: str, tmp_path: Path) -> None:
    slow = tmp_path / "slow"
    slow.mkdir()
    for k in range(12):  # 15 s at 1 kHz each (~0.3 s of work): the batch is interrupted in the middle
        write_euroc_imu(rest_motion_log(15_000, 1000.0, seed=k), slow / f"s{k:02d}.csv")
    out = tmp_path / "out"
    args = ["batch", str(slow), "-o", str(out), "--scheduler", scheduler]
    proc = subprocess.Popen([*CLI_CHILD, *args], env=CLI_ENV)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not (out / "summary.csv").exists() or len(_table(out)) < 1):
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(60) == 130
    rows = _table(out)
    assert 1 <= len(rows) < 12
    for r in rows:  # every row listed is complete
        assert r["status"] == "ok"
        assert (out / (r["input"] + ".tum")).is_file()
    assert "interrupted with" in (out / "summary.md").read_text()
    assert main(["batch", str(slow), "-o", str(out), "--scheduler", scheduler]) == 0
    assert sorted(r["input"] for r in _table(out)) == [f"s{k:02d}.csv" for k in range(12)]


def test_progress_bar_counts_done_failed_and_eta() -> None:
    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    screen = Terminal()
    bar = Progress(4, screen)
    bar.step(True)
    bar.step(False)
    assert "] 2/4 done, 1 failed, ETA " in screen.getvalue().split("\r")[-1]
    quiet = io.StringIO()  # not a terminal: no bar in logs
    Progress(4, quiet).step(True)
    assert quiet.getvalue() == ""


def test_rerun_with_an_infinite_setting_is_skipped(
    fleet: tuple[Path, dict[str, str]], scheduler: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An override the JSON record cannot hold as a number (inf is written null) still matches on rerun."""
    root, _ = fleet
    inputs = [str(root / "campaign/day0/imu00.csv")]
    args = ["batch", *inputs, "-o", str(tmp_path / "inf"), "--scheduler", scheduler, "--method", "kf-zvc"]
    args += ["--set", "zvc.max_detrend_s=inf,20"]
    assert main(args) == 0
    assert "ran 2, skipped 0" in capsys.readouterr().out
    assert main(args) == 0
    assert "ran 0, skipped 2" in capsys.readouterr().out
