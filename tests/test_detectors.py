"""The selectable rest detectors (paper Alg. 1, std+mean, Skog et al.'s SHOE, ARED, MAG): what each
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
    """At rest each statistic's expected value is ~1/9 of its threshold (std_factor 3): over 60 s
    of white noise (gyro 0.002 rad/s, accel 0.02 m/s^2) at most 0.1 % of the samples may be called
    motion."""
    still = _mask(static_log(60.0, seed=5), detector)
    assert still.mean() > 0.999


#: (motion, detectors that see it, detectors blind to it): the turn has no |f| change and no
#: variance, the shake no rotation and (to first order) no |f| change.
BLIND_SPOTS = [
    ("turn", {"std+mean", "shoe", "ared"}, {"std", "mag"}),
    ("shake", {"std", "std+mean", "shoe"}, {"ared", "mag"}),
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
