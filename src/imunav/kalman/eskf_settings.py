"""Settings of the error-state filter (:mod:`imunav.kalman.eskf`): the frozen record, the noise
from a static period or a Kalibr ``imu.yaml``, and the parameter array the kernels read."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.stats import chi2

from imunav.drag import DragModel
from imunav.errors import SettingsError
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.kalman.eskf_kernels import (
    P_ACCEL_PSD,
    P_ACCEL_REJECT,
    P_ACCEL_RW_PSD,
    P_COV_PERIOD,
    P_DRAG_ARM,
    P_DRAG_MU,
    P_DRAG_ROT,
    P_DRAG_VAR,
    P_FORCE_AFTER_S,
    P_GATE_AUX,
    P_GATE_DRAG,
    P_GATE_MOTION,
    P_GATE_REST,
    P_GRAV_FLOOR_VAR,
    P_GRAV_MOTION_VAR,
    P_GRAVITY,
    P_GROUND_SWITCH_S,
    P_GYRO_PSD,
    P_GYRO_RW_PSD,
    P_GYRO_SCALE_VAR,
    P_HOLD_VAR,
    P_HOVER_FORCE,
    P_HOVER_TAU_S,
    P_HOVER_TILT_VAR,
    P_STILL_FLOOR_VAR,
    P_TURN_ARM,
    P_USE_DRAG,
    P_USE_HOLD,
    P_USE_MOTION_GRAVITY,
    P_USE_REST_GRAVITY,
    P_USE_STILL_TEST,
    P_USE_ZERO_RATE,
    P_VERT_VAR,
    P_ZERO_RATE_FLOOR_VAR,
    P_ZUPT_VAR,
    PARAM_SIZE,
)
from imunav.kalman.gravity_motion import (
    ACCEL_REJECTION_MPS2,
    HOVER_TAU_S,
    HOVER_TILT_STD_RAD,
    MOTION_GATE_PROBABILITY,
)
from imunav.records import Calibration, FloatArray

__all__ = ["EskfSettings", "gravity_of", "params_array", "settings_from_calibration", "settings_from_kalibr"]


@dataclass(frozen=True)
class EskfSettings:
    """Error-state filter settings (SI; densities per sqrt(Hz), random walks per sqrt(s)).

    Attributes
    ----------
    gyro_noise_radps_per_sqrt_hz, accel_noise_mps2_per_sqrt_hz : float
        White-noise densities (Kalibr ``*_noise_density``); std per sample = density * sqrt(fs).
    gyro_bias_rw_radps_per_sqrt_s, accel_bias_rw_mps2_per_sqrt_s : float
        Bias random-walk densities (Kalibr ``*_random_walk``).
    accel_bias_std_mps2, zupt_std_mps : float
        Prior std of the accelerometer bias left after levelling (it hides in the levelled
        tilt); std of the zero-velocity measurement.
    zero_rate_floor_radps, gravity_floor_mps2 : float
        Added (in quadrature) to the block-mean noise of the zero-rate / rest-gravity updates.
    gravity_motion_std_mps2 : float
        Std of the gravity measurement in motion: it must cover the acceleration that passes the
        rejection test. A horizontal acceleration a changes |f| only by about a^2 / 2g (a
        multirotor tilts with it), so ``accel_rejection_mps2`` = 0.1 lets a through up to
        sqrt(2 g 0.1) = 1.4 m/s^2. 1.0 m/s^2, measured against 0.5 (the earlier default) and 1.5:
        with 0.5 the filter took those blocks as 3 deg-accurate tilt looks, and on the simulated
        MEMS legs check one seed ended 430 % of path off (a wrong tilt that then failed every
        later rest's stillness test); the 600 s flight's tilt RMSE is 1.34 / 0.85 / 0.81 deg
        (0.5 / 1.0 / 1.5), EuRoC V1_02's error at +10 s 2.13 / 1.75 / 1.80 m, but V1_01 (a slow
        flight) at +30 s 5.3 / 12.2 / 17.8 m.
    position_hold : bool, position_hold_std_m : float
        Hold the position of a rest run (from its first accepted block) while it lasts.
    gate_probability : float
        Chi-square probability of the zero-velocity gate (3 dof) that accepts a rest candidate.
    aux_gate_probability, motion_gate_probability : float
        Same for the other rest updates and for gravity aiding in motion.
    rest_force_after_s : float
        A candidate run rejected this long is accepted without the velocity gate (``inf``: never);
        never one that fails the stillness test.
    still_test : bool, still_floor_mps2 : float
        Test a candidate's rate and specific force against the state first (False: the velocity
        gate alone decides); the floor is added in quadrature to that test's specific-force noise.
    turn_rest : bool
        Also a zero-velocity (and gravity, not zero-rate) update while the body turns in place
        about the vertical, as at a yaw at hover (:mod:`imunav.candidates`): the pipeline then
        runs the turn detector. (The filter honours CAND_TURN codes it is given either way.)
    turn_lever_arm_m : float
        Largest distance of the IMU from a turn's axis: a turn block's zero-velocity variance
        gets (|w| r)^2 and its gravity variance (|w|^2 r)^2 (the IMU's velocity and centripetal
        acceleration on that arm), w the block's bias-corrected rate. 0.02 m: a multirotor's IMU
        near its centre (EuRoC's, fitted with the drag model: 2-3 cm off the yaw axis). On the
        simulated checks (no lever arm) 0.05 m costs legs-minjerk 0.457 -> 0.500 % of path.
    drag : DragModel or None
        Rotor-drag aiding in flight (:mod:`imunav.kalman.eskf_aiding`); None: off.
    drag_gate_probability : float
        Chi-square probability (2 dof) of the drag update's gate.
    vertical_prior_mps : float or None
        In flight, the vertical speed is 0 within this std (one independent look per second); None: off.
    ground_switch_s : float
        Motion this long in a row means take-off, accepted rest this long means landed (drag and the
        vertical prior act in the air only).
    gyro_bias_std_radps : float or None
        Prior std of the initial gyro bias; None: the static period's (noise variance / n). Give
        it when there was no static period (CLI ``--no-static``: 0.01 rad/s, a MEMS turn-on bias).
    gyro_scale_std : float
        Gyro scale-factor (and axis misalignment) uncertainty k: attitude noise k^2 per radian
        turned. 0.002: the simulator's MEMS model (0.2 % per axis; datasheets give 0.2-1 %).
        With 0 the filter takes its attitude after a 30-60 deg roll as exact to the noise level,
        and the specific force of the next rest then fails its stillness test (MEMS roll seed
        4: the whole 3 s final rest refused, 0.54 deg). Measured (MEMS, 20 seeds, median) 0 ->
        0.002: roll 0.064 -> 0.059 deg (p90 0.179 -> 0.141); quad-minjerk 0.834 -> 0.781 % of
        path, yaw-translate 0.892 -> 0.809, legs 0.321 -> 0.294; the 600 s flight's tilt RMSE
        0.85 -> 0.96 deg; EuRoC V1_02 at +30 s 34.1 -> 28.9 m; PX4 bench tilt against EKF2 1.03 ->
        0.75 deg. The foot preset keeps 0 (a swing turns the foot ~1 rad a step).
    cov_period_s : float
        Covariance epoch period (0: every sample); the updates run at the epochs.
    zero_rate, rest_gravity, motion_gravity : bool
        Enable the zero-rate and rest-gravity updates and gravity aiding in motion.
    accel_rejection_mps2 : float
        Gravity aiding in motion only when | |f| - reference | is at most this. The reference starts
        at |f_static| (what the accelerometer read at rest, bias included) and follows the
        accelerometer bias along the vertical (``hover_tau_s``).
    hover_tau_s : float
        Time constant, s, of the reference's exponential mean of the world-vertical specific
        force (a vehicle cannot accelerate up or down for long: that mean is g plus the vertical
        bias). ``inf``: the fixed |f_static|. 60 s: on the simulated 1 h MEMS flight (accel bias
        drift 1e-4 m/s^2/s) the fixed reference let 6 of 20 seeds diverge (tilt RMSE 33-81 deg).
    hover_tilt_std_rad : float
        The reference follows only while the filter's horizontal tilt std (root of the sum of
        both tilt variances) is at most this: 0.05 rad (2.9 deg), where a tilt error moves the
        vertical it reads by g phi^2 / 2 = 0.012 m/s^2, an eighth of the rejection window.
    gravity_mps2 : float or None
        Gravity magnitude the filter uses: standard gravity by default (as PX4 EKF2 and Fusion
        assume), or a known local value. The static period's |mean f| - g is then a reading of
        the accelerometer bias along the static vertical (:func:`imunav.kalman.eskf.initial_state`),
        which after a tilt no longer looks like a tilt. None: the static period's |mean f|, which
        hides that bias in g for good (simulated 30-60 deg roll, MEMS: 0.097 deg final roll error
        against 0.059 with standard gravity).
    gravity_std_mps2 : float
        How far the true local gravity may be from ``gravity_mps2``: 0.02 m/s^2 for standard
        gravity (sea level spans 9.780-9.832 m/s^2, and -3 mm/s^2 per km of height); smaller for
        a surveyed local value.
    """

    gyro_noise_radps_per_sqrt_hz: float = 2e-4
    accel_noise_mps2_per_sqrt_hz: float = 2e-3
    gyro_bias_rw_radps_per_sqrt_s: float = 1e-4
    accel_bias_rw_mps2_per_sqrt_s: float = 1e-3
    accel_bias_std_mps2: float = 0.05
    zupt_std_mps: float = 0.01
    zero_rate_floor_radps: float = 1e-4
    gravity_floor_mps2: float = 0.005
    gravity_motion_std_mps2: float = 1.0
    position_hold: bool = False
    position_hold_std_m: float = 0.002
    gate_probability: float = 0.999
    aux_gate_probability: float = 0.9999
    motion_gate_probability: float = MOTION_GATE_PROBABILITY
    rest_force_after_s: float = 1.0
    cov_period_s: float = 0.05
    zero_rate: bool = True
    rest_gravity: bool = True
    motion_gravity: bool = True
    accel_rejection_mps2: float = ACCEL_REJECTION_MPS2
    hover_tau_s: float = HOVER_TAU_S
    hover_tilt_std_rad: float = HOVER_TILT_STD_RAD
    gravity_mps2: float | None = STANDARD_GRAVITY_MPS2
    gravity_std_mps2: float = 0.02
    still_test: bool = True
    turn_rest: bool = True
    turn_lever_arm_m: float = 0.02
    still_floor_mps2: float = 0.0
    gyro_scale_std: float = 0.002
    gyro_bias_std_radps: float | None = None
    drag: DragModel | None = None
    drag_gate_probability: float = 0.999
    vertical_prior_mps: float | None = None
    ground_switch_s: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "gyro_noise_radps_per_sqrt_hz",
            "accel_noise_mps2_per_sqrt_hz",
            "zupt_std_mps",
            "gravity_motion_std_mps2",
            "position_hold_std_m",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SettingsError(f"{name} must be finite and > 0, got {value!r}")
        for name in (
            "gyro_bias_rw_radps_per_sqrt_s",
            "accel_bias_rw_mps2_per_sqrt_s",
            "accel_bias_std_mps2",
            "zero_rate_floor_radps",
            "gravity_floor_mps2",
            "cov_period_s",
            "accel_rejection_mps2",
            "still_floor_mps2",
            "gyro_scale_std",
            "turn_lever_arm_m",
            "gravity_std_mps2",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise SettingsError(f"{name} must be finite and >= 0, got {value!r}")
        for name in (
            "gate_probability",
            "aux_gate_probability",
            "motion_gate_probability",
            "drag_gate_probability",
        ):
            value = getattr(self, name)
            if not 0.0 < value < 1.0:
                raise SettingsError(f"{name} must be in (0, 1), got {value!r}")
        if self.gravity_mps2 is not None and not 5.0 < self.gravity_mps2 < 15.0:
            raise SettingsError(f"gravity_mps2 must be a gravity in m/s^2 (5..15), got {self.gravity_mps2!r}")
        if self.gyro_bias_std_radps is not None and not (
            math.isfinite(self.gyro_bias_std_radps) and self.gyro_bias_std_radps > 0.0
        ):
            raise SettingsError(
                f"gyro_bias_std_radps must be finite and > 0, got {self.gyro_bias_std_radps!r}"
            )
        if self.vertical_prior_mps is not None and not (
            math.isfinite(self.vertical_prior_mps) and self.vertical_prior_mps > 0.0
        ):
            raise SettingsError(f"vertical_prior_mps must be finite and > 0, got {self.vertical_prior_mps!r}")
        if not (math.isfinite(self.hover_tilt_std_rad) and self.hover_tilt_std_rad > 0.0):
            raise SettingsError(f"hover_tilt_std_rad must be finite and > 0, got {self.hover_tilt_std_rad!r}")
        if not self.hover_tau_s > 0.0:  # (inf: a fixed reference)
            raise SettingsError(f"hover_tau_s must be > 0 (inf: fixed), got {self.hover_tau_s!r}")
        if not (math.isfinite(self.ground_switch_s) and self.ground_switch_s > 0.0):
            raise SettingsError(f"ground_switch_s must be finite and > 0, got {self.ground_switch_s!r}")
        if self.drag is not None and not isinstance(self.drag, DragModel):
            raise SettingsError(f"drag must be a DragModel (imunav.drag.read_drag_yaml), got {self.drag!r}")
        if not self.rest_force_after_s >= 0.0:
            raise SettingsError(f"rest_force_after_s must be >= 0, got {self.rest_force_after_s!r}")


def settings_from_calibration(calib: Calibration, base: EskfSettings = EskfSettings()) -> EskfSettings:
    """``base`` with the white-noise densities of the static segment.

    A white noise of variance sigma^2 sampled at fs has density sigma / sqrt(fs) (per sqrt(Hz));
    fs is the static segment's mean rate, sigma^2 the mean of the per-axis variances.
    """
    fs = (calib.n_samples - 1) / (calib.stop_s - calib.start_s)
    return replace(
        base,
        gyro_noise_radps_per_sqrt_hz=math.sqrt(float(np.mean(calib.gyro_var_b)) / fs),
        accel_noise_mps2_per_sqrt_hz=math.sqrt(float(np.mean(calib.accel_var_b)) / fs),
    )


_KALIBR_KEYS = {
    "gyroscope_noise_density": "gyro_noise_radps_per_sqrt_hz",
    "gyroscope_random_walk": "gyro_bias_rw_radps_per_sqrt_s",
    "accelerometer_noise_density": "accel_noise_mps2_per_sqrt_hz",
    "accelerometer_random_walk": "accel_bias_rw_mps2_per_sqrt_s",
}


def settings_from_kalibr(imu: Mapping[str, Any], base: EskfSettings = EskfSettings()) -> EskfSettings:
    """``base`` with the noise of a Kalibr IMU description (the dict of an ``imu.yaml``).

    Keys ``gyroscope_noise_density`` (rad/s/sqrt(Hz)), ``gyroscope_random_walk`` (rad/s^2/sqrt(Hz)),
    ``accelerometer_noise_density`` (m/s^2/sqrt(Hz)), ``accelerometer_random_walk``
    (m/s^3/sqrt(Hz)); all four are required.
    """
    missing = [key for key in _KALIBR_KEYS if key not in imu]
    if missing:
        raise SettingsError(f"Kalibr IMU description lacks {missing}; got keys {sorted(imu)}")
    try:
        values = {field: float(imu[key]) for key, field in _KALIBR_KEYS.items()}
    except (TypeError, ValueError) as err:
        raise SettingsError(f"Kalibr IMU noise values must be numbers: {err}") from err
    return replace(
        base,
        gyro_noise_radps_per_sqrt_hz=values["gyro_noise_radps_per_sqrt_hz"],
        gyro_bias_rw_radps_per_sqrt_s=values["gyro_bias_rw_radps_per_sqrt_s"],
        accel_noise_mps2_per_sqrt_hz=values["accel_noise_mps2_per_sqrt_hz"],
        accel_bias_rw_mps2_per_sqrt_s=values["accel_bias_rw_mps2_per_sqrt_s"],
    )


def gravity_of(calib: Calibration, settings: EskfSettings) -> float:
    """The gravity magnitude the filter uses: ``settings.gravity_mps2`` or the calibration's."""
    return calib.gravity_mps2 if settings.gravity_mps2 is None else settings.gravity_mps2


def params_array(settings: EskfSettings, calib: Calibration) -> FloatArray:
    """The settings as the numbers the kernels read (indices ``P_*`` of eskf_kernels), with the
    gravity of :func:`gravity_of` and the static period's |mean f| as the hover reference."""
    p = np.zeros(PARAM_SIZE)
    p[P_COV_PERIOD] = settings.cov_period_s
    p[P_GRAVITY] = gravity_of(calib, settings)
    p[P_HOVER_FORCE] = calib.gravity_mps2
    p[P_HOVER_TAU_S] = settings.hover_tau_s
    p[P_HOVER_TILT_VAR] = settings.hover_tilt_std_rad**2
    p[P_GYRO_PSD] = settings.gyro_noise_radps_per_sqrt_hz**2
    p[P_ACCEL_PSD] = settings.accel_noise_mps2_per_sqrt_hz**2
    p[P_GYRO_RW_PSD] = settings.gyro_bias_rw_radps_per_sqrt_s**2
    p[P_ACCEL_RW_PSD] = settings.accel_bias_rw_mps2_per_sqrt_s**2
    p[P_ZUPT_VAR] = settings.zupt_std_mps**2
    p[P_ZERO_RATE_FLOOR_VAR] = settings.zero_rate_floor_radps**2
    p[P_GRAV_FLOOR_VAR] = settings.gravity_floor_mps2**2
    p[P_GRAV_MOTION_VAR] = settings.gravity_motion_std_mps2**2
    p[P_HOLD_VAR] = settings.position_hold_std_m**2
    p[P_GATE_REST] = float(chi2.ppf(settings.gate_probability, 3))
    p[P_GATE_AUX] = float(chi2.ppf(settings.aux_gate_probability, 3))
    p[P_GATE_MOTION] = float(chi2.ppf(settings.motion_gate_probability, 3))
    p[P_ACCEL_REJECT] = settings.accel_rejection_mps2
    p[P_FORCE_AFTER_S] = settings.rest_force_after_s
    p[P_USE_ZERO_RATE] = float(settings.zero_rate)
    p[P_USE_REST_GRAVITY] = float(settings.rest_gravity)
    p[P_USE_HOLD] = float(settings.position_hold)
    p[P_USE_MOTION_GRAVITY] = float(settings.motion_gravity)
    p[P_USE_STILL_TEST] = float(settings.still_test)
    p[P_STILL_FLOOR_VAR] = settings.still_floor_mps2**2
    p[P_GYRO_SCALE_VAR] = settings.gyro_scale_std**2
    p[P_GATE_DRAG] = float(chi2.ppf(settings.drag_gate_probability, 2))
    p[P_GROUND_SWITCH_S] = settings.ground_switch_s
    p[P_TURN_ARM] = settings.turn_lever_arm_m
    if settings.vertical_prior_mps is not None:
        p[P_VERT_VAR] = settings.vertical_prior_mps**2
    drag = settings.drag
    if drag is not None:
        p[P_USE_DRAG] = 1.0
        p[P_DRAG_MU : P_DRAG_MU + 2] = drag.drag_per_s
        p[P_DRAG_ROT : P_DRAG_ROT + 9] = drag.rotor_axes_b.T.ravel()  # rows of rot_rb
        p[P_DRAG_ARM : P_DRAG_ARM + 3] = drag.lever_arm_b_m
        p[P_DRAG_VAR] = drag.drag_std_mps2**2
    return p
