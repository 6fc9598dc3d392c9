"""The selectable rest detectors (paper Alg. 1, std+mean, Skog et al.'s SHOE, ARED, MAG, the graph
detector MBGTD): what each
statistic sees and where it is blind, on signals with a known answer.

The kernel's agreement with the numpy oracle for every detector is in test_pipeline_oracle.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from helpers import static_log
from imunav import ImuLog
from imunav.calibrate import calibrate
from imunav.errors import ImuNavWarning, SettingsError
from imunav.pipeline import navigate
from imunav.settings import NavSettings
from imunav.stationary import DETECTORS, StationarySettings, detect_stationary

#: The moving segment of the test logs: 3-6 s of a 9 s log at 100 Hz.
MOVE = slice(300, 600)
#: Samples left out at each end of the move: a centred 0.3 s window straddles the edge for 15.
EDGE = 20


def _mask(log: ImuLog, detector: str) -> np.ndarray:
    cal = calibrate(log)
    return detect_stationary(
        log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal, StationarySettings(detector=detector)
    )


def _with_motion(kind: str) -> ImuLog:
    log = static_log(9.0, seed=7)
    gyro, accel = np.array(log.gyro_b_radps), np.array(log.accel_b_mps2)
    t = log.t_s[MOVE]
    if kind == "turn":  # a steady yaw turn in place at 0.3 rad/s: |f| stays g
        gyro[MOVE, 2] += 0.3
    else:  # "shake": a 2 Hz horizontal oscillation of 0.5 m/s^2, no rotation (|f| - g < 0.013)
        accel[MOVE, 0] += 0.5 * np.sin(2 * np.pi * 2.0 * (t - t[0]))
    return ImuLog(log.t_s, gyro, accel)


@pytest.mark.parametrize("detector", DETECTORS)
def test_white_noise_at_rest_is_rest(detector: str) -> None:
    """At rest each of Skog's statistics is ~1/9 of its threshold and mbgtd's ~0.5 of its 1.5
    (std_factor 3; its p99.9 ~ 1.0): over 60 s
    of white noise (gyro 0.002 rad/s, accel 0.02 m/s^2) at most 0.1 % of the samples may be called
    motion."""
    still = _mask(static_log(60.0, seed=5), detector)
    assert still.mean() > 0.999


#: (motion, detectors that see it, detectors blind to it): the turn has no |f| change and no
#: variance, the shake no rotation and (to first order) no |f| change.
BLIND_SPOTS = [
    ("turn", {"std+mean", "shoe", "ared"}, {"std", "mag", "mbgtd"}),
    ("shake", {"std", "std+mean", "shoe", "mbgtd"}, {"ared", "mag"}),
]


@pytest.mark.parametrize(("kind", "see", "blind"), BLIND_SPOTS)
def test_each_detector_sees_what_its_statistic_measures(kind: str, see: set[str], blind: set[str]) -> None:
    log = _with_motion(kind)
    inner = slice(MOVE.start + EDGE, MOVE.stop - EDGE)
    for detector in DETECTORS:
        still = _mask(log, detector)
        assert still[:250].mean() > 0.99, detector  # the rest before is rest
        share = float(still[inner].mean())
        if detector in see:
            assert share == 0.0, f"{detector} called {share:.0%} of the {kind} rest"
        else:
            assert detector in blind
            assert share > 0.9, f"{detector} saw the {kind} ({share:.0%} rest): not the blind spot documented"


def test_unknown_detector_is_a_settings_error() -> None:
    with pytest.raises(SettingsError, match="detector must be one of std, std"):
        StationarySettings(detector="glrt")  # type: ignore[arg-type]


def test_a_chosen_detector_drives_the_rest_updates() -> None:
    """kf-zvc's ZUPT follows the chosen detector: on the turn, Alg. 1's std test alone calls the
    turn rest (and the plausibility check says the output may be frozen); SHOE does not. The
    error-state filter gets the same candidates, and its stillness gate rejects them."""
    log = _with_motion("turn")
    inner = slice(MOVE.start + EDGE, MOVE.stop - EDGE)
    std = NavSettings(stationary=StationarySettings(detector="std"))
    shoe = NavSettings(stationary=StationarySettings(detector="shoe"))
    with pytest.warns(ImuNavWarning, match="taken as at rest, yet the log moves"):
        fooled = navigate(log, "kf-zvc", std)
    assert fooled.stationary[inner].all()
    assert fooled.meta["detector"] == "std"
    assert not navigate(log, "kf-zvc", shoe).stationary[inner].any()
    gated = navigate(log, "eskf", std)
    assert not gated.stationary[inner].any()
    assert (
        gated.meta["eskf_updates"]["still_rejected"]
        > navigate(log, "eskf", shoe).meta["eskf_updates"]["still_rejected"]
    )


def _offset_log(axis: int, offset: float, *, force: bool) -> ImuLog:
    """3 s of near-noiseless rest, then a constant offset on one gyro axis or on the z specific force."""
    log = static_log(
        8.0, seed=1, gyro_noise=1e-5, accel_noise=1e-4, gyro_bias=(0, 0, 0), accel_bias=(0, 0, 0)
    )
    gyro, accel = np.array(log.gyro_b_radps), np.array(log.accel_b_mps2)
    after = log.t_s >= 4.0
    (accel if force else gyro)[after, axis] += offset
    return ImuLog(log.t_s, gyro, accel)


#: (detector, gyro offset or |f| offset, the offset at which the statistic reaches its threshold):
#: with noise 1e-5 rad/s and 1e-4 m/s^2 the thresholds are the floors (gyro 0.005 rad/s, accel
#: 0.03 m/s^2, |f| - g 0.03 m/s^2), so ARED = r^2/th_g^2 < 3, SHOE = r^2/th_g^2 < 6 (a rate) or
#: d^2/th_f^2 < 6 (|f| - g = d along gravity), MAG = d^2/th_norm^2 < 1: the constants /3, /6, /1.
CLOSED_FORM = [
    ("ared", False, np.sqrt(3) * 0.005),
    ("shoe", False, np.sqrt(6) * 0.005),
    ("shoe", True, np.sqrt(6) * 0.03),
    ("mag", True, 0.03),
]


@pytest.mark.parametrize(("detector", "force", "edge"), CLOSED_FORM)
def test_statistics_cross_their_threshold_where_the_formula_says(
    detector: str, force: bool, edge: float
) -> None:
    axis = 2 if force else 0
    for factor, rest in ((0.97, True), (1.03, False)):
        log = _offset_log(axis, factor * edge, force=force)
        cal = calibrate(log, (0.0, 3.0))
        still = detect_stationary(
            log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal, StationarySettings(detector=detector)
        )
        inner = still[(log.t_s > 4.5) & (log.t_s < 7.5)]
        assert inner.all() if rest else not inner.any(), (detector, factor)


@pytest.mark.parametrize("factor", [0.97, 1.03])
def test_graph_statistic_crosses_its_threshold_at_a_step_of_one_and_a_half_thresholds(factor: float) -> None:
    """MBGTD sees a change of f inside the window, not its level: a step of d in the z specific
    force at 4 s gives T = d / th at the split on the step (noise 1e-4 m/s^2 against the 0.03 m/s^2
    floor: T moves by ~0.005), so rest everywhere below 1.5 thresholds; above, motion while the
    step is in the window's middle half, and rest again once the window is past it (a constant
    offset is rest, unlike for mag)."""
    edge = 1.5 * 0.03
    log = _offset_log(2, factor * edge, force=True)
    cal = calibrate(log, (0.0, 3.0))
    s = StationarySettings(detector="mbgtd")
    trailing = detect_stationary(log.t_s, log.gyro_b_radps, log.accel_b_mps2, cal, s, centered=False)
    # trailing window of 30 samples, q = 7: the step is at a split for samples 406 .. 422
    assert trailing[(log.t_s > 4.5) & (log.t_s < 7.5)].all()
    across = trailing[(log.t_s > 4.085) & (log.t_s < 4.215)]
    assert across.all() if factor < 1.0 else not across.any()


@pytest.mark.filterwarnings("ignore:.*taken as at rest, yet the log moves")  # mag calls the turn rest
@pytest.mark.parametrize("detector", ["shoe", "mag"])
@pytest.mark.parametrize("method", ["kf-zvc", "eskf"])
def test_navigator_with_a_skog_detector_equals_batch_causal(detector: str, method: str) -> None:
    from helpers import feed_in_chunks
    from imunav.streaming import Navigator

    log = _with_motion("turn")
    s = NavSettings(stationary=StationarySettings(detector=detector))
    ref = navigate(log, method, s, causal=True)
    parts = feed_in_chunks(Navigator(method, s), log, 2, 300)
    done = np.concatenate([p.calibrated for p in parts])
    still = np.concatenate([p.stationary for p in parts])
    pos = np.concatenate([p.pos_w_m for p in parts])
    assert done.sum() > 500
    # the same kernels on the same samples: bit for bit
    np.testing.assert_array_equal(still[done], ref.stationary[done])
    np.testing.assert_array_equal(pos[done], ref.pos_w_m[done])
