"""The real-data suite runner: robustness without data, and a fast subset on ../shared/data."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from imunav.apps.suite import DATASETS, XIO_PUBLISHED_M, run_suite

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def test_missing_data_folder_gives_skipped_rows(tmp_path: Path) -> None:
    res = run_suite(tmp_path / "nowhere", tmp_path / "out", methods=("raw", "kf-zvc"), plots=False)
    assert res.rows
    assert all(r.status == "skipped" for r in res.rows)
    assert all("not found" in r.reason for r in res.rows)
    assert {r.dataset for r in res.rows} == set(DATASETS)
    md = res.markdown_path.read_text()
    assert md.count("| skipped |") == len(res.rows)
    assert json.loads(res.json_path.read_text())["rows"][0]["status"] == "skipped"


def test_empty_data_folder_names_each_missing_file(tmp_path: Path) -> None:
    res = run_suite(tmp_path, tmp_path / "out", methods=("kf-zvc",), plots=False)
    by = {r.dataset: r for r in res.rows}
    assert by["euroc_V1_01"].status == "skipped"
    assert "imu0_data.csv" in by["euroc_V1_01"].reason
    assert "sample.ulg" in by["px4_sample"].reason
    assert by["xio_short_walk"].status == "skipped"


def test_a_broken_dataset_fails_its_rows_only(tmp_path: Path) -> None:
    bad = tmp_path / "euroc_V1_01_easy"
    bad.mkdir()
    (bad / "imu0_data.csv").write_text("this is not an IMU log\n1,2\n")
    (bad / "groundtruth_20hz_tum.txt").write_text("# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n")
    res = run_suite(tmp_path, tmp_path / "out", methods=("raw", "kf"), plots=False)
    rows = [r for r in res.rows if r.dataset == "euroc_V1_01"]
    assert [r.method for r in rows] == ["raw", "kf"]
    assert all(r.status == "failed" and r.reason for r in rows)
    # the other datasets still ran (here: skipped for lack of files) and the table was written
    assert any(r.dataset == "px4_sample" and r.status == "skipped" for r in res.rows)
    assert "| euroc_V1_01 | raw | failed |" in res.markdown_path.read_text()


def test_unknown_dataset_key(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown datasets"):
        run_suite(tmp_path, tmp_path, only=["nope"])


def _published_from_sources() -> dict[str, float]:
    """The Gait-Tracking authors' end-point errors as SOURCES.md states them ("82 mm and 421 mm"), m."""
    text = (DATA / "SOURCES.md").read_text(encoding="utf-8")
    found = re.search(r"published result is (\d+) mm and (\d+) mm", text)
    assert found, "SOURCES.md no longer states the xio published result"
    return {"short_walk": int(found[1]) / 1000, "long_walk": int(found[2]) / 1000}


@pytest.mark.realdata
def test_real_subset(tmp_path: Path) -> None:
    """PX4 bench log, both xio walks and EuRoC V1_02 (~5 s); the full suite is `make eval-real`.

    Tolerances (observed values in brackets, limits well outside the run-to-run noise, which is
    nil: the pipeline is deterministic; they leave room for tuning of the filters):
    PX4 kf-zvc final displacement < 0.5 m [0.07 m; truly ~0, raw drifts > 100 m]; kf-zvc tilt
    RMSE against EKF2 < 1 deg [0.14 deg; a wrong NED/FRD conversion gives tens of degrees];
    EuRoC V1_02 gyro-bias RMSE < 0.2 deg/s per axis [<= 0.11; the true z bias is 4.3 deg/s, so a
    wrong axis or sign fails]; xio kf-zvc loop closure below raw's [3.4 m vs 114 m].
    """
    if not DATA.is_dir():
        pytest.skip(f"real data folder {DATA} not present (see SOURCES.md); run `make eval-real` where it is")
    res = run_suite(
        DATA, tmp_path, methods=("raw", "kf-zvc"), only=["px4_sample", "xio", "euroc_V1_02"], plots=False
    )
    failed = [(r.dataset, r.method, r.reason) for r in res.rows if r.status != "ok"]
    assert not failed, failed

    px4 = res.row("px4_sample", "kf-zvc").metrics
    assert px4["end_point_error_m"] < 0.5
    assert px4["tilt_rmse_deg"] < 1.0
    assert px4["accuracy_pct"] == [None, None, None]  # true displacement ~0: undefined
    assert res.row("px4_sample", "raw").metrics["end_point_error_m"] > px4["end_point_error_m"]

    bias = res.row("euroc_V1_02", "kf-zvc").metrics["gyro_bias_rmse_b_radps"]
    assert bias is not None
    assert max(bias) < math.radians(0.2)

    for label in ("short_walk", "long_walk"):
        zvc, raw = res.row(f"xio_{label}", "kf-zvc").metrics, res.row(f"xio_{label}", "raw").metrics
        assert zvc["loop_closure_m"] < raw["loop_closure_m"]

    md = res.markdown_path.read_text()
    for label, published_m in _published_from_sources().items():
        # the authors' figure from SOURCES.md is the one the suite prints in the xio rows
        assert XIO_PUBLISHED_M[label] == pytest.approx(published_m)
        xio_rows = [
            line
            for line in md.splitlines()
            if line.startswith((f"| xio_{label} | raw |", f"| xio_{label} | kf-zvc |"))
        ]
        assert len(xio_rows) == 2
        assert all(f"published {published_m:.3f} m |" in line for line in xio_rows)
    assert "origin-yaw" in md
    rows = json.loads(res.json_path.read_text())["rows"]
    assert {r["dataset"] for r in rows} == {"px4_sample", "xio_short_walk", "xio_long_walk", "euroc_V1_02"}
