"""Plausibility checks of a navigation run: one-line warnings instead of silent nonsense.

:func:`plausibility_warnings` looks at a log and the trajectory made from it and returns one
message per implausible finding (``imunav.navigate`` emits each as an
:class:`~imunav.errors.ImuNavWarning` and keeps it in ``Trajectory.meta["warnings"]``):

1. gravity: |mean specific force| of the static period far from 9.81 m/s^2 (accelerometer scale or
   units, a bias along gravity, or a static period that was not static);
2. a handled calibration: the static period's accelerometer variance several times that of the
   quietest window of the same length anywhere in the log;
3. a frozen output: (nearly) every sample after the static period taken as at rest while the
   log shows motion (rest updates everywhere pin the solution to the start);
4. biases beyond a MEMS-class range: the final gyro bias estimate, the final accelerometer bias
   estimate of the filters and the accelerometer bias found from rest poses;
5. a refused rest (``eskf``): a long run of the detector's rest candidates that the filter's
   stillness or velocity test refused.

The checks never change the trajectory; they cost O(n) and bounded memory (chunks).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from imunav._numba import kernel
from imunav._types import FloatArray
from imunav.errors import SettingsError
from imunav.methods import METHODS
from imunav.records import Calibration, ImuLog, Trajectory

__all__ = ["PlausibilitySettings", "min_window_variance", "plausibility_warnings"]

#: Rows per chunk of the O(n) passes (memory stays bounded for 10^7-sample logs).
_CHUNK = 1 << 18


@dataclass(frozen=True)
class PlausibilitySettings:
    """Thresholds of the plausibility checks (:func:`plausibility_warnings`).

    Attributes
    ----------
    enabled : bool
        Run the checks at all.
    gravity_nominal_mps2, gravity_tolerance_mps2 : float
        Check 1: warn when the static period's gravity is outside nominal +- tolerance, m/s^2.
        Local gravity is 9.78-9.83 m/s^2 on Earth's surface; 0.3 m/s^2 is a 3 % scale error or a
        0.3 m/s^2 (30 mg) bias along gravity, far beyond both.
    calib_noise_factor : float
        Check 2: warn when the static period's accelerometer variance (mean over axes) exceeds this
        many times the lowest variance of any window of the log of the same length.
    noise_window_min_s : float
        Check 2: the windows are at least this long, s (and at least the static period's length).
    accel_noise_floor_mps2 : float
        Check 2: variances are compared no lower than this std squared, m/s^2 (a noise-free
        simulation or a coarsely quantised sensor has ~0 variance at rest; the ratio of two such
        numbers says nothing). MEMS accelerometers at 100-1000 Hz show 0.005-0.05 m/s^2 at rest.
    stationary_share_max : float
        Check 3 (methods with rest updates: kf-zvc, eskf): warn when at least this share of the
        samples after the static period is taken as at rest (``Trajectory.stationary``) while the
        log moves in them.
    motion_rate_factor, motion_rate_floor_radps : float
        Check 3: a sample moves when its gyro norm, static bias removed, exceeds this factor times
        the static period's gyro noise (norm of the per-axis std), and never less than the floor,
        rad/s (a noise-free gyro has ~0 std: its bias drift alone would count as motion).
    motion_accel_mps2 : float
        Check 3: a sample moves when |specific force| differs from gravity by more than this, m/s^2.
    motion_share_min : float
        Check 3: the log moves in the rest samples when more than this share of the samples after
        the static period is both taken as at rest and moving by either test.
    gyro_bias_max_radps : float
        Check 4: final gyro bias estimate norm above this, rad/s (0.1 rad/s = 5.7 deg/s: beyond the
        initial bias of most MEMS gyros, whose datasheets give 0.5-5 deg/s; a few consumer parts
        specify more, then raise it).
    accel_bias_max_mps2 : float
        Check 4: final accelerometer bias estimate norm above this, m/s^2 (0.5 m/s^2 = 50 mg;
        MEMS accelerometers: 10-80 mg per axis before calibration, a few mg after).
    refused_rest_max_s : float
        Check 5 (``eskf``): warn when the detector's rest candidates are refused by the filter
        for longer than this in one run, s. A refusal is right at an acceleration peak (tilted
        and steady: 1.8 s at most on the simulated minimum-jerk moves, 1.0 s on the 600 s
        flight); a longer one is as likely a rest the filter's attitude disagrees with, whose
        zero-velocity updates it then never makes (simulated 30-60 deg roll, seed 4: 3.0 s).
    """

    enabled: bool = True
    gravity_nominal_mps2: float = 9.81
    gravity_tolerance_mps2: float = 0.3
    # 4 in variance = 2 in std. For white noise the sample variance of N samples is
    # var * chi2(N-1)/(N-1): with N = 50 (0.5 s at 100 Hz, the shortest static period) the lowest of
    # the ~2e5 windows of a 10^7-sample log is at ~0.4 var, and the static period's own estimate
    # above 1.4 var once in 100 logs, a ratio of ~3.5 from noise alone at the worst; longer static
    # periods (the usual 2-10 s) shrink both to a ratio below 1.5. Handling the body (hand tremor,
    # 0.1-0.5 m/s^2) raises the variance of a MEMS accelerometer (0.005-0.05 m/s^2) 10-1000-fold.
    calib_noise_factor: float = 4.0
    noise_window_min_s: float = 0.5
    accel_noise_floor_mps2: float = 0.005
    stationary_share_max: float = 0.9
    motion_rate_factor: float = 10.0
    motion_rate_floor_radps: float = 0.02
    motion_accel_mps2: float = 1.0
    motion_share_min: float = 0.05
    gyro_bias_max_radps: float = 0.1
    accel_bias_max_mps2: float = 0.5
    refused_rest_max_s: float = 2.5

    def __post_init__(self) -> None:
        positive = (
            "gravity_nominal_mps2",
            "gravity_tolerance_mps2",
            "calib_noise_factor",
            "noise_window_min_s",
            "accel_noise_floor_mps2",
            "motion_rate_factor",
            "motion_rate_floor_radps",
            "motion_accel_mps2",
            "gyro_bias_max_radps",
            "accel_bias_max_mps2",
            "refused_rest_max_s",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise SettingsError(f"plausibility {name} must be a finite number > 0, got {value!r}")
        for name in ("stationary_share_max", "motion_share_min"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0 < value <= 1):
                raise SettingsError(f"plausibility {name} must be a share in (0, 1], got {value!r}")


def _chunks(n: int, size: int = _CHUNK) -> Iterator[slice]:
    for a in range(0, n, size):
        yield slice(a, min(n, a + size))


@kernel
def _min_window_variance_kernel(x: NDArray[np.float64], window: int, out: NDArray[np.float64]) -> None:
    """Sliding sums of the first and second moments of the three columns, re-centred and
    recomputed from the window every 2^16 starts (rounding never accumulates over a long log);
    out = (variance, start)."""
    n = x.shape[0]
    a0 = b0 = c0 = 0.0  # the reference row the sums are centred on
    sa = sb = sc = qa = qb = qc = 0.0
    best = np.inf
    at = 0
    inv_w = 1.0 / window
    inv = 1.0 / (3.0 * (window - 1))
    for a in range(n - window + 1):
        if a % 65536 == 0:
            a0, b0, c0 = x[a, 0], x[a, 1], x[a, 2]
            sa = sb = sc = qa = qb = qc = 0.0
            for j in range(a, a + window):
                da, db, dc = x[j, 0] - a0, x[j, 1] - b0, x[j, 2] - c0
                sa += da
                sb += db
                sc += dc
                qa += da * da
                qb += db * db
                qc += dc * dc
        else:
            j, i = a + window - 1, a - 1
            ia, ib, ic = x[j, 0] - a0, x[j, 1] - b0, x[j, 2] - c0
            oa, ob, oc = x[i, 0] - a0, x[i, 1] - b0, x[i, 2] - c0
            sa += ia - oa
            sb += ib - ob
            sc += ic - oc
            qa += ia * ia - oa * oa
            qb += ib * ib - ob * ob
            qc += ic * ic - oc * oc
        v = (qa + qb + qc - (sa * sa + sb * sb + sc * sc) * inv_w) * inv
        if v < best:
            best = v
            at = a
    out[0] = best
    out[1] = at


def min_window_variance(x: FloatArray, window: int) -> tuple[float, int]:
    """Lowest variance (ddof=1, mean over the columns) of any ``window`` consecutive rows of ``x``.

    One O(n) compiled pass of sliding sums (``_min_window_variance_kernel``): ~10 ms for 10^6
    rows, no temporaries; exact to ~1e-10 (m/s^2)^2 (the sums are re-centred every 2^16 rows).

    Parameters
    ----------
    x : (n, 3) float array
    window : int
        Rows per window, 2 <= window <= n.

    Returns
    -------
    (variance, start row of that window)
    """
    n = x.shape[0]
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"expected (n, 3) rows, got shape {x.shape}")
    if not 2 <= window <= n:
        raise ValueError(f"window must be in 2..{n} rows, got {window}")
    out = np.empty(2)
    _min_window_variance_kernel(np.ascontiguousarray(x, dtype=np.float64), int(window), out)
    return max(float(out[0]), 0.0), int(out[1])


def _gravity(calib: Calibration, s: PlausibilitySettings) -> list[str]:
    g = calib.gravity_mps2
    if abs(g - s.gravity_nominal_mps2) <= s.gravity_tolerance_mps2:
        return []
    return [
        f"gravity measured in the static period is {g:.3f} m/s^2, not {s.gravity_nominal_mps2:g} +- "
        f"{s.gravity_tolerance_mps2:g}: check the accelerometer scale/units (--accel-units) and that "
        "the body did not move during calibration (--static START:END); positions will drift"
    ]


def _calibration_noise(log: ImuLog, calib: Calibration, s: PlausibilitySettings) -> list[str]:
    t = log.t_s
    if t.size < 3:
        return []
    dt = (calib.stop_s - calib.start_s) / max(calib.n_samples - 1, 1)  # the static period's step
    window = max(calib.n_samples, math.ceil(s.noise_window_min_s / dt), 2)
    if window > t.size:
        return []
    quietest, at = min_window_variance(log.accel_b_mps2, window)
    floor = s.accel_noise_floor_mps2**2
    cal_var = float(np.mean(calib.accel_var_b))
    ratio = cal_var / max(quietest, floor)
    if ratio <= s.calib_noise_factor:
        return []
    return [
        f"the static period {calib.start_s:.3f}..{calib.stop_s:.3f} s is {ratio:.3g}x noisier (accelerometer "
        f"variance) than the quietest {window}-sample window of the log (at t={t[at]:.3f} s): the body was "
        "probably handled or moving during calibration, so biases and noise levels are wrong; "
        "give a quiet static period (--static START:END)"
    ]


def _aligned(log: ImuLog, traj: Trajectory) -> slice:
    """The rows of ``log`` whose times are ``traj.t_s`` (the trajectory covers a contiguous part)."""
    lo = int(np.searchsorted(log.t_s, traj.t_s[0]))
    hi = lo + len(traj)
    if hi > len(log) or log.t_s[lo] != traj.t_s[0] or log.t_s[hi - 1] != traj.t_s[-1]:
        raise ValueError(
            f"the trajectory ({len(traj)} samples, {traj.t_s[0]:.6g}..{traj.t_s[-1]:.6g} s) is not a "
            f"contiguous part of the log ({len(log)} samples, {log.t_s[0]:.6g}..{log.t_s[-1]:.6g} s)"
        )
    return slice(lo, hi)


def _moving_share(
    gyro_b: FloatArray, accel_b: FloatArray, rest: np.ndarray, calib: Calibration, s: PlausibilitySettings
) -> tuple[float, float]:
    """(share of the samples turning while taken as at rest, share with |specific force| away from
    gravity while taken as at rest), of all the samples given; by chunks."""
    rate_th = max(s.motion_rate_factor * float(np.sqrt(np.sum(calib.gyro_var_b))), s.motion_rate_floor_radps)
    turning = pushed = 0
    for sl in _chunks(gyro_b.shape[0]):
        rate = np.linalg.norm(gyro_b[sl] - calib.gyro_bias_b_radps, axis=1)
        turning += int(np.count_nonzero((rate > rate_th) & rest[sl]))
        force = np.linalg.norm(accel_b[sl], axis=1)
        pushed += int(np.count_nonzero((np.abs(force - calib.gravity_mps2) > s.motion_accel_mps2) & rest[sl]))
    n = max(gyro_b.shape[0], 1)
    return turning / n, pushed / n


def _frozen(log: ImuLog, traj: Trajectory, calib: Calibration, s: PlausibilitySettings) -> list[str]:
    rows = _aligned(log, traj)
    method = METHODS.get(traj.method)
    if method is not None and not (method.zvc or method.eskf):
        return []  # no rest updates: the mask does not act on the solution
    k0 = int(np.searchsorted(traj.t_s, calib.stop_s, side="right"))
    after = len(traj) - k0
    if after < 2:
        return []
    at_rest = traj.stationary[k0:]
    rest = float(np.count_nonzero(at_rest)) / after
    if rest < s.stationary_share_max:
        return []
    # motion among the samples taken as at rest (not anywhere: a bench log still 93 % of the time
    # and turned by hand for the rest is right to be 93 % at rest)
    sl = slice(rows.start + k0, rows.stop)
    turning, pushed = _moving_share(log.gyro_b_radps[sl], log.accel_b_mps2[sl], at_rest, calib, s)
    if max(turning, pushed) <= s.motion_share_min:
        return []
    hint = (
        "give a --preset for this kind of motion or stricter stationary thresholds"
        if traj.method == "eskf"
        else "try --method eskf (gated rest updates) or a --preset for this kind of motion"
    )
    return [
        f"{100 * rest:.1f} % of the samples after calibration are taken as at rest, yet the log moves in "
        f"them ({100 * turning:.1f} % of all turning, {100 * pushed:.1f} % with |accel| away from gravity "
        f"by > {s.motion_accel_mps2:g} m/s^2): the output may be frozen by rest updates everywhere; {hint}"
    ]


def _accel_biases(traj: Trajectory) -> list[tuple[str, FloatArray]]:
    """(what, bias vector) of every accelerometer bias estimate of the run (norms: frame-free)."""
    out = []
    if traj.accel_bias_w_mps2 is not None:  # the per-axis filters' state, world frame
        out.append(("final accelerometer bias estimate", traj.accel_bias_w_mps2[-1]))
    if traj.meta.get("final_accel_bias_b_mps2") is not None:  # the error-state filter's, body frame
        out.append(("final accelerometer bias estimate", np.asarray(traj.meta["final_accel_bias_b_mps2"])))
    pose = traj.meta.get("pose_accel_bias")  # offline kf-zvc: removed from the readings before the filters
    if isinstance(pose, Mapping) and pose.get("accel_bias_b_mps2") is not None:
        out.append(("accelerometer bias from rest poses", np.asarray(pose["accel_bias_b_mps2"])))
    return [(what, np.asarray(v, dtype=np.float64)) for what, v in out]


def _biases(traj: Trajectory, s: PlausibilitySettings) -> list[str]:
    out = []
    if traj.gyro_bias_b_radps is not None:
        b = float(np.linalg.norm(traj.gyro_bias_b_radps[-1]))
        if b > s.gyro_bias_max_radps:
            out.append(
                f"final gyro bias estimate is {b:.3g} rad/s ({math.degrees(b):.3g} deg/s), beyond a MEMS "
                f"gyro's {s.gyro_bias_max_radps:g} rad/s: check the gyro units (--gyro-units) and that "
                "the static period was static"
            )
    for what, bias in _accel_biases(traj):
        b = float(np.linalg.norm(bias))
        if b > s.accel_bias_max_mps2:
            out.append(
                f"{what} is {b:.3g} m/s^2, beyond a MEMS accelerometer's {s.accel_bias_max_mps2:g} m/s^2: "
                "check the accelerometer units (--accel-units) and the static period; a filter's bias "
                "state may be absorbing attitude or scale errors"
            )
    return out


def _refused_rest(traj: Trajectory, s: PlausibilitySettings) -> list[str]:
    rest = traj.meta.get("rest_samples")
    if not isinstance(rest, Mapping) or not rest.get("longest_refused_s", 0.0) > s.refused_rest_max_s:
        return []
    return [
        f"the rest detector saw {rest['longest_refused_s']:.2f} s of rest from t = "
        f"{rest['longest_refused_start_s']:.2f} s that the filter refused (its velocity or attitude "
        "disagrees with a rest): a steady motion, or a rest without its zero-velocity updates, "
        "and then the trajectory after it is suspect"
    ]


def plausibility_warnings(
    log: ImuLog,
    traj: Trajectory,
    settings: PlausibilitySettings | None = None,
    *,
    calibration: Calibration | None = None,
) -> list[str]:
    """One-line messages for what is implausible in ``traj`` made from ``log`` (empty when nothing is).

    Parameters
    ----------
    log : ImuLog
        The log navigated (or a longer one holding it: the trajectory's samples must be a contiguous
        run of its samples). Check 2 searches all of it for its quietest window.
    traj : Trajectory
    settings : PlausibilitySettings, optional
    calibration : Calibration, optional
        The static period's calibration as measured (default ``traj.calibration``; the offline
        methods may replace it by one corrected for an accelerometer bias from rest poses, whose
        gravity no longer tells the sensor's scale). Without either, checks 1-3 are skipped.
    """
    s = settings or PlausibilitySettings()
    if not s.enabled or len(traj) == 0:
        return []
    calib = calibration or traj.calibration
    out = []
    if calib is not None:
        out += _gravity(calib, s)
        out += _calibration_noise(log, calib, s)
        out += _frozen(log, traj, calib, s)
    out += _biases(traj, s)
    out += _refused_rest(traj, s)
    return out
