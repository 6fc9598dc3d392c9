"""Named settings for kinds of motion (``--preset`` in the CLI).

``quad`` is the paper's setting (a quadrotor at rest for whole periods; Alg. 1 window n = 30
samples at 100 Hz). ``foot`` is for a foot-mounted IMU, at rest only during each stance
(0.2-0.5 s) and with impacts: a short window, short runs and looser thresholds, and no
accelerometer bias from poses (stances are short and shaken by the impacts; on the short walk it
estimated an implausible 0.35 m/s^2).

Its method is ``eskf``, with four changes for a stance (:data:`FOOT_ESKF`):

* no velocity gate (``rest_force_after_s=0``): a detected stance is a zero-velocity update, as
  in every foot-mounted INS (and in ``kf-zvc``). The filter's velocity covariance after a swing
  (up to 11 rad/s, heel strikes) is too small to judge it: with the gate the x-io walks close
  their loops at 10.1 m / 12.5 m. The stillness test still applies; a block that passes it is
  forced, so its zero-rate, rest-gravity (and, if enabled, position-hold) updates skip their
  gates too, and so would rotor-drag updates with ``--drag``.
* a zero-rate update floor of 0.05 rad/s, a quarter of the detector's 0.2 rad/s floor: a foot
  at stance rolls on its sole, so its rate is not the gyro bias at the static period's noise
  level. With the quadrotor's 1e-4 rad/s (or 0.01) the bias absorbs the stances' roll and the
  loops end 8-30 m off; 0.2 rad/s, or no zero-rate update, gives the same as 0.05.
* a rest-gravity floor of 0.5 m/s^2 for the same reason (the impacts ring through the stance;
  with the quadrotor's 0.005 m/s^2: 16.9 m / 1683 m).
* no gyro scale-factor noise (``gyro_scale_std=0``; the quadrotor's 0.002 would add 0.2 % of
  about a radian of swing per step as attitude noise): 0.206 m / 0.922 m with it.

Chosen on the x-io Gait-Tracking walks (``../shared/data``), the only foot-mounted logs here:
loop closure 0.145 m / 0.496 m (short / long walk; ``kf-zvc`` with the same detector 0.93 m /
0.86 m; the authors' own method 0.082 m / 0.421 m). The one-at-a-time sensitivity of these and
of the detector's settings is in docs/paper.md ("Foot-mounted walks").

No turn-in-place updates (``turn_rest=False``): those go through the velocity gate this preset
switches off as unable to judge a stance after a swing, and one turn sample would cost a whole
stance block its zero-rate update. (On: 0.145 m / 0.476 m.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.kalman.eskf import EskfSettings
from imunav.records import ImuLog
from imunav.runs import run_bounds
from imunav.settings import NavSettings
from imunav.stationary import StationarySettings
from imunav.zvc import ZvcSettings

#: The error-state filter at a stance (see the module docstring for each choice).
FOOT_ESKF = EskfSettings(
    rest_force_after_s=0.0,
    zero_rate_floor_radps=0.05,
    gravity_floor_mps2=0.5,
    turn_rest=False,
    gyro_scale_std=0.0,
)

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
        eskf=FOOT_ESKF,
    ),
}


def get_preset(name: str) -> NavSettings:
    """The settings called ``name``; SettingsError lists the known ones otherwise."""
    try:
        return PRESETS[name]
    except KeyError:
        raise SettingsError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}") from None


@dataclass(frozen=True)
class GaitSettings:
    """What makes a log a walk on a foot-mounted IMU (:func:`choose_preset`).

    Heel strikes: peaks of |f| above ``impact_mps2`` at least ``min_spacing_s`` apart, at least
    ``min_impacts`` of them at a cadence within ``cadence_per_s``; and stances: at least
    ``min_stances`` quiet runs (``quiet_window_s`` means of |w| below ``quiet_rate_radps`` and
    of | |f| - g | below ``quiet_accel_mps2``) lasting ``stance_s``. Measured on ``../shared/data``:
    the x-io walks have 31 / 70 impacts above 3 g at 0.74 / 0.99 per s and 15 / 36 stances; the
    ANSFL quadrotor flights (rotor vibration, std of |f| ~3 m/s^2) at most 5 impacts, 0.11 per s;
    EuRoC, PX4, the ground robots and the simulated flights none.
    """

    impact_mps2: float = 3.0 * STANDARD_GRAVITY_MPS2
    min_spacing_s: float = 0.3
    min_impacts: int = 8
    cadence_per_s: tuple[float, float] = (0.3, 3.5)
    quiet_window_s: float = 0.05
    quiet_rate_radps: float = 1.0
    quiet_accel_mps2: float = 2.0
    stance_s: tuple[float, float] = (0.1, 1.0)
    min_stances: int = 5


def _stances(log: ImuLog, s: GaitSettings, dt: float, g: float) -> int:
    """How many quiet runs of the log last a stance."""
    n = max(1, round(s.quiet_window_s / dt))
    m = len(log) // n
    if m == 0:
        return 0
    rate = np.linalg.norm(log.gyro_b_radps[: m * n], axis=1).reshape(m, n).mean(axis=1)
    force = np.linalg.norm(log.accel_b_mps2[: m * n], axis=1).reshape(m, n).mean(axis=1)
    quiet = (rate < s.quiet_rate_radps) & (np.abs(force - g) < s.quiet_accel_mps2)
    runs = run_bounds(quiet)
    lengths_s = (runs[:, 1] - runs[:, 0]) * n * dt
    return int(np.count_nonzero((lengths_s >= s.stance_s[0]) & (lengths_s <= s.stance_s[1])))


def choose_preset(log: ImuLog, settings: GaitSettings = GaitSettings()) -> tuple[str, str]:
    """``("foot", why)`` when the log shows a gait (heel strikes at a walking cadence and short
    stances), else ``("quad", why)``: the preset the CLI uses when ``--preset`` is not given."""
    from scipy.signal import find_peaks

    if len(log) < 3:
        return "quad", "too few samples to look for a gait"
    dt = float(np.median(np.diff(log.t_s)))
    duration_s = float(log.t_s[-1] - log.t_s[0])
    force = np.linalg.norm(log.accel_b_mps2, axis=1)
    peaks, _ = find_peaks(
        force, height=settings.impact_mps2, distance=max(1, round(settings.min_spacing_s / dt))
    )
    cadence = peaks.size / duration_s if duration_s > 0 else 0.0
    g = float(np.median(force))
    stances = _stances(log, settings, dt, g)
    facts = (
        f"{peaks.size} impacts above {settings.impact_mps2 / STANDARD_GRAVITY_MPS2:.1f} g "
        f"({cadence:.2f} per s), "
        f"{stances} stances of {settings.stance_s[0]:g}-{settings.stance_s[1]:g} s"
    )
    lo, hi = settings.cadence_per_s
    if peaks.size >= settings.min_impacts and lo <= cadence <= hi and stances >= settings.min_stances:
        return "foot", f"a gait: {facts}"
    return "quad", f"no gait: {facts}"
