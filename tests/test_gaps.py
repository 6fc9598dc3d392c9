"""Gap detection and splitting (imunav.gaps): where a log must not be integrated across."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import static_log
from imunav.errors import SettingsError
from imunav.gaps import find_gaps, segment_bounds, split_at_gaps


def _times_with_gap(n: int = 1000, rate_hz: float = 100.0, at: int = 400, gap_s: float = 10.0) -> np.ndarray:
    t = np.arange(n) / rate_hz
    t[at:] += gap_s
    return t


def test_find_gaps_index_is_the_first_sample_after() -> None:
    t = _times_with_gap()
    gaps = find_gaps(t)
    assert len(gaps) == 1
    k, dt = gaps[0]
    assert k == 400
    assert dt == pytest.approx(10.01, abs=1e-9)
    assert t[k] - t[k - 1] == dt


def test_find_gaps_threshold_in_periods() -> None:
    t = np.arange(100) * 0.01
    t[50:] += 0.03  # a step of 4 periods: not a gap at 5, a gap at 3
    assert find_gaps(t) == []
    assert [k for k, _ in find_gaps(t, 3.0)] == [50]
    jitter = np.cumsum(np.full(1000, 0.01) + np.random.default_rng(0).uniform(-0.004, 0.004, 1000))
    assert find_gaps(jitter) == []  # +-40 % jitter is not a gap


def test_find_gaps_bad_settings() -> None:
    with pytest.raises(SettingsError, match=r"max_gap_periods must be > 1"):
        find_gaps(np.arange(10.0), 0.5)


def test_segment_bounds() -> None:
    assert segment_bounds(10, []) == [(0, 10)]
    assert segment_bounds(10, [(3, 1.0), (7, 2.0)]) == [(0, 3), (3, 7), (7, 10)]


def test_split_at_gaps() -> None:
    log = static_log(10.0)
    t = log.t_s.copy()
    t[300:] += 10.0
    t[700:] += 5.0
    gapped = type(log)(t, log.gyro_b_radps, log.accel_b_mps2, log.meta)
    parts = split_at_gaps(gapped)
    assert [len(p) for p in parts] == [300, 400, 300]
    assert [p.meta["segment"] for p in parts] == [1, 2, 3]
    assert parts[1].meta["segment_span_s"] == (t[300], t[699])
    np.testing.assert_array_equal(np.concatenate([p.t_s for p in parts]), t)
    assert split_at_gaps(log) == [log]


def test_split_drops_single_sample_segments() -> None:
    log = static_log(2.0)
    t = log.t_s.copy()
    t[100:] += 3.0
    t[101:] += 3.0  # sample 100 alone between two gaps
    parts = split_at_gaps(type(log)(t, log.gyro_b_radps, log.accel_b_mps2, log.meta))
    assert [len(p) for p in parts] == [100, 99]
