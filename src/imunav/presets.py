"""Named settings for kinds of motion (``--preset`` in the CLI).

``quad`` is the paper's setting (a quadrotor at rest for whole periods; Alg. 1 window n = 30
samples at 100 Hz). ``foot`` is for a foot-mounted IMU, at rest only during each stance
(0.2-0.5 s) and with impacts: a short window, short runs and looser thresholds, and no
accelerometer bias from poses (stances are short and shaken by the impacts; on the short walk it
estimated an implausible 0.35 m/s^2). Chosen on the x-io Gait-Tracking walks (``../shared/data``):
loop closure 0.93 m / 0.86 m (short / long walk) against 3.4 m / 109 m with ``quad``; the
authors' own method reaches 0.082 m / 0.421 m.
"""

from __future__ import annotations

from dataclasses import replace

from imunav.errors import SettingsError
from imunav.settings import NavSettings
from imunav.stationary import StationarySettings
from imunav.zvc import ZvcSettings

PRESETS: dict[str, NavSettings] = {
    "quad": NavSettings(),
    "foot": replace(
        NavSettings(),
        stationary=StationarySettings(
            window_s=0.1,
            min_stationary_s=0.05,
            std_factor=10.0,
            mean_factor=10.0,
            gyro_floor_radps=0.2,
            accel_floor_mps2=1.0,
        ),
        zvc=ZvcSettings(pose_accel_bias=False),
    ),
}


def get_preset(name: str) -> NavSettings:
    """The settings called ``name``; SettingsError lists the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise SettingsError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}") from None
