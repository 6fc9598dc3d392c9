"""The streaming Navigator gives navigate(log, causal=True)'s numbers, sample by sample or by chunks."""

from __future__ import annotations

import numpy as np
import pytest

from fastlogs import rest_motion_log
from helpers import feed_in_chunks
from imunav.errors import CalibrationError, RecordError, SettingsError
from imunav.pipeline import navigate
from imunav.streaming import NavChunk, Navigator

FIELDS = ("pos_w_m", "vel_w_mps", "euler_rad", "stationary", "unaided_s", "pos_std_m", "valid")


def _concat(chunks: list[NavChunk]) -> NavChunk:
    return NavChunk(*(np.concatenate(parts) for parts in zip(*chunks, strict=True)))


@pytest.mark.parametrize("jitter", [0.0, 0.2])
@pytest.mark.parametrize("method", ["kf-zvc", "kf", "eskf"])
def test_chunks_equal_batch_causal(jitter: float, method: str) -> None:
    log = rest_motion_log(60_000, seed=4, jitter=jitter)
    ref = navigate(log, method, causal=True)
    nav = Navigator(method)
    out = _concat(feed_in_chunks(nav, log, 1, 3000))
    n_uncal = int((~out.calibrated).sum())
    assert 0 < n_uncal < 12_000
    assert out.calibrated[n_uncal:].all()
    assert np.isnan(out.pos_w_m[:n_uncal]).all()
    assert not out.stationary[:n_uncal].any()
    back = nav.backfill()
    assert back is not None
    assert back.t_s.size == n_uncal
    assert nav.calibration is not None
    assert ref.calibration is not None
    assert nav.calibration.stop_s == ref.calibration.stop_s
    for f in FIELDS:
        # the same kernel on the same buffer: bit for bit
        np.testing.assert_array_equal(getattr(out, f)[n_uncal:], getattr(ref, f)[n_uncal:])
        np.testing.assert_array_equal(getattr(back, f), getattr(ref, f)[:n_uncal])
    assert out.pos_w_m[-1].any()


@pytest.mark.parametrize("method", ["kf-zvc", "eskf"])
def test_per_sample_updates_equal_batch_causal(method: str) -> None:
    log = rest_motion_log(16_000, seed=5)
    ref = navigate(log, method, causal=True)
    nav = Navigator(method)
    states = [
        nav.update(t, w, f) for t, w, f in zip(log.t_s, log.gyro_b_radps, log.accel_b_mps2, strict=True)
    ]
    flags = np.array([s.calibrated for s in states])
    n_uncal = int((~flags).sum())
    assert flags[n_uncal:].all()
    assert n_uncal > 0
    back = nav.backfill()
    assert back is not None
    assert back.t_s.size == n_uncal
    for f in ("pos_w_m", "vel_w_mps", "euler_rad", "unaided_s", "pos_std_m", "valid"):
        got = np.array([getattr(s, f) for s in states[n_uncal:]])
        np.testing.assert_array_equal(got, getattr(ref, f)[n_uncal:])
        np.testing.assert_array_equal(getattr(back, f), getattr(ref, f)[:n_uncal])
    np.testing.assert_array_equal([s.stationary for s in states[n_uncal:]], ref.stationary[n_uncal:])
    assert states[-1].t_s == log.t_s[-1]
    assert states[-1].pos_w_m.shape == (3,)


def test_memory_stays_bounded_after_calibration() -> None:
    log = rest_motion_log(30_000, seed=6)
    nav = Navigator("kf-zvc")
    nav.update_many(log.t_s[:15_000], log.gyro_b_radps[:15_000], log.accel_b_mps2[:15_000])
    assert nav.calibrated
    size = nav._state.size  # type: ignore[union-attr]
    nav.update_many(log.t_s[15_000:], log.gyro_b_radps[15_000:], log.accel_b_mps2[15_000:])
    assert nav._state.size == size  # type: ignore[union-attr]
    assert nav._n_buf == 0


def test_long_rest_calibrates_at_the_maximum_duration() -> None:
    log = rest_motion_log(14_000, seed=7, rest_s=20.0)  # at rest for 14 s
    nav = Navigator("kf-zvc")
    for k in range(12_000):
        state = nav.update(log.t_s[k], log.gyro_b_radps[k], log.accel_b_mps2[k])
    assert state.calibrated
    assert state.stationary
    assert nav.calibration is not None
    assert nav.calibration.stop_s <= 10.0


def test_bad_input_is_rejected() -> None:
    log = rest_motion_log(12_000, seed=8)
    nav = Navigator("kf-zvc")
    nav.update_many(log.t_s[:11_000], log.gyro_b_radps[:11_000], log.accel_b_mps2[:11_000])
    with pytest.raises(RecordError, match="increasing"):
        nav.update(log.t_s[100], log.gyro_b_radps[0], log.accel_b_mps2[0])
    with pytest.raises(RecordError, match="non-finite"):
        nav.update(log.t_s[11_000], np.array([np.nan, 0.0, 0.0]), log.accel_b_mps2[0])
    with pytest.raises(RecordError, match="shape"):
        nav.update_many(log.t_s[11_000:11_010], log.gyro_b_radps[:5], log.accel_b_mps2[:10])
    with pytest.raises(SettingsError):
        Navigator("no-such-method")


def test_rejected_samples_leave_no_trace() -> None:
    """After rejected updates the navigator gives exactly what it gives without them."""
    log = rest_motion_log(12_000, seed=8)
    ref = Navigator("kf-zvc")
    ref.update_many(log.t_s, log.gyro_b_radps, log.accel_b_mps2)
    nav = Navigator("kf-zvc")
    nav.update_many(log.t_s[:11_000], log.gyro_b_radps[:11_000], log.accel_b_mps2[:11_000])
    for bad in (
        lambda: nav.update(log.t_s[100], log.gyro_b_radps[0], log.accel_b_mps2[0]),
        lambda: nav.update(log.t_s[11_000], np.array([np.nan, 0.0, 0.0]), log.accel_b_mps2[0]),
        lambda: nav.update(log.t_s[11_000], np.zeros(2), log.accel_b_mps2[0]),
        lambda: nav.update_many(log.t_s[11_000:11_010], log.gyro_b_radps[:5], log.accel_b_mps2[:10]),
    ):
        with pytest.raises(RecordError):
            bad()
    a = nav.update_many(log.t_s[11_000:], log.gyro_b_radps[11_000:], log.accel_b_mps2[11_000:])
    b = Navigator("kf-zvc")
    b.update_many(log.t_s[:11_000], log.gyro_b_radps[:11_000], log.accel_b_mps2[:11_000])
    want = b.update_many(log.t_s[11_000:], log.gyro_b_radps[11_000:], log.accel_b_mps2[11_000:])
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(a, f), getattr(want, f))


@pytest.mark.parametrize(
    "gyro",
    [np.array([0.0, 0.0, 5.0])[:2], np.zeros(4), np.zeros((1, 3)), np.zeros((3, 1)), [0.0, 0.0], "abc", None],
)
def test_update_checks_shapes_before_and_after_calibration(gyro: object) -> None:
    """A (2,) gyro made the kernel read the 8 bytes after it; a (4,) one was cut to (3,)."""
    log = rest_motion_log(12_000, seed=8)
    for n in (10, 11_000):  # while calibrating, and after
        nav = Navigator("kf-zvc")
        nav.update_many(log.t_s[:n], log.gyro_b_radps[:n], log.accel_b_mps2[:n])
        with pytest.raises(RecordError, match="gyro_b_radps"):
            nav.update(log.t_s[n], gyro, log.accel_b_mps2[n])  # type: ignore[arg-type]
        with pytest.raises(RecordError, match="accel_b_mps2"):
            nav.update(log.t_s[n], log.gyro_b_radps[n], gyro)  # type: ignore[arg-type]


def test_update_takes_any_layout_of_three_numbers() -> None:
    """Strided, read-only, big-endian, float32 and list inputs give the numbers of plain arrays."""
    log = rest_motion_log(12_000, seed=8)
    navs = [Navigator("kf-zvc") for _ in range(6)]
    for nav in navs:
        nav.update_many(log.t_s[:11_000], log.gyro_b_radps[:11_000], log.accel_b_mps2[:11_000])
    wide = np.zeros((log.t_s.size, 9))
    wide[:, ::3] = log.gyro_b_radps  # every third column: a strided view
    frozen = np.array(log.accel_b_mps2)
    frozen.flags.writeable = False

    def variants(k: int) -> list[tuple[object, object]]:
        g, f = log.gyro_b_radps[k], log.accel_b_mps2[k]
        return [
            (np.array(g), np.array(f)),
            (wide[k, ::3], frozen[k]),
            (g.astype(">f8"), f.astype(">f8")),
            (g.tolist(), tuple(f.tolist())),
            (g.astype(np.float32), f.astype(np.float32)),
            (np.asfortranarray(g), f.copy()),
        ]

    for k in range(11_000, 11_200):
        states = [nav.update(log.t_s[k], g, f) for nav, (g, f) in zip(navs, variants(k), strict=True)]  # type: ignore[arg-type]
        for st in states[1:4] + states[5:]:
            np.testing.assert_array_equal(st.pos_w_m, states[0].pos_w_m)
            np.testing.assert_array_equal(st.pos_std_m, states[0].pos_std_m)
    # float32 inputs are rounded to float32 first: the same to float32 precision
    np.testing.assert_allclose(states[4].euler_rad, states[0].euler_rad, atol=1e-6)


def test_nan_while_calibrating_is_refused_at_once() -> None:
    """A NaN before calibration was reported ~59 samples later, and then every update raised."""
    log = rest_motion_log(12_000, seed=8)
    nav = Navigator("kf-zvc")
    nav.update_many(log.t_s[:50], log.gyro_b_radps[:50], log.accel_b_mps2[:50])
    with pytest.raises(RecordError, match="non-finite"):
        nav.update(log.t_s[50], np.array([np.nan, 0.0, 0.0]), log.accel_b_mps2[50])
    out = nav.update_many(log.t_s[50:], log.gyro_b_radps[50:], log.accel_b_mps2[50:])
    assert out.calibrated[-1]
    np.testing.assert_array_equal(
        out.pos_w_m[-1],
        Navigator("kf-zvc").update_many(log.t_s, log.gyro_b_radps, log.accel_b_mps2).pos_w_m[-1],
    )


def test_motion_at_the_start_raises_calibration_error() -> None:
    log = rest_motion_log(4_000, seed=9, rest_s=0.0)
    g = np.array(log.gyro_b_radps)
    g += np.random.default_rng(0).normal(0.0, 0.2, g.shape)  # shaking: not quiet
    nav = Navigator("kf-zvc")
    with pytest.raises(CalibrationError):
        nav.update_many(log.t_s, g, log.accel_b_mps2)
