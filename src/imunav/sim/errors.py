"""Sensor error models: the paper's measurement models plus what a MEMS datasheet gives.

Each triad (gyroscope or accelerometer) reads, per output sample k,

    y_k = sat(quant( diag(1 + s) @ M @ x_k + b(t_k) + n_k ))

* ``x_k`` the true averaged signal (body rate, rad/s, or specific force, m/s^2);
* ``b(t) = b0 + d t + w(t)``: constant bias ``b0`` (paper eq. 1 ``b_Bi``, eq. 2 ``delta_Bi``), a
  temperature-like linear drift ``d`` (units/s) and a bias random walk ``w`` (density in
  units/sqrt(s), ``w(0) = 0``);
* ``n_k`` white noise, independent per sample and axis (paper eq. 1 ``epsilon_Bi``, eq. 2 ``n_Bi``),
  std given per sample (not as a density: it does not change with the rate);
* ``s`` per-axis scale-factor error (fraction), ``M = I + E`` the small-angle axis
  misalignment / non-orthogonality matrix (``E`` off-diagonal, rad, zero diagonal);
* ``quant`` rounding to the LSB (off when ``lsb = 0``), ``sat`` clipping to +-``range``.

Beside the triads, ``SensorErrors.mounting_max_rad`` draws a fixed rotation of the sensor against
the vehicle body (mounting, "axis-to-frame" misalignment: up to 1 deg by default). Truth is then
expressed in the sensor's own frame (the frame an IMU-only tool knows), so the mounting changes
which sensor axes see the motion; the triads' own non-orthogonality (``M``, "axis-to-axis",
0.1 deg by default, an ADIS16448-class figure of 0.05 deg doubled) is an error no IMU-only tool can
see at rest.

Every constant has a fixed part and a per-seed random part (``bias`` + ``bias_sigma`` N(0, 1), ...).
Each component draws from its own child generator, so turning one error off (sigma 0) leaves the
others' realisations unchanged for the same seed.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from imunav.errors import SettingsError
from imunav.records import FloatArray

Vec3 = tuple[float, float, float]

_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_DEG = math.pi / 180.0

#: Child-generator order inside one triad (fixed: changing it changes every realisation).
_STREAMS = ("bias", "drift", "scale", "misalignment", "random_walk", "noise")


def _iso(value: float) -> Vec3:
    return (value, value, value)


def _as_vec3(name: str, value: Any, *, nonnegative: bool) -> Vec3:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape == ():
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise SettingsError(f"{name} must be a number or 3 finite numbers, got {value!r}")
    if nonnegative and np.any(arr < 0.0):
        raise SettingsError(f"{name} must be >= 0, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class TriadErrors:
    """Errors of one sensor triad, in the sensor's unit U (rad/s for a gyro, m/s^2 for an accelerometer).

    Per-axis fields are (x, y, z) tuples; a scalar is accepted at run time and broadcast.

    Attributes
    ----------
    bias : (3,) U
        Fixed constant bias.
    bias_sigma : (3,) U
        Std of a per-seed random constant bias added to ``bias``.
    drift_per_s : (3,) U/s
        Fixed linear bias trend (temperature-like warm-up drift).
    drift_sigma_per_s : (3,) U/s
        Std of a per-seed random linear trend added to ``drift_per_s``.
    random_walk_per_sqrt_s : (3,) U/sqrt(s)
        Bias random-walk density: the bias changes by N(0, (q^2 dt)) per sample of step dt.
    noise_std : (3,) U
        White-noise std per output sample.
    scale_factor : (3,)
        Fixed scale-factor error (fraction: 0.002 is 0.2 %).
    scale_sigma : (3,)
        Std of a per-seed random scale-factor error added to ``scale_factor``.
    misalignment_max_rad : float
        Each off-diagonal element of ``E`` is drawn uniformly in +-this, rad (axis non-orthogonality).
    lsb : float
        Quantisation step, U; 0 turns quantisation off.
    range : float
        Saturation: readings are clipped to +-range, U (``inf`` for none).
    """

    bias: Vec3 = _ZERO3
    bias_sigma: Vec3 = _ZERO3
    drift_per_s: Vec3 = _ZERO3
    drift_sigma_per_s: Vec3 = _ZERO3
    random_walk_per_sqrt_s: Vec3 = _ZERO3
    noise_std: Vec3 = _ZERO3
    scale_factor: Vec3 = _ZERO3
    scale_sigma: Vec3 = _ZERO3
    misalignment_max_rad: float = 0.0
    lsb: float = 0.0
    range: float = math.inf

    def __post_init__(self) -> None:
        for name in ("bias", "drift_per_s", "scale_factor"):
            object.__setattr__(self, name, _as_vec3(name, getattr(self, name), nonnegative=False))
        for name in ("bias_sigma", "drift_sigma_per_s", "random_walk_per_sqrt_s", "noise_std", "scale_sigma"):
            object.__setattr__(self, name, _as_vec3(name, getattr(self, name), nonnegative=True))
        if not (np.isfinite(self.misalignment_max_rad) and 0.0 <= self.misalignment_max_rad <= 0.1):
            raise SettingsError(
                f"misalignment_max_rad must be in [0, 0.1] rad, got {self.misalignment_max_rad!r}"
            )
        if not (np.isfinite(self.lsb) and self.lsb >= 0.0):
            raise SettingsError(f"lsb must be finite and >= 0, got {self.lsb!r}")
        if not (self.range > 0.0):
            raise SettingsError(f"range must be > 0, got {self.range!r}")

    @classmethod
    def clean(cls) -> TriadErrors:
        """No error at all: the reading is the true averaged signal."""
        return cls()

    @classmethod
    def mems_gyro(cls) -> TriadErrors:
        """A consumer MEMS gyro (MPU-6050/ICM-20602 class), rad/s."""
        return cls(
            bias_sigma=_iso(0.004),
            drift_sigma_per_s=_iso(1e-5),
            random_walk_per_sqrt_s=_iso(1e-5),
            noise_std=_iso(0.002),
            scale_sigma=_iso(0.002),
            misalignment_max_rad=0.1 * _DEG,
            range=2000.0 * _DEG,
        )

    @classmethod
    def mems_accel(cls) -> TriadErrors:
        """A consumer MEMS accelerometer (MPU-6050/ICM-20602 class), m/s^2."""
        return cls(
            bias_sigma=_iso(0.04),
            drift_sigma_per_s=_iso(1e-4),
            random_walk_per_sqrt_s=_iso(1e-4),
            noise_std=_iso(0.02),
            scale_sigma=_iso(0.002),
            misalignment_max_rad=0.1 * _DEG,
            range=16.0 * 9.80665,
        )

    @property
    def is_clean(self) -> bool:
        """True when the triad adds no error (ignoring a saturation range the signal never reaches)."""
        return replace(self, range=math.inf) == TriadErrors()

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view for metadata and JSON."""
        return asdict(self)


@dataclass(frozen=True)
class SensorErrors:
    """Errors of both triads. The defaults are a realistic consumer MEMS IMU.

    Attributes
    ----------
    gyro : TriadErrors
        Gyroscope errors, rad/s (paper eq. 2).
    accel : TriadErrors
        Accelerometer errors, m/s^2 (paper eq. 1).
    mounting_max_rad : float
        Mounting misalignment of the sensor against the body: each rotation-vector component is
        drawn uniformly in +-this, rad (truth stays in the sensor's own frame).
    """

    gyro: TriadErrors = field(default_factory=TriadErrors.mems_gyro)
    accel: TriadErrors = field(default_factory=TriadErrors.mems_accel)
    mounting_max_rad: float = 1.0 * _DEG

    def __post_init__(self) -> None:
        if not (np.isfinite(self.mounting_max_rad) and 0.0 <= self.mounting_max_rad <= 0.2):
            raise SettingsError(f"mounting_max_rad must be in [0, 0.2] rad, got {self.mounting_max_rad!r}")

    def draw_mounting(self, rng: np.random.Generator) -> FloatArray:
        """Rotation vector (body -> sensor), rad: each component uniform in +-``mounting_max_rad``."""
        return np.asarray(rng.uniform(-1.0, 1.0, 3) * self.mounting_max_rad, dtype=np.float64)

    @classmethod
    def clean(cls) -> SensorErrors:
        """No sensor error: readings are the true averaged signals."""
        return cls(gyro=TriadErrors.clean(), accel=TriadErrors.clean(), mounting_max_rad=0.0)

    @classmethod
    def mems(cls) -> SensorErrors:
        """The default consumer-MEMS model (same as ``SensorErrors()``)."""
        return cls()

    @classmethod
    def paper(cls) -> SensorErrors:
        """The paper's model: constant bias + white noise only (eq. 1, 2) at its sensor's levels.

        Gyro (paper §3.1, static test): the readings span -0.0020..0.0026, -0.0067..0.0061 and
        -0.0060..0.0069 rad/s on X, Y, Z. The range of ~1000 normal samples is 6.47 sigma on
        average, so the noise std is about (0.0007, 0.002, 0.002) rad/s (a ±3 sigma reading of the
        same ranges would give 0.0008, 0.0022, 0.0022), and the mid-ranges give the bias
        (0.0003, -0.0003, 0.00045) rad/s. The paper gives no accelerometer levels: typical MEMS
        (bias sigma 0.04 m/s^2 drawn per seed, noise 0.02 m/s^2). No drift, scale or misalignment.
        """
        return cls(
            gyro=TriadErrors(bias=(0.0003, -0.0003, 0.00045), noise_std=(0.0007, 0.002, 0.002)),
            accel=TriadErrors(bias_sigma=_iso(0.04), noise_std=_iso(0.02)),
            mounting_max_rad=0.0,
        )

    def as_dict(self) -> dict[str, Any]:
        """Plain-Python view for metadata and JSON."""
        return {
            "gyro": self.gyro.as_dict(),
            "accel": self.accel.as_dict(),
            "mounting_max_rad": self.mounting_max_rad,
        }


@dataclass(frozen=True, eq=False)
class TriadRealisation:
    """What one seed drew for one triad, and the resulting per-sample bias.

    Attributes
    ----------
    bias0 : (3,) U
        Constant bias (fixed + drawn).
    drift_per_s : (3,) U/s
        Linear trend (fixed + drawn).
    scale_factor : (3,)
        Scale-factor error (fixed + drawn), fraction.
    misalignment : (3, 3)
        ``M = I + E``, the axis (non-orthogonality) matrix applied to the true signal.
    bias : (n, 3) U
        ``b(t_k) = bias0 + drift_per_s t_k + w(t_k)`` at each sample, random walk included.
    """

    bias0: FloatArray
    drift_per_s: FloatArray
    scale_factor: FloatArray
    misalignment: FloatArray
    bias: FloatArray

    @property
    def sensor_matrix(self) -> FloatArray:
        """``diag(1 + s) @ M``, (3, 3): the reading's linear part."""
        return np.asarray((1.0 + self.scale_factor)[:, None] * self.misalignment, dtype=np.float64)

    def as_dict(self) -> dict[str, Any]:
        """The drawn constants as plain lists (the per-sample bias is left out)."""
        return {
            "bias0": self.bias0.tolist(),
            "drift_per_s": self.drift_per_s.tolist(),
            "scale_factor": self.scale_factor.tolist(),
            "misalignment": self.misalignment.tolist(),
        }


def realise(
    errors: TriadErrors, t_s: ArrayLike, rng: np.random.Generator
) -> tuple[TriadRealisation, FloatArray]:
    """Draw one seed's errors for a triad and the white noise of every sample.

    Parameters
    ----------
    errors : TriadErrors
    t_s : (n,) float
        Sample times, s (strictly increasing); the random-walk step of sample k is ``t_k - t_{k-1}``.
    rng : numpy.random.Generator
        The triad's generator; one child per component is spawned from it (see module docstring).

    Returns
    -------
    realisation : TriadRealisation
    noise : (n, 3) U
        White noise to add to each sample.
    """
    t = np.asarray(t_s, dtype=np.float64)
    n = t.size
    streams = dict(zip(_STREAMS, rng.spawn(len(_STREAMS)), strict=True))
    bias0 = np.asarray(errors.bias) + np.asarray(errors.bias_sigma) * streams["bias"].standard_normal(3)
    drift = np.asarray(errors.drift_per_s) + np.asarray(errors.drift_sigma_per_s) * streams[
        "drift"
    ].standard_normal(3)
    scale = np.asarray(errors.scale_factor) + np.asarray(errors.scale_sigma) * streams[
        "scale"
    ].standard_normal(3)
    offdiag = streams["misalignment"].uniform(-1.0, 1.0, size=(3, 3)) * errors.misalignment_max_rad
    np.fill_diagonal(offdiag, 0.0)
    misalignment = np.eye(3) + offdiag
    steps = np.sqrt(np.diff(t, prepend=t[0]))[:, None]  # step 0 is 0: w(t_0) = 0
    walk = np.cumsum(
        steps * np.asarray(errors.random_walk_per_sqrt_s) * streams["random_walk"].standard_normal((n, 3)),
        axis=0,
    )
    bias = bias0 + drift * (t - t[0])[:, None] + walk
    noise = np.asarray(errors.noise_std) * streams["noise"].standard_normal((n, 3))
    realisation = TriadRealisation(bias0, drift, scale, misalignment, np.asarray(bias, dtype=np.float64))
    return realisation, np.asarray(noise, dtype=np.float64)


def corrupt(
    clean: FloatArray, errors: TriadErrors, realisation: TriadRealisation, noise: FloatArray
) -> FloatArray:
    """Apply the measurement model of the module docstring to true signals ``clean``, shape (n, 3)."""
    reading = clean @ realisation.sensor_matrix.T + realisation.bias + noise
    if errors.lsb > 0.0:
        reading = np.round(reading / errors.lsb) * errors.lsb
    if np.isfinite(errors.range):
        reading = np.clip(reading, -errors.range, errors.range)
    return np.asarray(reading, dtype=np.float64)
