"""``imunav compare``: one row per method, numbers equal to navigate()/evaluate(), figure + JSON, errors."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

import imunav
from imunav.apps.compare import compare_methods, comparison_table
from imunav.cli import main
from imunav.errors import CalibrationError
from imunav.methods import METHODS
from imunav.readers import read, read_truth
from imunav.sim import simulate, write_simulation


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated log and its truth on disk (imu0.csv, truth.tum), as `imunav simulate` writes them."""
    out = tmp_path_factory.mktemp("sim")
    log, truth = simulate("paper-translation", seed=2)
    write_simulation(log, truth, out)
    return out


def _compare(*args: str | Path) -> tuple[int, str]:
    buf = io.StringIO()
    code = main(["compare", *map(str, args)], out=buf)
    return code, buf.getvalue()


def _table(stdout: str) -> tuple[list[str], list[list[str]]]:
    """Header and body rows of the markdown table printed by `imunav compare`."""
    lines = [ln for ln in stdout.splitlines() if ln.startswith("| ")]
    cells = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    return cells[0], cells[1:]


def test_compare_with_truth_matches_navigate_and_evaluate(sim_dir: Path, tmp_path: Path) -> None:
    imu, gt = sim_dir / "imu0.csv", sim_dir / "truth.tum"
    code, stdout = _compare(imu, "--truth", gt, "-o", tmp_path / "cmp")
    assert code == 0
    header, rows = _table(stdout)
    assert [r[0] for r in rows] == list(METHODS)
    for col in ("final x (m)", "end error (m)", "ATE (m)", "tilt RMSE (deg)"):
        assert col in header
    summary = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 10_000
    assert [m["method"] for m in summary["methods"]] == list(METHODS)

    log, truth = read(imu), read_truth(gt)
    for row, entry in zip(rows, summary["methods"], strict=True):
        traj = imunav.navigate(log, row[0])
        report = imunav.evaluate(traj, truth)
        final = traj.pos_w_m[-1]
        assert entry["ok"]
        np.testing.assert_allclose(entry["final_pos_w_m"], final, rtol=0, atol=1e-12)
        ix = header.index("final x (m)")
        assert row[ix : ix + 3] == [f"{v:.3f}" for v in final]
        assert entry["path_length_m"] == pytest.approx(traj.path_length_m, abs=1e-12)
        assert entry["ate_m"] == pytest.approx(report.ate_m, abs=1e-12)
        assert entry["end_point_error_m"] == pytest.approx(report.end_point_error_m, abs=1e-12)
        assert row[header.index("ATE (m)")] == f"{report.ate_m:.3f}"
        assert entry["longest_unaided_s"] == pytest.approx(float(np.max(traj.unaided_s)))


def test_compare_without_truth_and_a_subset(sim_dir: Path, tmp_path: Path) -> None:
    code, stdout = _compare(sim_dir / "imu0.csv", "--methods", "raw, kf-zvc,raw", "-o", tmp_path)
    assert code == 0
    header, rows = _table(stdout)
    assert [r[0] for r in rows] == ["raw", "kf-zvc"]  # in the order given, repeats dropped
    assert "ATE (m)" not in header
    assert all(len(r) == len(header) for r in rows)
    summary = json.loads((tmp_path / "compare.json").read_text())
    assert summary["truth"] is None
    assert "ate_m" not in summary["methods"][0]
    assert (tmp_path / "compare.png").exists()


def test_a_failing_method_gets_a_row_and_the_others_run(sim_dir: Path) -> None:
    log = read(sim_dir / "imu0.csv")

    def nav(name: str) -> tuple[imunav.Trajectory, imunav.ImuLog]:
        if name == "kf":
            raise CalibrationError("no static period (test)")
        return imunav.navigate(log, name), log

    c = compare_methods(nav, ["raw", "kf", "eskf"])
    assert [r.method for r in c.results] == ["raw", "kf", "eskf"]
    assert [r.method for r in c.ok] == ["raw", "eskf"]
    table = comparison_table(c)
    assert "| kf | failed: CalibrationError: no static period (test) |" in table
    assert c.as_dict()["methods"][1] == {"method": "kf", "ok": False, "error": c.results[1].error}


def test_every_method_failing_raises_the_first_error() -> None:
    def nav(name: str) -> tuple[imunav.Trajectory, imunav.ImuLog]:
        raise CalibrationError(f"{name} failed")

    with pytest.raises(CalibrationError, match="raw failed"):
        compare_methods(nav, ["raw", "kf"])


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        ((), "no such file"),
        (("--methods", "raw,foo"), "unknown method 'foo'"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    sim_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: tuple[str, ...], expected: str
) -> None:
    path = tmp_path / "missing.csv" if not extra else sim_dir / "imu0.csv"
    code, _stdout = _compare(path, *extra, "-o", tmp_path / "out")
    err = capsys.readouterr().err
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("imunav: error:")
    assert expected in lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()
