"""The acceptance harness (imunav.report.acceptance): scores, statistics, table, JSON, imufusion wiring."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from imunav import navigate
from imunav.records import GroundTruth
from imunav.report import acceptance as acc
from imunav.sim import SensorErrors, simulate

CLEAN = SensorErrors.clean()


def _level_truth(n: int = 50) -> GroundTruth:
    _log, truth = simulate("hover-still", errors=CLEAN, duration_s=n / 100.0)
    return truth


def test_tilt_rmse_is_the_gravity_direction_error_and_ignores_yaw() -> None:
    truth = _level_truth()
    assert truth.euler_rad is not None
    euler = np.array(truth.euler_rad)
    assert acc.tilt_rmse_deg(euler, truth) == 0.0
    yawed = euler + np.array([0.0, 0.0, 0.5])
    assert acc.tilt_rmse_deg(yawed, truth) == pytest.approx(0.0, abs=1e-6)
    rolled = euler + np.array([math.radians(1.0), 0.0, 0.0])
    assert acc.tilt_rmse_deg(rolled, truth) == pytest.approx(1.0, rel=1e-6)
    half = euler.copy()
    half[::2, 1] += math.radians(2.0)  # every other sample off by 2 deg: RMS = 2 sqrt(share)
    share = half[::2].shape[0] / half.shape[0]
    assert acc.tilt_rmse_deg(half, truth) == pytest.approx(2.0 * math.sqrt(share), rel=1e-9)


def test_stats_flag_bimodality_and_count_failures() -> None:
    st = acc._stats([1.0] * 17 + [10.0] * 3)
    assert st["median"] == 1.0
    assert st["p90"] == pytest.approx(10.0)
    assert st["bimodal"]
    assert not acc._stats([1.0, 1.2, 0.9, 1.1] * 5)["bimodal"]
    # one catastrophic seed in 20 hides below the p90 (MEMS legs, gravity-in-motion std 0.5: 430 %)
    st = acc._stats([0.3] * 19 + [430.0])
    assert not st["bimodal"]
    assert st["outlier"]
    assert "**worst 430**" in acc._cell({**st, "met": False})
    assert not acc._stats([1.0, 1.2, 0.9, 1.1] * 5)["outlier"]
    st = acc._stats([1.0, math.nan, 2.0])
    assert st["failures"] == 1
    assert st["median"] == 1.5
    assert acc._stats([math.nan])["failures"] == 1


def test_run_acceptance_scores_are_the_navigated_errors(tmp_path: Path) -> None:
    result = acc.run_acceptance(2, ["raw", "kf-zvc"], long_s=20.0, checks=["quad-minjerk", "long-flight"])
    entry = result["checks"]["quad-minjerk"]
    assert entry["target_median"] == 0.7
    assert entry["target_p90"] == 2.0
    log, truth = acc.simulate_case(acc.FLIGHT_CHECKS["quad-minjerk"], 1)
    assert entry["scores"]["kf-zvc"][1] == pytest.approx(acc._end_error_pct(navigate(log, "kf-zvc"), truth))
    flight = result["checks"]["long-flight"]
    assert set(flight["scores"]) >= {"raw", "kf-zvc"}
    assert (acc.FUSION in flight["scores"]) == acc._have_fusion()
    table = acc.result_table(result)
    assert table.splitlines()[0].startswith("| check [unit] | target median (p90) | raw | kf-zvc |")
    assert "long-flight 20 s" in table
    rows = acc.summary_rows(result)
    assert rows["quad-minjerk"]["raw"]["median"] == pytest.approx(np.median(entry["scores"]["raw"]))


def test_main_prints_the_table_and_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "acc.json"
    code = acc.main(["1", "--methods", "kf-zvc", "--checks", "roll,quad-legs-minjerk", "--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "| roll [deg] | 0.05 |" in text
    data = json.loads(out.read_text())
    assert data["methods"] == ["kf-zvc"]
    assert set(data["summary"]) == {"roll", "quad-legs-minjerk"}
    assert len(data["checks"]["roll"]["scores"]["kf-zvc"]) == 1


def test_imufusion_attitude_uses_our_conventions() -> None:
    pytest.importorskip("imufusion", reason="imufusion (bench/requirements.txt) is not installed")
    log, truth = simulate("hover-still", errors=CLEAN, duration_s=10.0, roll_deg=20.0, pitch_deg=-10.0)
    euler = acc.fusion_euler_rad(log)
    assert truth.euler_rad is not None
    np.testing.assert_allclose(np.degrees(euler[-1, :2]), np.degrees(truth.euler_rad[-1, :2]), atol=0.05)
    assert acc.tilt_rmse_deg(euler[-100:], _slice(truth, -100)) < 0.05


def _slice(truth: GroundTruth, start: int) -> GroundTruth:
    assert truth.quat_wxyz is not None
    return GroundTruth(truth.t_s[start:], truth.pos_w_m[start:], quat_wxyz=truth.quat_wxyz[start:])


def test_noise_only_errors_keep_the_noise_and_nothing_else() -> None:
    from dataclasses import replace

    from imunav.report.acceptance import noise_only_errors
    from imunav.sim import SensorErrors

    e, mems = noise_only_errors(), SensorErrors()
    assert e.gyro.noise_std == mems.gyro.noise_std
    assert e.accel.noise_std == mems.accel.noise_std
    assert e.mounting_max_rad == 0.0
    for triad in (e.gyro, e.accel):  # without its noise the triad adds no error at all
        assert replace(triad, noise_std=(0.0, 0.0, 0.0)).is_clean
