"""Sensor noise from a static log: overlapping Allan deviation, noise densities, random walks (Kalibr yaml).

For a rate signal ``y`` (gyro rad/s, accelerometer m/s^2) sampled every ``tau0`` and its integral
``x_i = tau0 sum_{j<i} y_j`` (x_0 = 0, n + 1 points), the overlapping Allan variance at
``tau = m tau0`` is (IEEE Std 952-1997 annex C; Riley, NIST SP 1065, eq. 11)

    sigma^2(tau) = sum_{i=0}^{n-2m} (x_{i+2m} - 2 x_{i+m} + x_i)^2 / (2 tau^2 (n + 1 - 2m)),

O(n) per tau with the cumulative sum (the mean is removed first: the estimator ignores a constant
and the differences keep their precision); the sums are one numba loop per tau (no temporaries).
The three terms read off the curve (IEEE 952 C.1):

* white noise (angle / velocity random walk) ``N``: ``sigma = N / sqrt(tau)``, slope -1/2; ``N`` is
  sigma(1 s) of the fitted -1/2 line, in U/sqrt(Hz) (Kalibr's ``*_noise_density``);
* bias random walk (rate / acceleration random walk) ``K``: ``sigma = K sqrt(tau / 3)``, slope +1/2;
  ``K`` is sigma(3 s) of the fitted +1/2 line, in U/s/sqrt(Hz) (Kalibr's ``*_random_walk``);
* bias instability ``B``: the curve's minimum / 0.664 (flat part of flicker noise), at ``tau_B``.

Fit regions are found from the local log-log slope (central differences over +-2 grid points, 10
points per decade). The -1/2 region is the first run of >= 3 points with slope in -1/2 +- 0.15. The
+1/2 region starts at the first run of >= 2 points with slope in +1/2 +- 0.2 (after the white
region) and runs to the longest tau with >= 4 clusters (``tau <= T / 4``): its far end scatters
(few clusters) and would break a slope test, yet still carries information. Inside each region
the other term is subtracted from sigma^2 before the line is fitted (``N^2 = tau (sigma^2 - K^2 tau /
3)``, ``K^2 = 3 (sigma^2 - N^2 / tau) / tau``, alternated until they settle), and the line is fitted
in log space with weights ``clusters * share^2`` -- the estimator's variance falls as 1 / clusters
(its equivalent degrees of freedom are about n / m for these noises, Riley SP 1065 table 12) and
subtracting the other term inflates the relative error by 1 / share, where share is the fitted
term's part of sigma^2. A region not found is said in :attr:`AxisNoise.notes` and the value is then
an upper bound (the curve read on the missing line at its shortest / longest usable tau), flagged
in ``found``: a log shorter than ~10x the white / random-walk crossover has no +1/2 region.

allantools or numpy? ``allantools`` (2024.6) is LGPL-3.0-or-later, a heavier licence than this
package's, and it is slower: on 10^6 samples at 57 log-spaced taus (``bench/bench_allan.py``, a
shared 2-core machine, medians of 3) its ``oadev`` took 1.15 s, a plain numpy version (three
temporaries per tau) 1.73 s and the numba loop here 0.44 s, all three equal to 3e-14 relative.
So the short estimator here is used and allantools is not a dependency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from imunav._numba import kernel
from imunav.errors import SettingsError
from imunav.records import FloatArray, ImuLog

#: Kalibr imu.yaml keys (https://github.com/ethz-asl/kalibr/wiki/yaml-formats), in Kalibr's order.
KALIBR_KEYS = (
    "accelerometer_noise_density",
    "accelerometer_random_walk",
    "gyroscope_noise_density",
    "gyroscope_random_walk",
    "update_rate",
)

_POINTS_PER_DECADE = 10
_WHITE_SLOPE, _WHITE_TOL = -0.5, 0.15
_RW_SLOPE, _RW_TOL = 0.5, 0.2
_MIN_CLUSTERS = 4
BIAS_INSTABILITY_FACTOR = 0.664  # sqrt(2 ln 2 / pi): sigma_min of flicker noise = 0.664 B


@dataclass(frozen=True, eq=False)
class AllanCurve:
    """Overlapping Allan deviation of one axis.

    Attributes
    ----------
    tau_s : (k,) float
        Averaging times, s.
    adev : (k,) float
        Allan deviation, in the signal's unit U (rad/s or m/s^2).
    clusters : (k,) float
        ``n / m``: the number of non-overlapping clusters at each tau.
    """

    tau_s: FloatArray
    adev: FloatArray
    clusters: FloatArray


@dataclass(frozen=True)
class AxisNoise:
    """Fitted noise terms of one axis (U: rad/s for a gyro, m/s^2 for an accelerometer).

    Attributes
    ----------
    white : float
        White-noise density ``N``, U/sqrt(Hz) (upper bound when ``found["white"]`` is False).
    random_walk : float
        Bias random walk ``K``, U/s/sqrt(Hz) (upper bound when ``found["random_walk"]`` is False).
    bias_instability : float
        ``B = min sigma / 0.664``, U.
    tau_bias_instability_s : float
        Where the minimum is, s.
    found : dict
        ``{"white": bool, "random_walk": bool, "bias_instability": bool}``: whether each region was
        found (the minimum counts as found when it lies inside the curve, not at an end).
    regions_s : dict
        The (tau_min, tau_max) of each fitted region, s.
    notes : tuple of str
        What was not found and why.
    """

    white: float
    random_walk: float
    bias_instability: float
    tau_bias_instability_s: float
    found: dict[str, bool] = field(default_factory=dict)
    regions_s: dict[str, tuple[float, float]] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class NoiseResult:
    """Allan-deviation analysis of a static log: per axis curves and fits, Kalibr's scalars.

    Attributes
    ----------
    rate_hz, duration_s : float
        Sample rate (from the median step) and length of the log.
    gyro, accel : tuple of 3 AxisNoise
        Fits per axis (x, y, z).
    gyro_curves, accel_curves : tuple of 3 AllanCurve
        The curves the fits were made on.
    notes : tuple of str
        Remarks on the log (uneven sampling) and every axis note, prefixed by the axis.
    """

    rate_hz: float
    duration_s: float
    gyro: tuple[AxisNoise, ...]
    accel: tuple[AxisNoise, ...]
    gyro_curves: tuple[AllanCurve, ...]
    accel_curves: tuple[AllanCurve, ...]
    notes: tuple[str, ...] = ()

    def kalibr(self) -> dict[str, float]:
        """Kalibr's five scalars: the RMS over the three axes of each density (:data:`KALIBR_KEYS`)."""

        def rms(axes: tuple[AxisNoise, ...], name: str) -> float:
            return float(np.sqrt(np.mean([getattr(a, name) ** 2 for a in axes])))

        return {
            "accelerometer_noise_density": rms(self.accel, "white"),
            "accelerometer_random_walk": rms(self.accel, "random_walk"),
            "gyroscope_noise_density": rms(self.gyro, "white"),
            "gyroscope_random_walk": rms(self.gyro, "random_walk"),
            "update_rate": float(self.rate_hz),
        }


def tau_grid(n: int, *, points_per_decade: int = _POINTS_PER_DECADE) -> FloatArray:
    """Cluster sizes ``m`` (as floats), log-spaced from 1 to ``(n - 1) // 2``, unique, shape (k,)."""
    m_max = (n - 1) // 2
    if m_max < 1:
        raise SettingsError(f"the Allan deviation needs at least 3 samples, got {n}")
    count = max(2, math.ceil(math.log10(m_max) * points_per_decade) + 1)
    return np.unique(np.round(np.logspace(0.0, math.log10(m_max), count))).astype(np.float64)


def allan_deviation(y: ArrayLike, tau0_s: float, m: ArrayLike | None = None) -> AllanCurve:
    """Overlapping Allan deviation of the rate samples ``y`` (module docstring).

    Parameters
    ----------
    y : (n,) array_like
        Rate samples (gyro rad/s, accelerometer m/s^2), evenly spaced.
    tau0_s : float
        Sample period, s.
    m : (k,) array_like of int, optional
        Cluster sizes (default :func:`tau_grid`); each in 1 .. (n - 1) // 2.

    Returns
    -------
    AllanCurve
    """
    data = np.asarray(y, dtype=np.float64)
    if data.ndim != 1 or not np.all(np.isfinite(data)):
        raise SettingsError(f"expected a finite (n,) signal, got shape {data.shape}")
    if not (math.isfinite(tau0_s) and tau0_s > 0.0):
        raise SettingsError(f"tau0_s must be > 0, got {tau0_s!r}")
    n = data.size
    sizes = tau_grid(n) if m is None else np.asarray(m, dtype=np.float64)
    if sizes.size == 0 or sizes.min() < 1 or sizes.max() > (n - 1) // 2:
        raise SettingsError(
            f"cluster sizes must lie in 1 .. {(n - 1) // 2}, got {sizes.min()}..{sizes.max()}"
        )
    x = np.concatenate([[0.0], np.cumsum(data - data.mean())]) * tau0_s  # n + 1 phase points
    m_int = sizes.astype(np.int64)
    tau = sizes * tau0_s
    adev = np.sqrt(_second_difference_sums(x, m_int) / (2.0 * tau**2 * (n + 1 - 2 * m_int)))
    return AllanCurve(tau, adev, n / sizes)


@kernel
def _second_difference_sums(x: NDArray[np.float64], sizes: NDArray[np.int64]) -> NDArray[np.float64]:
    """``sum_i (x[i + 2m] - 2 x[i + m] + x[i])^2`` for each m in ``sizes`` (no temporaries)."""
    out = np.empty(sizes.size)
    for j in range(sizes.size):
        m = sizes[j]
        acc = 0.0
        for i in range(x.size - 2 * m):
            d = x[i + 2 * m] - 2.0 * x[i + m] + x[i]
            acc += d * d
        out[j] = acc
    return out


def _local_slope(curve: AllanCurve) -> FloatArray:
    lt, ls = np.log10(curve.tau_s), np.log10(curve.adev)
    k = lt.size
    slope = np.empty(k)
    for i in range(k):
        lo, hi = max(0, i - 2), min(k - 1, i + 2)
        slope[i] = (ls[hi] - ls[lo]) / (lt[hi] - lt[lo]) if hi > lo else 0.0
    return slope


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs (stop exclusive) of the True runs of ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _share(part: FloatArray, total: FloatArray) -> FloatArray:
    """Squared share of one term in sigma^2: the weight of a point in that term's fit (its relative
    variance after subtracting the other term grows as 1 / share^2)."""
    return np.asarray(np.clip(part / total, 0.0, 1.0) ** 2, dtype=np.float64)


def _weighted_log_mean(values: FloatArray, weights: FloatArray) -> float:
    ok = values > 0.0
    if not np.any(ok):
        return math.nan
    return float(np.exp(np.sum(weights[ok] * np.log(values[ok])) / np.sum(weights[ok])))


def fit_axis(curve: AllanCurve) -> AxisNoise:
    """White noise, random walk and bias instability of one Allan curve (module docstring)."""
    tau, var, w = curve.tau_s, curve.adev**2, curve.clusters
    slope = _local_slope(curve)
    usable = w >= _MIN_CLUSTERS
    white_runs = [r for r in _runs(np.abs(slope - _WHITE_SLOPE) <= _WHITE_TOL) if r[1] - r[0] >= 3]
    rw_runs = [r for r in _runs((np.abs(slope - _RW_SLOPE) <= _RW_TOL) & usable) if r[1] - r[0] >= 2]
    notes: list[str] = []
    n_sel = slice(*white_runs[0]) if white_runs else None
    # the +1/2 region runs from where the slope first reaches +1/2 to the longest usable tau: its
    # far end is scattered (few clusters) and would break a slope test, but still carries weight
    k_start = next((a for a, _b in rw_runs if n_sel is None or a >= n_sel.stop - 1), None)
    k_stop = int(np.flatnonzero(usable)[-1]) + 1 if np.any(usable) else 0
    k_sel = slice(k_start, k_stop) if k_start is not None and k_stop - k_start >= 2 else None
    white, rw = math.nan, 0.0
    for _ in range(4):  # each fit subtracts the other term; converges in two or three passes
        n2 = 0.0 if math.isnan(white) else white**2
        if n_sel is not None:
            share = _share(n2 / tau[n_sel], var[n_sel]) if n2 > 0.0 else np.ones(tau[n_sel].size)
            white = (
                _weighted_log_mean(tau[n_sel] * (var[n_sel] - rw**2 * tau[n_sel] / 3.0), w[n_sel] * share)
                ** 0.5
            )
            n2 = white**2
        if k_sel is not None:
            share = _share(var[k_sel] - n2 / tau[k_sel], var[k_sel])
            rw = (
                _weighted_log_mean(3.0 * (var[k_sel] - n2 / tau[k_sel]) / tau[k_sel], w[k_sel] * share) ** 0.5
            )
    if n_sel is None:
        white = float(curve.adev[0] * math.sqrt(tau[0]))
        notes.append("no -1/2 region (white noise): upper bound from the shortest tau")
    if k_sel is None:
        last = int(np.flatnonzero(usable)[-1]) if np.any(usable) else tau.size - 1
        rw = float(curve.adev[last] * math.sqrt(3.0 / tau[last]))
        notes.append(
            f"no +1/2 region (bias random walk) up to tau = {tau[last]:.3g} s: upper bound, log too short"
        )
    last_usable = int(np.flatnonzero(usable)[-1]) if np.any(usable) else tau.size - 1
    i_min = int(np.argmin(curve.adev[: last_usable + 1]))  # few-cluster points scatter low
    inside = 0 < i_min < last_usable
    if not inside:
        notes.append("the Allan deviation has no minimum inside the curve: bias instability is a bound")
    return AxisNoise(
        white=float(white),
        random_walk=float(rw),
        bias_instability=float(curve.adev[i_min] / BIAS_INSTABILITY_FACTOR),
        tau_bias_instability_s=float(tau[i_min]),
        found={"white": n_sel is not None, "random_walk": k_sel is not None, "bias_instability": inside},
        regions_s={
            name: (float(tau[sel][0]), float(tau[sel][-1]))
            for name, sel in (("white", n_sel), ("random_walk", k_sel))
            if sel is not None
        },
        notes=tuple(notes),
    )


def analyse(log: ImuLog) -> NoiseResult:
    """Allan deviation and fits of all six axes of a static log.

    The log is taken as evenly sampled at its median step; uneven stamps (step std > 1 % of the
    median) are noted. The whole log is used: cut it to its static part first.
    """
    t = np.asarray(log.t_s, dtype=np.float64)
    if t.size < 100:
        raise SettingsError(f"a noise analysis needs a long static log, got {t.size} samples")
    steps = np.diff(t)
    tau0 = float(np.median(steps))
    notes: list[str] = []
    if float(np.std(steps)) > 0.01 * tau0:
        notes.append(f"uneven sampling (step std {np.std(steps) / tau0:.1%} of the median): taken as even")
    fits: dict[str, tuple[list[AxisNoise], list[AllanCurve]]] = {}
    for sensor, data in (("gyro", log.gyro_b_radps), ("accel", log.accel_b_mps2)):
        curves = [allan_deviation(np.asarray(data)[:, j], tau0) for j in range(3)]
        axes = [fit_axis(c) for c in curves]
        for j, a in enumerate(axes):
            notes.extend(f"{sensor} {'xyz'[j]}: {note}" for note in a.notes)
        fits[sensor] = (axes, curves)
    return NoiseResult(
        rate_hz=1.0 / tau0,
        duration_s=float(t[-1] - t[0]),
        gyro=tuple(fits["gyro"][0]),
        accel=tuple(fits["accel"][0]),
        gyro_curves=tuple(fits["gyro"][1]),
        accel_curves=tuple(fits["accel"][1]),
        notes=tuple(notes),
    )


def write_kalibr_yaml(path: str | Path, result: NoiseResult | dict[str, float]) -> Path:
    """Write Kalibr's imu.yaml (the five :data:`KALIBR_KEYS`; per-axis values as comments).

    Units: gyroscope_noise_density rad/s/sqrt(Hz), gyroscope_random_walk rad/s^2/sqrt(Hz),
    accelerometer_noise_density m/s^2/sqrt(Hz), accelerometer_random_walk m/s^3/sqrt(Hz),
    update_rate Hz. Kalibr, OpenVINS and VINS read these keys as they are.
    """
    values = result.kalibr() if isinstance(result, NoiseResult) else dict(result)
    missing = [k for k in KALIBR_KEYS if k not in values]
    if missing:
        raise SettingsError(f"missing Kalibr keys: {missing}")
    lines = ["# IMU noise from a static log (imunav noise): overlapping Allan deviation"]
    if isinstance(result, NoiseResult):
        lines.append(
            f"# {result.duration_s:.0f} s at {result.rate_hz:.6g} Hz; scalars are the RMS over x, y, z"
        )
        for sensor, axes in (("gyroscope", result.gyro), ("accelerometer", result.accel)):
            for name, attr in (("noise_density", "white"), ("random_walk", "random_walk")):
                per_axis = ", ".join(f"{getattr(a, attr):.6g}" for a in axes)
                flag = "" if all(a.found[attr] for a in axes) else "  (upper bound: region not found)"
                lines.append(f"# {sensor}_{name} x, y, z: {per_axis}{flag}")
            b = ", ".join(f"{a.bias_instability:.3g} at {a.tau_bias_instability_s:.3g} s" for a in axes)
            lines.append(f"# {sensor} bias instability x, y, z: {b}")
    for key in KALIBR_KEYS:
        lines.append(f"{key}: {float(values[key]):.9g}")
    out = Path(path)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def read_kalibr_yaml(path: str | Path) -> dict[str, float]:
    """The five Kalibr IMU values of an imu.yaml (other keys, e.g. ``rostopic``, are ignored).

    Raises
    ------
    SettingsError
        Not a YAML mapping, a key missing, or a value that is not a positive number.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    try:
        data: Any = YAML(typ="safe", pure=True).load(Path(path).read_text(encoding="utf-8"))
    except YAMLError as err:
        raise SettingsError(f"{path}: not valid YAML: {err}") from err
    if not isinstance(data, dict):
        raise SettingsError(f"{path}: expected a YAML mapping of Kalibr keys, got {type(data).__name__}")
    out: dict[str, float] = {}
    for key in KALIBR_KEYS:
        if key not in data:
            raise SettingsError(f"{path}: missing {key!r}")
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise SettingsError(f"{path}: {key} must be a positive number, got {value!r}")
        out[key] = float(value)
    return out
