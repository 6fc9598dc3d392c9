"""Motion -> clean IMU signals -> corrupted :class:`~imunav.records.ImuLog` plus :class:`GroundTruth`.

Down-sampling (what a real IMU's anti-aliasing does)
----------------------------------------------------
Output sample k at ``t_k`` stands for the interval ``(t_{k-1}, t_k]`` (for k = 0 the interval is
``(-dt, 0]``, at rest). Two ways to turn the true signal into that sample (``sampling``):

``"average"`` (default: the boxcar average of the true signal, what an averaging IMU outputs)
    Each interval is split into ``oversample`` equal sub-steps (internal rate >= 2 kHz, 20x the
    output rate at 100 Hz). On a sub-step ``[a, b]`` of length h the generator takes the exact
    attitude increment and the exact velocity change,

        phi   = log(rot_wb(a)^T rot_wb(b))                  (rotation vector, rad)
        du_w  = v_w(b) - v_w(a) - g_w h,   g_w = (0, 0, -g)  (integral of a_w - g_w, m/s)
        dv_b  = rot_mid^T du_w,   rot_mid = rot_wb(a) exp(phi / 2)

    so ``phi`` is the integral of the body rate and ``dv_b`` that of the specific force
    ``f_b = rot_wb^T (a_w - g_w)`` over the sub-step (to O(h^3) of the rotation within 0.5 ms).
    ``gyro_k = sum(phi) / dt_k`` and ``accel_k = sum(dv_b) / dt_k`` are the averaged rate and
    specific force, i.e. the raw increments ``dtheta_k / dt_k`` and ``dv_k / dt_k``. A strapdown with
    the usual two-sample coning and sculling corrections returns the truth to O(dt^2) (about 0.2 mm
    and 1e-6 deg over the scenarios at 100 Hz; tests/test_sim_generate.py).

``"increment"`` (an integrating IMU with coning / sculling compensation)
    ``gyro_k = log(rot_wb(t_{k-1})^T rot_wb(t_k)) / dt_k`` (the exact attitude increment) and
    ``accel_k = rot_mid^T (v_w(t_k) - v_w(t_{k-1}) - g_w dt_k) / dt_k`` with ``rot_mid =
    rot_wb(t_{k-1}) exp(gyro_k dt_k / 2)`` (the exact velocity increment in the mid-interval body
    frame). The plain scheme ``rot_k = rot_{k-1} exp(gyro_k dt)``, ``v_k = v_{k-1} + (rot_mid
    accel_k + g_w) dt``, trapezoidal position (as :mod:`imunav.strapdown` does) then reproduces the
    truth to rounding. The two modes differ by the coning / sculling terms, O(dt^2) relative.

In both modes intervals wholly at rest are written exactly: ``gyro = 0`` and ``accel = rot_wb^T
(0, 0, g)`` ((0, 0, g) when level).

Truth frame
-----------
Ground truth is re-expressed in the frame an IMU-only tool can know: origin at the position at
t = 0, z up, initial yaw 0 (a rotation about z, which leaves the body-frame signals unchanged).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from scipy.spatial.transform import Rotation

from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2, rotation_to_euler
from imunav.records import BoolArray, FloatArray, GroundTruth, ImuLog
from imunav.sim.errors import SensorErrors, corrupt, realise
from imunav.sim.motion import MotionLike, MountedMotion, interval_stationary
from imunav.sim.scenarios import SCENARIOS, get_scenario

#: Key of the per-sample rest mask in ``GroundTruth.meta`` (a read-only (n,) bool array).
STATIONARY_KEY = "stationary"

#: Ways an output sample stands for its interval (see the module docstring).
Sampling = Literal["average", "increment"]
SAMPLING_MODES: tuple[str, ...] = get_args(Sampling)

#: Lowest internal (generation) rate, Hz.
MIN_INTERNAL_RATE_HZ = 2000.0

#: Internal sub-steps evaluated at once (bounds the memory of long logs: ~100 MB).
_CHUNK_SUBSTEPS = 400_000


@dataclass(frozen=True, eq=False)
class CleanSignals:
    """Error-free averaged IMU signals and the true state at each output sample.

    Attributes
    ----------
    t_s : (n,)
        Sample times, s (t_0 = 0).
    gyro_b_radps : (n, 3)
        Body rate averaged over each sample interval, body frame, rad/s.
    accel_b_mps2 : (n, 3)
        Specific force averaged over each sample interval, body frame, m/s^2.
    pos_w_m, vel_w_mps : (n, 3)
        True position and velocity at ``t_s`` in the truth frame (origin at start, initial yaw 0).
    quat_wxyz : (n, 4)
        True ``rot_wb`` at ``t_s`` in the truth frame, (w, x, y, z).
    stationary : (n,) bool
        True where the body is at rest over the whole interval ``(t_{k-1}, t_k]``.
    """

    t_s: FloatArray
    gyro_b_radps: FloatArray
    accel_b_mps2: FloatArray
    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    quat_wxyz: FloatArray
    stationary: BoolArray


def default_oversample(rate_hz: float) -> int:
    """Sub-steps per output sample: at least 20 and an internal rate of at least 2 kHz."""
    return max(20, math.ceil(MIN_INTERNAL_RATE_HZ / rate_hz))


def sample_times(
    duration_s: float, rate_hz: float, *, jitter_std_s: float = 0.0, rng: np.random.Generator | None = None
) -> FloatArray:
    """Output sample times ``t_k = k / rate_hz`` for k = 0 .. floor(duration * rate), shape (n,).

    With ``jitter_std_s > 0`` each ``t_k`` (k >= 1) moves by N(0, jitter^2), clipped to +-0.4 / rate so
    that time stays strictly increasing. The jitter is in the true sampling instants (the sensor
    averages over the actual, uneven intervals) and the stamps are exact: each sample has its own dt.
    """
    if not (np.isfinite(rate_hz) and rate_hz > 0.0):
        raise SettingsError(f"rate_hz must be > 0, got {rate_hz!r}")
    if not (np.isfinite(jitter_std_s) and jitter_std_s >= 0.0):
        raise SettingsError(f"jitter_std_s must be >= 0, got {jitter_std_s!r}")
    n = math.floor(duration_s * rate_hz + 1e-6) + 1
    if n < 2:
        raise SettingsError(f"a {duration_s!r} s motion at {rate_hz!r} Hz gives fewer than 2 samples")
    t = np.arange(n, dtype=np.float64) / rate_hz
    if jitter_std_s > 0.0:
        gen = rng if rng is not None else np.random.default_rng(0)
        limit = 0.4 / rate_hz
        t[1:] += np.clip(gen.normal(0.0, jitter_std_s, n - 1), -limit, limit)
    return t


def clean_signals(
    motion: MotionLike,
    t_s: FloatArray,
    *,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    oversample: int | None = None,
    sampling: Sampling = "average",
) -> CleanSignals:
    """Error-free averaged gyro and accelerometer samples of ``motion`` at times ``t_s``.

    Parameters
    ----------
    motion : MotionLike
        The true motion (world frame, z up).
    t_s : (n,) float
        Output sample times, s, strictly increasing, ``t_s[0] = 0`` expected.
    gravity_mps2 : float
        Gravity magnitude g, m/s^2 (``g_w = (0, 0, -g)``).
    oversample : int, optional
        Sub-steps per sample interval in ``"average"`` mode (default :func:`default_oversample`
        of the median rate).
    sampling : {"average", "increment"}
        How a sample stands for its interval (module docstring).

    Returns
    -------
    CleanSignals
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0.0):
        raise SettingsError(f"t_s must be a strictly increasing (n >= 2,) array, got shape {t.shape}")
    if not (np.isfinite(gravity_mps2) and gravity_mps2 > 0.0):
        raise SettingsError(f"gravity_mps2 must be > 0, got {gravity_mps2!r}")
    m = oversample if oversample is not None else default_oversample(float(1.0 / np.median(np.diff(t))))
    if m < 1:
        raise SettingsError(f"oversample must be >= 1, got {m!r}")
    if sampling not in SAMPLING_MODES:
        raise SettingsError(f"sampling must be one of {SAMPLING_MODES}, got {sampling!r}")
    n = t.size
    t_prev = np.concatenate([[t[0] - (t[1] - t[0])], t[:-1]])
    stationary = interval_stationary(motion, t_prev, t)

    rot_k = motion.rotation(t)
    gravity_w = np.array([0.0, 0.0, gravity_mps2])
    gyro = np.zeros((n, 3))
    accel = np.asarray(rot_k.inv().apply(np.tile(gravity_w, (n, 1))), dtype=np.float64)

    moving = np.flatnonzero(~stationary)
    chunk = max(1, _CHUNK_SUBSTEPS // (m + 1 if sampling == "average" else 2))
    for lo in range(0, moving.size, chunk):
        idx = moving[lo : lo + chunk]
        if sampling == "average":
            gyro[idx], accel[idx] = _averaged(motion, t_prev[idx], t[idx], m, gravity_w)
        else:
            gyro[idx], accel[idx] = _increments(motion, t_prev[idx], t[idx], gravity_w)

    # Truth frame: origin at the start, initial yaw 0 (paper §3 starts every test at (0, 0, 0)).
    p0 = motion.position(np.array([t[0]]))[0]
    yaw0 = float(rotation_to_euler(motion.rotation(np.array([t[0]])))[0, 2])
    rebase = Rotation.from_euler("z", -yaw0)
    pos = np.asarray(rebase.apply(motion.position(t) - p0), dtype=np.float64)
    vel = np.asarray(rebase.apply(motion.velocity(t)), dtype=np.float64)
    rot_truth = rebase * rot_k if yaw0 != 0.0 else rot_k
    quat = np.roll(rot_truth.as_quat(canonical=True), 1, axis=-1)
    return CleanSignals(t, gyro, accel, pos.reshape(n, 3), vel.reshape(n, 3), quat, stationary)


def _increments(
    motion: MotionLike, t_lo: FloatArray, t_hi: FloatArray, gravity_w: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Exact attitude and (mid-frame) velocity increments over ``(t_lo, t_hi]`` / dt, each (k, 3)."""
    dt = (t_hi - t_lo)[:, None]
    # consecutive intervals share their ends: evaluate the motion once per distinct time
    t_all, where = np.unique(np.concatenate([t_lo, t_hi]), return_inverse=True)
    rot_all, vel_all = motion.rotation(t_all), motion.velocity(t_all)
    lo, hi = where[: t_lo.size], where[t_lo.size :]
    rot_a, rot_b = rot_all[lo], rot_all[hi]
    dtheta = (rot_a.inv() * rot_b).as_rotvec()
    rot_mid = rot_a * Rotation.from_rotvec(0.5 * dtheta)
    du_w = vel_all[hi] - vel_all[lo] + gravity_w * dt
    dv = rot_mid.inv().apply(du_w)
    return np.asarray(dtheta / dt, dtype=np.float64), np.asarray(dv / dt, dtype=np.float64)


def _averaged(
    motion: MotionLike, t_lo: FloatArray, t_hi: FloatArray, m: int, gravity_w: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Averaged body rate and specific force over intervals ``(t_lo, t_hi]``, each (k, 3)."""
    k = t_lo.size
    frac = np.arange(m + 1, dtype=np.float64) / m
    dt = t_hi - t_lo
    tf = t_lo[:, None] + dt[:, None] * frac[None, :]
    tf[:, -1] = t_hi  # the interval ends exactly at the sample time
    quat = motion.rotation(tf.ravel()).as_quat().reshape(k, m + 1, 4)
    vel = np.asarray(motion.velocity(tf.ravel()), dtype=np.float64).reshape(k, m + 1, 3)
    rot_a = Rotation.from_quat(quat[:, :-1].reshape(-1, 4))
    rot_b = Rotation.from_quat(quat[:, 1:].reshape(-1, 4))
    phi = (rot_a.inv() * rot_b).as_rotvec()  # (k*m, 3): integral of the body rate per sub-step
    h = np.diff(tf, axis=1).reshape(-1, 1)
    du_w = (vel[:, 1:] - vel[:, :-1]).reshape(-1, 3) + gravity_w * h  # integral of a_w - g_w
    rot_mid = rot_a * Rotation.from_rotvec(0.5 * phi)
    dv_b = rot_mid.inv().apply(du_w)  # integral of f_b per sub-step
    gyro = phi.reshape(k, m, 3).sum(axis=1) / dt[:, None]
    accel = dv_b.reshape(k, m, 3).sum(axis=1) / dt[:, None]
    return np.asarray(gyro, dtype=np.float64), np.asarray(accel, dtype=np.float64)


def simulate(
    scenario: str | MotionLike,
    *,
    rate_hz: float = 100.0,
    errors: SensorErrors | None = None,
    seed: int = 0,
    gravity_mps2: float = STANDARD_GRAVITY_MPS2,
    jitter_std_s: float = 0.0,
    oversample: int | None = None,
    sampling: Sampling = "average",
    **scenario_kwargs: Any,
) -> tuple[ImuLog, GroundTruth]:
    """Simulate an IMU recording of a scenario (by name) or of a motion object.

    Parameters
    ----------
    scenario : str or MotionLike
        A name from :data:`imunav.sim.SCENARIOS` (its keyword parameters go in ``scenario_kwargs``)
        or a motion object (then ``scenario_kwargs`` must be empty).
    rate_hz : float
        Output sample rate, Hz. Samples are at ``k / rate_hz``, k = 0 .. floor(duration * rate).
    errors : SensorErrors, optional
        Sensor error model; default ``SensorErrors()`` (consumer MEMS); ``SensorErrors.clean()`` for none.
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the identical log and truth.
    gravity_mps2 : float
        Gravity magnitude, m/s^2 (at rest, level, the accelerometer reads (0, 0, +g)).
    jitter_std_s : float
        Std of the sampling-instant jitter, s (0: uniform sampling); see :func:`sample_times`.
    oversample : int, optional
        Internal sub-steps per sample (default: >= 20 and >= 2 kHz internal rate).
    sampling : {"average", "increment"}
        ``"average"``: boxcar average of the internal-rate signal (a real IMU's anti-aliasing);
        ``"increment"``: exact coning/sculling-compensated increments / dt (module docstring).
    **scenario_kwargs
        Keyword parameters of the named scenario (``duration_s``, ``roll_deg``, ...).

    Returns
    -------
    log : ImuLog
        Corrupted readings; ``t_s`` starts at 0. ``meta`` names the scenario, seed, rate and settings.
    truth : GroundTruth
        True position, velocity and attitude at each sample (origin at start, z up, initial yaw 0),
        the true per-sample biases (drift and random walk included), in ``meta["motion"]`` what
        the motion says of itself (a quadrotor's drag, lever arm, rotor rotation and drawn
        parameters; empty for a plain :class:`~imunav.sim.Motion`), and in
        ``meta["stationary"]`` a read-only (n,) bool mask: True where the body was at rest over the
        whole sample interval (so the clean reading is exactly the rest reading).
    """
    errors = errors if errors is not None else SensorErrors()
    if isinstance(scenario, str):
        name = scenario
        entry = SCENARIOS.get(scenario)
        draw = dict(scenario_kwargs)
        if entry is not None and "seed" in inspect.signature(entry.function).parameters:
            draw.setdefault("seed", int(seed))  # flights drawn per seed (imunav.sim.flights)
        motion: MotionLike = get_scenario(scenario, **draw)
    else:
        if scenario_kwargs:
            raise SettingsError(f"scenario keyword arguments {sorted(scenario_kwargs)} need a scenario name")
        motion = scenario
        name = str(getattr(scenario, "name", type(scenario).__name__))
    if not isinstance(seed, int | np.integer):
        raise SettingsError(f"seed must be an integer, got {seed!r}")

    describe = getattr(motion, "meta", None)
    motion_meta = describe() if callable(describe) else {}
    root = np.random.default_rng(int(seed))
    gyro_rng, accel_rng, jitter_rng, mount_rng = root.spawn(4)  # the first three as before
    mount = errors.draw_mounting(mount_rng)
    if np.any(mount != 0.0):
        motion = MountedMotion(motion, Rotation.from_rotvec(mount))
    t = sample_times(motion.duration_s, rate_hz, jitter_std_s=jitter_std_s, rng=jitter_rng)
    clean = clean_signals(motion, t, gravity_mps2=gravity_mps2, oversample=oversample, sampling=sampling)
    gyro_real, gyro_noise = realise(errors.gyro, t, gyro_rng)
    accel_real, accel_noise = realise(errors.accel, t, accel_rng)
    gyro = corrupt(clean.gyro_b_radps, errors.gyro, gyro_real, gyro_noise)
    accel = corrupt(clean.accel_b_mps2, errors.accel, accel_real, accel_noise)

    stationary = clean.stationary.copy()
    stationary.flags.writeable = False
    settings = {
        "scenario": name,
        "scenario_kwargs": dict(scenario_kwargs),
        "seed": int(seed),
        "rate_hz": float(rate_hz),
        "gravity_mps2": float(gravity_mps2),
        "jitter_std_s": float(jitter_std_s),
        "sampling": sampling,
        "oversample": oversample if oversample is not None else default_oversample(rate_hz),
    }
    log = ImuLog(
        t,
        gyro,
        accel,
        {"source": "imunav.sim", "format": "simulation", **settings, "errors": errors.as_dict()},
    )
    truth = GroundTruth(
        t,
        clean.pos_w_m,
        quat_wxyz=clean.quat_wxyz,
        vel_w_mps=clean.vel_w_mps,
        gyro_bias_b_radps=gyro_real.bias,
        accel_bias_b_mps2=accel_real.bias,
        meta={
            "source": "imunav.sim",
            "frame": "origin at the start, z up (gravity-aligned), initial yaw 0",
            **settings,
            "errors": errors.as_dict(),
            "drawn": {
                "gyro": gyro_real.as_dict(),
                "accel": accel_real.as_dict(),
                "mounting_rotvec_rad": mount.tolist(),
            },
            "motion": motion_meta,
            STATIONARY_KEY: stationary,
        },
    )
    return log, truth
