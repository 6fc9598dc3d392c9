"""Stationary detection (paper Alg. 1) -> boolean mask.

The paper compares the standard deviation of the sensor data in an n-sample window (n = 30 at
100 Hz) with a threshold. Alg. 1 as printed is garbled (its line 1 ``omega_k = omega_{k-1}``
overwrites the sample before it is used); we implement what its text says: stationary where the
windowed standard deviation is below the threshold. Thresholds default to a multiple of the
static period's own noise (per axis), so they work for any sensor, and can be given explicitly.

Beyond the paper (default ``detector="std+mean"``): the standard deviation alone misses a
constant-rate rotation or a constant-acceleration segment, so the window mean of the
bias-corrected gyro and the window mean of |specific force| - g are tested too. ``"std"`` keeps
the paper's test alone. The zero-velocity detectors of the foot-mounted literature (Skog, Händel,
Nilsson, Rantakokko, "Zero-velocity detection - an algorithm evaluation", IEEE TBME 57(11),
2010) are selectable too, each a statistic of the same window, normalised by the thresholds
of Alg. 1 (:func:`thresholds`: per axis ``th_i`` = ``std_factor`` x the static noise std, and
``th_norm`` = ``mean_factor`` x the largest accel noise std, each with its floor), so that
"below 1" reads as "below the thresholds on average":

``"shoe"`` (SHOE / GLRT, Skog eq. 14)
    ``(1/6) [sum_i mean(w_i^2) / th_gi^2 + sum_i var(f_i) / th_fi^2 + (|mean f| - g)^2 / th_f^2]
    < 1`` with ``w`` the bias-corrected rate and ``th_f^2`` the mean of the accel thresholds
    squared: the window's distance from "gravity along the mean specific force, no rotation".
``"ared"`` (angular rate energy, Skog eq. 12)
    ``(1/3) sum_i mean(w_i^2) / th_gi^2 < 1``: the gyro alone (blind to a steady translation).
``"mag"`` (acceleration magnitude, Skog eq. 10)
    ``mean((|f| - g)^2) / th_norm^2 < 1``: the accelerometer's magnitude alone (blind to a turn
    in place and to a tilted steady acceleration, whose |f| is g to first order).
``"mbgtd"`` (Bebek et al. 2010's graph-theoretic detector, :mod:`imunav.graph_detector`)
    the largest mean distance, in thresholds, between an earlier and a later part of the window's
    specific forces ``< 1.5``: a change of f inside the window (blind to a turn and to any constant f).

At rest each of Skog's statistics has an expected value of at most about (static std / th)^2 = 1/9
at the default factors 3 (less where a floor applies), so white noise alone almost never crosses 1;
mbgtd's is about 0.78 against its 1.5 (:mod:`imunav.graph_detector`).

Windows are in seconds (converted with the median sample step) so detection works at any rate.

One implementation: the detector is a scalar numba step (:func:`detect_step`) over a ring buffer
of the last ``w`` samples, with its thresholds in a small parameter array
(:func:`detector_params`) and its running sums in a state array (:func:`detector_state`). The
pipeline calls the step per sample; :func:`detect_stationary` is its batch form. The trailing
(causal) mask at sample k uses the min(k + 1, w) samples up to k; the offline mask is that mask
moved back by w // 2 (centred windows; the first samples take the first full window's value),
and at-rest runs shorter than ``min_stationary_s`` become motion. Causally a sample is at rest
once the last ``min_stationary_s`` all were (:func:`imunav.runs.onset_step`). The plain numpy version of these
rules is the test oracle (``tests/oracles``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from imunav._numba import fdiv, kernel, ring_index
from imunav._types import BoolArray, FloatArray
from imunav.errors import SettingsError
from imunav.graph_detector import GRAPH_THRESHOLD, graph_statistic
from imunav.records import Calibration
from imunav.runs import centre_mask_kernel, onset_mask_kernel

#: The detectors, in the order of their code in the parameter array (``DP_MODE``).
Detector = Literal["std", "std+mean", "shoe", "ared", "mag", "mbgtd"]
DETECTORS: tuple[str, ...] = get_args(Detector)
MODE_SHOE, MODE_ARED, MODE_MAG = DETECTORS.index("shoe"), DETECTORS.index("ared"), DETECTORS.index("mag")
MODE_MBGTD = DETECTORS.index("mbgtd")
#: A bit of the kernels' token (``ndim - 1`` of a zero-size array, as
#: :func:`imunav.navbuffer.method_token`): the statistics compiled in (shoe, ared, mag, mbgtd).
S_ENERGY = 16


@dataclass(frozen=True)
class StationarySettings:
    """Settings of the stationary detector (paper Alg. 1).

    Attributes
    ----------
    window_s : float
        Window length, s (paper: n = 30 samples at 100 Hz = 0.3 s).
    detector : {"std+mean", "std", "shoe", "ared", "mag", "mbgtd"}
        ``"std"`` is the paper's test alone; ``"std+mean"`` also tests the window means;
        ``"shoe"``, ``"ared"``, ``"mag"``: Skog et al.'s detectors, ``"mbgtd"`` the graph
        detector (module docstring), on the same thresholds.
    std_factor : float
        Threshold on each axis' windowed std = ``std_factor`` x that axis' static noise std.
    mean_factor : float
        Threshold on each gyro axis' window mean (bias removed) = ``mean_factor`` x its noise std.
    gyro_floor_radps, accel_floor_mps2 : float
        Lower bounds of the derived thresholds (so a very clean sensor or slow bias drift does not
        make every window "moving").
    gyro_threshold_radps, accel_threshold_mps2 : float or None
        Explicit thresholds (override the derived ones); the same value applies to std and mean tests.
    min_stationary_s : float
        Stationary runs shorter than this are treated as motion (a quadrotor passing through zero
        acceleration is not at rest).
    """

    window_s: float = 0.3
    detector: Detector = "std+mean"
    std_factor: float = 3.0
    mean_factor: float = 3.0
    gyro_floor_radps: float = 0.005
    accel_floor_mps2: float = 0.03
    gyro_threshold_radps: float | None = None
    accel_threshold_mps2: float | None = None
    min_stationary_s: float = 0.2

    def __post_init__(self) -> None:
        if not self.window_s > 0:
            raise SettingsError(f"window_s must be > 0, got {self.window_s}")
        if self.detector not in DETECTORS:
            raise SettingsError(f"detector must be one of {', '.join(DETECTORS)}; got {self.detector!r}")
        for name in ("std_factor", "mean_factor"):
            if not getattr(self, name) > 0:
                raise SettingsError(f"{name} must be > 0, got {getattr(self, name)}")


def detector_code(settings: StationarySettings) -> int:
    """The token bits the detector needs: :data:`S_ENERGY` for Skog's detectors and mbgtd, else 0."""
    return S_ENERGY if DETECTORS.index(settings.detector) >= MODE_SHOE else 0


def detector_token(settings: StationarySettings) -> NDArray[np.float64]:
    """The token of :func:`detect_kernel` for ``settings.detector`` (:func:`detector_code`)."""
    return np.empty((0,) * (1 + detector_code(settings)))


@dataclass(frozen=True)
class Thresholds:
    """Per-axis thresholds the detector uses (gyro rad/s, accel m/s^2)."""

    gyro_std_radps: FloatArray
    accel_std_mps2: FloatArray
    gyro_mean_radps: FloatArray
    accel_norm_mps2: float


@kernel
def _count_steps(t_s: NDArray[np.float64], lo: float, hi: float) -> tuple[int, int]:
    """Number of steps t[k+1] - t[k] below ``lo`` and at most ``hi``."""
    below = 0
    upto = 0
    for k in range(t_s.shape[0] - 1):
        d = t_s[k + 1] - t_s[k]
        below += d < lo
        upto += d <= hi
    return below, upto


def steps_from_median(t_s: FloatArray, steps: Callable[[float], int]) -> int:
    """``steps(median(diff(t_s)))`` for a ``steps`` that is monotone in the step, without a full sort.

    Speed only (same integer): the median of a subsample gives a narrow bracket; one counting pass
    proves the median inside it, and when ``steps`` agrees at both ends that is the answer.
    Otherwise (or for short logs) the exact median is computed.
    """
    m = t_s.size - 1
    if m >= 4096:
        idx = np.linspace(0, m - 1, 2049).astype(np.int64)
        est = float(np.median(t_s[idx + 1] - t_s[idx]))
        for rel in (1e-6, 1e-3, 3e-2):
            lo, hi = est * (1.0 - rel), est * (1.0 + rel)
            below, upto = _count_steps(t_s, lo, hi)
            if below <= (m - 1) // 2 and m // 2 < upto:  # both middle order statistics in [lo, hi]
                if steps(lo) == steps(hi):
                    return steps(lo)
                break
    dt = float(np.median(np.diff(t_s))) if t_s.size > 1 else 1.0
    return steps(dt)


def window_samples(t_s: FloatArray, window_s: float) -> int:
    """Window length in samples for a window of ``window_s`` seconds (at least 2)."""
    if t_s.size < 2:
        return max(2, round(window_s))
    return max(2, steps_from_median(t_s, lambda dt: round(window_s / dt)))


def thresholds(calib: Calibration, settings: StationarySettings) -> Thresholds:
    """Thresholds derived from the static period's noise, or the explicit ones of ``settings``."""
    g_std = np.sqrt(calib.gyro_var_b)
    a_std = np.sqrt(calib.accel_var_b)
    if settings.gyro_threshold_radps is not None:
        g_std_th = np.full(3, settings.gyro_threshold_radps)
        g_mean_th = g_std_th
    else:
        g_std_th = np.maximum(settings.std_factor * g_std, settings.gyro_floor_radps)
        g_mean_th = np.maximum(settings.mean_factor * g_std, settings.gyro_floor_radps)
    if settings.accel_threshold_mps2 is not None:
        a_std_th = np.full(3, settings.accel_threshold_mps2)
        a_norm_th = settings.accel_threshold_mps2
    else:
        a_std_th = np.maximum(settings.std_factor * a_std, settings.accel_floor_mps2)
        a_norm_th = float(max(settings.mean_factor * float(np.max(a_std)), settings.accel_floor_mps2))
    return Thresholds(g_std_th, a_std_th, g_mean_th, a_norm_th)


# ---- the detector: parameters, state, scalar step -----------------------------------------------

#: Parameter layout: std thresholds (gyro 3, accel 3), their squares x (1 - eps) and x (1 + eps),
#: gyro mean thresholds (3), the |f| - g threshold, mu_0 (3), mean specific force (3), gravity,
#: window (samples), and the detector's index in :data:`DETECTORS`.
DP_TH, DP_TH2LO, DP_TH2HI, DP_THMEAN, DP_THNORM = 0, 6, 12, 18, 21
DP_MU0, DP_AMEAN, DP_GRAV, DP_W, DP_MODE = 22, 25, 28, 29, 30
DETECTOR_PARAMS_SIZE = 31
#: State layout: samples seen, running sums (7), sums of squares (7), then the ring (w x 7).
DS_K, DS_S, DS_S2, DS_RING = 0, 1, 8, 15
N_SIGNALS = 7
#: Relative margin of the squared thresholds inside which the exact sqrt comparison is made.
TH_EPS = 1e-9
#: Running sums are re-summed from the window every this many samples (bounded round-off).
RESUM = 4096


def detector_params(calib: Calibration, settings: StationarySettings, window: int) -> FloatArray:
    """The detector's parameter array for a window of ``window`` samples."""
    th = thresholds(calib, settings)
    std_th = np.concatenate((th.gyro_std_radps, th.accel_std_mps2))
    dp = np.zeros(DETECTOR_PARAMS_SIZE)
    dp[DP_TH : DP_TH + 6] = std_th
    dp[DP_TH2LO : DP_TH2LO + 6] = std_th * std_th * (1.0 - TH_EPS)
    dp[DP_TH2HI : DP_TH2HI + 6] = std_th * std_th * (1.0 + TH_EPS)
    dp[DP_THMEAN : DP_THMEAN + 3] = th.gyro_mean_radps
    dp[DP_THNORM] = th.accel_norm_mps2
    dp[DP_MU0 : DP_MU0 + 3] = calib.gyro_bias_b_radps
    dp[DP_AMEAN : DP_AMEAN + 3] = calib.accel_mean_b_mps2
    dp[DP_GRAV] = calib.gravity_mps2
    dp[DP_W] = window
    dp[DP_MODE] = float(DETECTORS.index(settings.detector))
    return dp


def detector_state(window: int) -> FloatArray:
    """The detector's state before the first sample (empty window of ``window`` samples)."""
    return np.zeros(DS_RING + N_SIGNALS * window)


@kernel(inline="always")
def _below(dp: NDArray[np.float64], po: int, i: int, var: float) -> bool:
    """sqrt(var) < threshold i, exactly, taking the sqrt only next to the threshold."""
    lo = dp[po + DP_TH2LO + i]
    hi = dp[po + DP_TH2HI + i]
    th = dp[po + DP_TH + i]
    if var < lo:
        return True
    if var > hi:
        return False
    return bool(math.sqrt(var) < th)


@kernel(inline="always")
def _push(
    ds: NDArray[np.float64], so: int, slot: int, k: int, w: int, j: int, v: float
) -> tuple[float, float]:
    """Signal ``j``'s window sum and sum of squares after sample ``k`` (value ``v``) comes in."""
    s = ds[so + DS_S + j] + v
    s2 = ds[so + DS_S2 + j] + v * v
    if k >= w:
        old = ds[so + slot + j]
        s -= old
        s2 -= old * old
    ds[so + slot + j] = v
    if k % RESUM == RESUM - 1:  # re-sum to bound accumulated round-off
        s = 0.0
        s2 = 0.0
        for i in range(max(0, k - w + 1), k + 1):
            x = ds[so + DS_RING + N_SIGNALS * ring_index(i, w) + j]
            s += x
            s2 += x * x
    ds[so + DS_S + j] = s
    ds[so + DS_S2 + j] = s2
    return s, s2


@kernel(inline="always")
def _pick(j: int, x0: float, x1: float, x2: float, x3: float, x4: float, x5: float, x6: float) -> float:
    """The j-th of seven values."""
    v = x0
    if j == 1:
        v = x1
    elif j == 2:
        v = x2
    elif j == 3:
        v = x3
    elif j == 4:
        v = x4
    elif j == 5:
        v = x5
    elif j == 6:
        v = x6
    return v


@kernel(inline="always")
def detect_step(
    token: NDArray[np.float64],
    dp: NDArray[np.float64],
    po: int,
    ds: NDArray[np.float64],
    so: int,
    g0: float,
    g1: float,
    g2: float,
    f0: float,
    f1: float,
    f2: float,
) -> bool:
    """Push one raw sample (gyro rad/s, specific force m/s^2) in; True when the trailing window is at rest.

    Paper Alg. 1 lines 3-8 (windowed std below the threshold, per axis), plus the window means of
    the bias-corrected gyro and of |f| - g (``"std+mean"``), or one of Skog's statistics or mbgtd's
    (``DP_MODE``: module docstring, :func:`_energy_rule`). The signals are centred on the static
    period's mean so the running sums stay small. ``token``: a zero-size array whose ndim - 1 has
    the bit :data:`S_ENERGY` when Skog's rule is to be compiled in (:func:`detector_token`; in the
    navigation kernels the method token): without it the kernel has Alg. 1's rule only, as fast
    as before the statistics were added.
    """
    # (parameters read into locals unconditionally: see imunav.pipeline._sample)
    energy = ((token.ndim - 1) & S_ENERGY) != 0  # a constant once compiled
    w = int(dp[po + DP_W])
    code = dp[po + DP_MODE]
    std_mean = code > 0.0  # (without S_ENERGY the code is 0, std, or 1, std+mean)
    th_norm = dp[po + DP_THNORM]
    th_m0 = dp[po + DP_THMEAN]
    th_m1 = dp[po + DP_THMEAN + 1]
    th_m2 = dp[po + DP_THMEAN + 2]
    k = int(ds[so + DS_K])
    ds[so + DS_K] = k + 1
    slot = DS_RING + N_SIGNALS * ring_index(k, w)
    x0 = g0 - dp[po + DP_MU0]
    x1 = g1 - dp[po + DP_MU0 + 1]
    x2 = g2 - dp[po + DP_MU0 + 2]
    x3 = f0 - dp[po + DP_AMEAN]
    x4 = f1 - dp[po + DP_AMEAN + 1]
    x5 = f2 - dp[po + DP_AMEAN + 2]
    x6 = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2) - dp[po + DP_GRAV]
    cnt = float(min(k + 1, w))
    if energy and code >= MODE_SHOE:
        return _energy_rule(dp, po, ds, so, slot, k, w, cnt, int(code), x0, x1, x2, x3, x4, x5, x6)
    still = True
    for j in range(N_SIGNALS):
        s, s2 = _push(ds, so, slot, k, w, j, _pick(j, x0, x1, x2, x3, x4, x5, x6))
        if still:
            mu = fdiv(s, cnt)
            if j < 6:
                still = _below(dp, po, j, max(fdiv(s2, cnt) - mu * mu, 0.0))
                th_mean = th_m0 if j == 0 else (th_m1 if j == 1 else th_m2)
                if still and j < 3 and std_mean:
                    still = abs(mu) < th_mean
            elif std_mean:
                still = abs(mu) < th_norm
    return still


@kernel(inline="always")
def _energy_rule(
    dp: NDArray[np.float64],
    po: int,
    ds: NDArray[np.float64],
    so: int,
    slot: int,
    k: int,
    w: int,
    cnt: float,
    mode: int,
    x0: float,
    x1: float,
    x2: float,
    x3: float,
    x4: float,
    x5: float,
    x6: float,
) -> bool:
    """Skog et al.'s SHOE, ARED or MAG statistic of the window after the sample's signals ``x``, or
    the graph statistic (``mode``: MODE_SHOE, MODE_ARED, MODE_MAG or MODE_MBGTD; :func:`detect_step`
    calls it for those only)."""
    e_rate = 0.0  # sum_i mean(w_i^2) / th_gi^2
    e_force = 0.0  # sum_i var(f_i) / th_fi^2
    e_mag = 0.0  # mean((|f| - g)^2) / th_norm^2
    th_f2 = 0.0  # sum_i th_fi^2
    b0, b1, b2 = dp[po + DP_AMEAN], dp[po + DP_AMEAN + 1], dp[po + DP_AMEAN + 2]  # -> mean f
    for j in range(N_SIGNALS):
        s, s2 = _push(ds, so, slot, k, w, j, _pick(j, x0, x1, x2, x3, x4, x5, x6))
        mu = fdiv(s, cnt)
        var = max(fdiv(s2, cnt) - mu * mu, 0.0)
        th = dp[po + DP_THNORM] if j == 6 else dp[po + DP_TH + j]
        if j < 3:
            e_rate += fdiv(var + mu * mu, th * th)
        elif j < 6:
            e_force += fdiv(var, th * th)
            th_f2 += th * th
            b0, b1, b2 = (b0 + mu, b1, b2) if j == 3 else ((b0, b1 + mu, b2) if j == 4 else (b0, b1, b2 + mu))
        else:
            e_mag = fdiv(var + mu * mu, th * th)
    if mode == MODE_SHOE:
        gap = math.sqrt(b0 * b0 + b1 * b1 + b2 * b2) - dp[po + DP_GRAV]  # |mean f| - g
        return e_rate + e_force + fdiv(gap * gap, th_f2 / 3.0) < 6.0
    if mode == MODE_ARED:
        return e_rate < 3.0
    if mode == MODE_MBGTD:  # the centred specific force of the ring's signals 3-5
        t_graph = graph_statistic(
            ds, so + DS_RING + 3, N_SIGNALS, k, w, dp[po + DP_TH + 3], dp[po + DP_TH + 4], dp[po + DP_TH + 5]
        )
        return t_graph < GRAPH_THRESHOLD
    return mode == MODE_MAG and e_mag < 1.0


@kernel
def detect_kernel(
    token: NDArray[np.float64],
    gyro_b: NDArray[np.float64],
    accel_b: NDArray[np.float64],
    dp: NDArray[np.float64],
    ds: NDArray[np.float64],
    raw_out: NDArray[np.bool_],
) -> None:
    """The trailing-window mask of a whole log (``detect_step`` per sample; ``token``:
    :func:`detector_token`)."""
    for k in range(gyro_b.shape[0]):
        raw_out[k] = detect_step(
            token,
            dp,
            0,
            ds,
            0,
            gyro_b[k, 0],
            gyro_b[k, 1],
            gyro_b[k, 2],
            accel_b[k, 0],
            accel_b[k, 1],
            accel_b[k, 2],
        )


def min_run_samples(t_s: FloatArray, settings: StationarySettings) -> int:
    """``min_stationary_s`` in samples at the log's median step (at least 1)."""
    return max(1, steps_from_median(t_s, lambda dt: round(settings.min_stationary_s / dt)))


def detect_stationary(
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    calib: Calibration,
    settings: StationarySettings = StationarySettings(),
    *,
    centered: bool = True,
) -> BoolArray:
    """Stationary mask of a log (paper Alg. 1, lines 3-8: ``sigma_s(k) < sigma_th``).

    Parameters
    ----------
    t_s : (n,) s
    gyro_b_radps : (n, 3) raw body rates, rad/s
    accel_b_mps2 : (n, 3) raw specific force, m/s^2
    calib : the static calibration (noise levels, bias, gravity)
    settings : detector settings
    centered : bool
        True (offline): windows centred on each sample, short runs removed. False (causal):
        trailing windows and the onset delay.

    Returns
    -------
    (n,) bool, True where at rest.
    """
    w = window_samples(t_s, settings.window_s)
    min_len = min_run_samples(t_s, settings)
    n = t_s.size
    raw = np.empty(n, dtype=np.bool_)
    detect_kernel(
        detector_token(settings),
        np.ascontiguousarray(gyro_b_radps),
        np.ascontiguousarray(accel_b_mps2),
        detector_params(calib, settings, w),
        detector_state(w),
        raw,
    )
    out = np.empty(n, dtype=np.bool_)
    if centered:
        centre_mask_kernel(raw, w, min_len, 0, out)
    else:
        onset_mask_kernel(raw, min_len, 0, out)
    return out
