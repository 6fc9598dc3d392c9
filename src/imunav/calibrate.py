"""Static calibration: bias mu_0, noise covariances, levelling, local gravity (paper §2.2-2.3, §3.1).

The paper records the sensor at rest first and uses 200 samples (2 s at 100 Hz) of it for the
gyro bias (mu_0 of Alg. 2) and the noise covariances cov(omega_i), cov(a_i) of eq. (7) and (11).
We find that static period automatically at the start of the log (or take one given in seconds):

1. the first ``min_duration_s`` must be quiet by absolute limits (else: no static period);
2. the period then grows while the paper's own stationary test (Alg. 1, causal window, with
   thresholds from step 1's noise) still says "at rest", up to ``max_duration_s``; the last
   window before motion was detected is dropped so no motion leaks into the bias.

Roll and pitch come from the mean specific force (levelling); yaw is 0 by the world-frame
convention; the gravity magnitude is that of the mean specific force, so the accelerometer's
bias along gravity is absorbed (an IMU alone cannot separate the two).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imunav.errors import CalibrationError, SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, level_from_specific_force
from imunav.records import ASSUMED_CALIBRATION_SAMPLES, Calibration, ImuLog
from imunav.stationary import StationarySettings, detect_stationary, window_samples


@dataclass(frozen=True)
class StaticSettings:
    """How the static period is found.

    Attributes
    ----------
    min_duration_s : float
        Shortest usable static period, s.
    max_duration_s : float
        Longest static period used, s (more samples give a better bias; the paper used 2 s).
    max_gyro_std_radps : float
        Absolute quietness limit of the first ``min_duration_s`` (per axis std).
    max_accel_std_mps2 : float
        Same for the accelerometer (a quadrotor on the ground with rotors running: ~0.3-0.7 m/s^2;
        EuRoC V1_01 gyro std at rest is ~0.06 rad/s).
    gravity_range_mps2 : (float, float)
        Plausible |mean specific force| at rest; outside it the units are probably wrong.
    detector : StationarySettings
        The test that decides where the static period ends.
    """

    min_duration_s: float = 0.5
    max_duration_s: float = 10.0
    max_gyro_std_radps: float = 0.1
    max_accel_std_mps2: float = 1.0
    gravity_range_mps2: tuple[float, float] = (8.8, 10.8)
    detector: StationarySettings = field(
        default_factory=lambda: StationarySettings(detector="std+mean", min_stationary_s=0.0)
    )

    def __post_init__(self) -> None:
        if not 0 < self.min_duration_s <= self.max_duration_s:
            raise SettingsError(
                f"need 0 < min_duration_s <= max_duration_s, got {self.min_duration_s}, {self.max_duration_s}"
            )


#: Variance floor, (unit)^2: a clean simulated or coarsely quantised signal has zero variance at
#: rest, which would make the filters' R = cov(.) zero and their innovations undefined.
VARIANCE_FLOOR = 1e-12

HOW_TO_GIVE = "give a static period (CLI --static START:END in seconds)"


def _stats(log: ImuLog, lo: int, hi: int) -> Calibration:
    gyro = log.gyro_b_radps[lo:hi]
    accel = log.accel_b_mps2[lo:hi]
    accel_mean = accel.mean(axis=0)
    return Calibration(
        start_s=float(log.t_s[lo]),
        stop_s=float(log.t_s[hi - 1]),
        n_samples=hi - lo,
        gyro_bias_b_radps=gyro.mean(axis=0),
        gyro_var_b=np.maximum(gyro.var(axis=0, ddof=1), VARIANCE_FLOOR),
        accel_mean_b_mps2=accel_mean,
        accel_var_b=np.maximum(accel.var(axis=0, ddof=1), VARIANCE_FLOOR),
        gravity_mps2=float(np.linalg.norm(accel_mean)),
        euler0_rad=level_from_specific_force(accel_mean),
    )


def _accel_units_hint(log: ImuLog) -> str:
    """Where to look for a wrong accelerometer unit: the flag only where a flag can change it."""
    units = log.meta.get("units", {}) or {}
    origin = (log.meta.get("units_source", {}) or {}).get("accel")
    if origin == "header":
        return f"the header says {units.get('accel')}: is the file right?"
    if origin in {"message", "ulog"}:
        return f"the {origin} format fixes m/s^2: is the recording right?"
    return "are the accelerometer units right (--accel-units m/s2|g)?"


def _check_quiet(log: ImuLog, lo: int, hi: int, settings: StaticSettings, what: str) -> None:
    gyro_std = log.gyro_b_radps[lo:hi].std(axis=0)
    accel_std = log.accel_b_mps2[lo:hi].std(axis=0)
    g = float(np.linalg.norm(log.accel_b_mps2[lo:hi].mean(axis=0)))
    lo_g, hi_g = settings.gravity_range_mps2
    if not lo_g <= g <= hi_g:
        raise CalibrationError(
            f"{what}: mean specific force is {g:.3f} m/s^2, not gravity ({lo_g}-{hi_g}); "
            + _accel_units_hint(log)
            + " Or "
            + HOW_TO_GIVE
        )
    if np.any(gyro_std > settings.max_gyro_std_radps):
        raise CalibrationError(
            f"{what}: gyro std {np.max(gyro_std):.4f} rad/s > {settings.max_gyro_std_radps} (moving); "
            + HOW_TO_GIVE
        )
    if np.any(accel_std > settings.max_accel_std_mps2):
        raise CalibrationError(
            f"{what}: accelerometer std {np.max(accel_std):.3f} m/s^2 > {settings.max_accel_std_mps2} "
            "(moving); " + HOW_TO_GIVE
        )


def check_not_turning(log: ImuLog, lo: int, hi: int, what: str) -> None:
    """Raise CalibrationError when the "static" period ``[lo, hi)`` is a slow turn, not a rest.

    At rest the gyro mean is the bias and gravity stays put in the body frame. If the gyro mean is
    instead a real turn of rate w, gravity seen by the accelerometer turns by ``|w x g| / g * T``
    over the period. So: when that predicted angle is well above what the accelerometer noise can
    show (10 sigma of the direction of a mean over a fifth of the period, and 0.02 rad) and the
    observed turn of gravity between the first and the last fifth is more than half of it, the
    sensor was moving. A turn about gravity itself (pure yaw) does not move gravity and cannot be
    told from a bias by an IMU alone.
    """
    n = hi - lo
    m = max(2, n // 5)
    if n < 10:
        return
    t = log.t_s[lo:hi]
    accel = log.accel_b_mps2[lo:hi]
    gyro_mean = log.gyro_b_radps[lo:hi].mean(axis=0)
    g_first, g_last = accel[:m].mean(axis=0), accel[-m:].mean(axis=0)
    g_norm = float(np.linalg.norm(g_first))
    if g_norm == 0.0:
        return
    span = float(np.mean(t[-m:]) - np.mean(t[:m]))
    predicted = float(np.linalg.norm(np.cross(gyro_mean, g_first / g_norm))) * span
    cos = float(np.dot(g_first, g_last) / (g_norm * np.linalg.norm(g_last)))
    observed = float(np.arccos(np.clip(cos, -1.0, 1.0)))
    noise = float(np.sqrt(np.mean(accel.var(axis=0, ddof=1)))) / (g_norm * np.sqrt(m))
    if predicted > max(0.02, 10.0 * noise) and observed > 0.5 * predicted:
        raise CalibrationError(
            f"{what}: the sensor is turning, not at rest: the gyro reads "
            f"{np.degrees(np.linalg.norm(gyro_mean)):.3g} deg/s and gravity turned by "
            f"{np.degrees(observed):.3g} deg in the body frame over {span:.3g} s "
            f"({np.degrees(predicted):.3g} deg expected from that rate); a bias would not turn it. "
            "Record a rest first or " + HOW_TO_GIVE
        )


def find_static_period(log: ImuLog, settings: StaticSettings = StaticSettings()) -> tuple[int, int]:
    """Index range [lo, hi) of the static period at the start of ``log``.

    Causal: the decision at sample k uses samples 0..k only, so the streaming navigator finds
    the same period as the batch pipeline.
    """
    t = log.t_s
    n_min = int(np.searchsorted(t, t[0] + settings.min_duration_s))
    if n_min >= t.size or log.duration_s <= settings.min_duration_s:
        rate = log.rate_hz
        unit = (
            f"; {t.size} samples at a median {rate:.3g} Hz is faster than any IMU: is the time unit right?"
            if rate > 20_000.0
            else ""
        )
        raise CalibrationError(
            f"log too short to calibrate: {log.duration_s:.3g} s ({t.size} samples); need more than "
            f"{settings.min_duration_s:g} s at rest at the start{unit}"
        )
    if n_min < 10:
        raise CalibrationError(
            f"only {n_min} samples in the first {settings.min_duration_s:g} s (median rate "
            f"{log.rate_hz:.3g} Hz, log {log.duration_s:.3g} s long); the static period needs 10 or more: "
            "a rate this low is a time-unit mistake (check the time unit) "
            "or a log too sparse for IMU navigation"
        )
    _check_quiet(log, 0, n_min, settings, f"no static period in the first {settings.min_duration_s} s")
    ref = _stats(log, 0, n_min)
    n_max = int(np.searchsorted(t, t[0] + settings.max_duration_s))
    head = log.slice(0, n_max)
    still = detect_stationary(
        head.t_s, head.gyro_b_radps, head.accel_b_mps2, ref, settings.detector, centered=False
    )
    moving = np.flatnonzero(~still[n_min:])
    hi = n_max
    if moving.size:
        w = window_samples(t, settings.detector.window_s)
        hi = max(n_min, n_min + int(moving[0]) - w)
    check_not_turning(log, 0, hi, f"no static period at the start (0..{t[hi - 1] - t[0]:.3g} s)")
    return 0, hi


def calibrate(
    log: ImuLog,
    static: tuple[float, float] | None = None,
    settings: StaticSettings = StaticSettings(),
) -> Calibration:
    """Calibrate from the static period (found automatically, or ``static=(start_s, stop_s)``).

    Returns
    -------
    Calibration
        mu_0 (gyro bias), cov(omega_i), cov(a_i), mean specific force, gravity, initial attitude.

    Raises
    ------
    CalibrationError
        No usable static period; the message says how to give one.
    """
    if static is None:
        lo, hi = find_static_period(log, settings)
        return _stats(log, lo, hi)
    start_s, stop_s = static
    if not stop_s > start_s:
        raise CalibrationError(f"static period {start_s}:{stop_s} s is empty; give START < END")
    lo = int(np.searchsorted(log.t_s, start_s))
    hi = int(np.searchsorted(log.t_s, stop_s, side="right"))
    if hi - lo < 10:
        raise CalibrationError(
            f"static period {start_s}:{stop_s} s holds {hi - lo} samples of a log spanning "
            f"{log.t_s[0]:.3f}..{log.t_s[-1]:.3f} s; need at least 10"
        )
    what = f"the given static period {start_s}:{stop_s} s"
    _check_quiet(log, lo, hi, settings, what)
    check_not_turning(log, lo, hi, what)
    return _stats(log, lo, hi)


def with_accel_bias(calib: Calibration, accel_bias_b_mps2: np.ndarray) -> Calibration:
    """The calibration of the same static period once ``accel_bias_b_mps2`` is removed from the readings."""
    mean = calib.accel_mean_b_mps2 - accel_bias_b_mps2
    return Calibration(
        start_s=calib.start_s,
        stop_s=calib.stop_s,
        n_samples=calib.n_samples,
        gyro_bias_b_radps=calib.gyro_bias_b_radps,
        gyro_var_b=calib.gyro_var_b,
        accel_mean_b_mps2=mean,
        accel_var_b=calib.accel_var_b,
        gravity_mps2=float(np.linalg.norm(mean)),
        euler0_rad=level_from_specific_force(mean),
    )


def assumed_calibration(
    log: ImuLog, level_s: float, gyro_noise_radps_per_sqrt_hz: float, accel_noise_mps2_per_sqrt_hz: float
) -> Calibration:
    """A calibration for a log that does not start at rest (CLI ``--no-static``).

    Nothing measured the biases, so the gyro bias is zero; roll and pitch come from the mean
    specific force of the first ``level_s`` seconds (exact only if the body did not accelerate on
    average there: a hover, a cruise); gravity is standard; the noise variances are the given
    densities squared times the sample rate (|mean f| in motion is not g, so gravity is
    :data:`imunav.frames.STANDARD_GRAVITY_MPS2`) (a Kalibr imu.yaml, or MEMS-class defaults). Its
    "static period" is the first two samples: nothing is taken to be at rest.
    """
    t = log.t_s
    if len(log) < 3:
        raise CalibrationError(f"log too short to navigate: {len(log)} samples")
    if not (level_s > 0.0 and np.isfinite(level_s)):
        raise SettingsError(f"the levelling window must be > 0 s, got {level_s!r}")
    hi = max(2, int(np.searchsorted(t, t[0] + level_s, side="right")))
    mean = log.accel_b_mps2[:hi].mean(axis=0)
    fs = 1.0 / float(np.median(np.diff(t)))
    return Calibration(
        start_s=float(t[0]),
        stop_s=float(t[1]),
        n_samples=ASSUMED_CALIBRATION_SAMPLES,
        gyro_bias_b_radps=np.zeros(3),
        gyro_var_b=np.full(3, max(gyro_noise_radps_per_sqrt_hz**2 * fs, VARIANCE_FLOOR)),
        accel_mean_b_mps2=mean,
        accel_var_b=np.full(3, max(accel_noise_mps2_per_sqrt_hz**2 * fs, VARIANCE_FLOOR)),
        gravity_mps2=STANDARD_GRAVITY_MPS2,
        euler0_rad=level_from_specific_force(mean),
    )
