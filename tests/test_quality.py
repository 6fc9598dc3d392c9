"""Sample quality checks (imunav.quality) and their use by every reader (issue 11.5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import static_log
from imunav.errors import DataQualityError, ImuNavWarning
from imunav.quality import check_quality
from imunav.readers import read
from imunav.writers import write_euroc_imu

NAMES = ("t", "gx", "gy", "gz", "ax", "ay", "az")


def _row(k: int) -> str:
    return f"line {k + 2}"


def _moving(n: int = 2000, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth motion plus noise: nothing to flag."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 100.0
    gyro = 0.5 * np.sin(np.outer(t, [1.0, 0.7, 0.3])) + 0.002 * rng.standard_normal((n, 3))
    accel = (
        np.array([0, 0, 9.81])
        + 2.0 * np.cos(np.outer(t, [0.9, 0.5, 1.1]))
        + 0.02 * rng.standard_normal((n, 3))
    )
    return t, gyro, accel


def test_clean_log_passes_unchanged() -> None:
    t, g, a = _moving()
    g2, a2, notes = check_quality("f", t, g, a, names=NAMES, name_row=_row)
    assert g2 is g
    assert a2 is a
    assert notes == []


def test_beyond_range_refused_with_line_and_time() -> None:
    t, g, a = _moving()
    a[1000, 0] = 1e308
    with pytest.raises(
        DataQualityError, match=r"f: line 1002 \(t=10\.000000 s\), column 'ax': 1e\+308 m/s\^2 is beyond"
    ):
        check_quality("f", t, g, a, names=NAMES, name_row=_row)


def test_spike_repaired_and_said() -> None:
    t, g, a = _moving()
    g[1000, 2] += 30.0  # a 30 rad/s single-sample glitch between two normal samples
    g2, _a2, notes = check_quality("f", t, g, a, names=NAMES, name_row=_row)
    assert g2[1000, 2] == pytest.approx(0.5 * (g[999, 2] + g[1001, 2]))
    assert g[1000, 2] > 29  # the input is not modified
    np.testing.assert_array_equal(np.delete(g2, 1000, axis=0), np.delete(g, 1000, axis=0))
    assert len(notes) == 1
    assert "repaired 1 spike(s) in the gyro" in notes[0]
    assert "line 1002 'gz'" in notes[0]


def test_many_spikes_refused() -> None:
    t, g, a = _moving()
    a[100:1900:50, 1] += 500.0  # 36 spikes in 2000 samples
    with pytest.raises(DataQualityError, match=r"36 spikes in the accelerometer .*too many to repair"):
        check_quality("f", t, g, a, names=NAMES, name_row=_row)


def test_clipped_channel_refused() -> None:
    t, g, a = _moving()
    a[:, 0] = np.clip(a[:, 0] * 30, -4 * 9.81, 4 * 9.81)  # +-4 g accelerometer, motion beyond it
    with pytest.raises(DataQualityError, match=r"column 'ax': clipped at 39\.24 m/s\^2 for \d+ samples"):
        check_quality("f", t, g, a, names=NAMES, name_row=_row)


def test_frozen_channel_refused() -> None:
    t, g, a = _moving()
    g[500:600, 1] = g[500, 1]  # one axis stopped updating for 1 s
    with pytest.raises(
        DataQualityError, match=r"line 502 \(t=5\.000000 s\), column 'gy': frozen at .* for 100 samples"
    ):
        check_quality("f", t, g, a, names=NAMES, name_row=_row)


def test_clean_simulation_at_rest_is_not_frozen() -> None:
    n = 500
    t = np.arange(n) / 100.0
    g = np.zeros((n, 3))
    a = np.tile([0.0, 0.0, 9.81], (n, 1))
    _g2, _a2, notes = check_quality("f", t, g, a, names=NAMES, name_row=_row)
    assert notes == []


def test_every_reader_checks(tmp_path: Path) -> None:
    """The checks run in the common log builder: a EuRoC csv with one 1e308 value (11.5: exit 0 before)."""
    log = static_log(5.0)
    accel = log.accel_b_mps2.copy()
    accel[250, 2] = 1e308
    path = write_euroc_imu(type(log)(log.t_s, log.gyro_b_radps, accel, {}), tmp_path / "imu.csv")
    with pytest.raises(DataQualityError, match=r"imu.csv: line 252 .*'a_RS_S_z \[m s\^-2\]': 1e\+308"):
        read(path)
    gyro = log.gyro_b_radps.copy()
    gyro[250, 0] = 20.0  # a gyro spike
    path = write_euroc_imu(type(log)(log.t_s, gyro, log.accel_b_mps2, {}), tmp_path / "spike.csv")
    with pytest.warns(ImuNavWarning, match=r"repaired 1 spike\(s\) in the gyro .*line 252"):
        back = read(path)
    assert abs(back.gyro_b_radps[250, 0]) < 0.1
    assert any("spike" in w for w in back.meta["warnings"])


def test_sparse_spike_search_matches_the_dense_reference() -> None:
    from imunav.quality import QualitySettings, _repair_spikes, _repair_spikes_dense

    rng = np.random.default_rng(9)
    for trial in range(20):
        x = np.cumsum(rng.normal(0, 3.0, (3000, 3)), axis=0)  # a rough walk: many steps near the floor
        k = rng.integers(0, 3000, 8)
        x[k, rng.integers(0, 3, 8)] += rng.choice([-1, 1], 8) * rng.uniform(5, 60, 8)
        a, b = _repair_spikes(x, 10.0, QualitySettings()), _repair_spikes_dense(x, 10.0, QualitySettings())
        assert (a is None) == (b is None), trial
        if a is not None and b is not None:
            order_a, order_b = np.lexsort((a[2], a[1])), np.lexsort((b[2], b[1]))
            np.testing.assert_array_equal(a[1][order_a], b[1][order_b])
            np.testing.assert_array_equal(a[2][order_a], b[2][order_b])
            np.testing.assert_array_equal(a[0], b[0])
