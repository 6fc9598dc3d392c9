"""imunav: inertial navigation from IMU data alone (Lasmadi et al. 2017, with drift compensation).

Conventions (true everywhere in the package)
--------------------------------------------
Frames
    ``b``  body / sensor frame: x forward, y left, z up.
    ``w``  world / navigation frame: origin at the first navigated sample, z up (gravity-aligned),
           x = horizontal projection of the sensor's initial x axis (initial yaw = 0).
Names
    A vector in frame a is ``name_a`` (``accel_b``, ``vel_w``). A rotation mapping b to w is
    ``rot_wb``: ``vel_w = rot_wb @ vel_b``.
Units
    SI everywhere (s, m, m/s, m/s^2, rad, rad/s). The unit is in the name where it is not SI or
    where a field is public: ``t_s``, ``gyro_b_radps``, ``accel_b_mps2``, ``threshold_dps``.
Accelerometer
    Reads specific force: +9.81 m/s^2 on z at rest, level (paper eq. 1 with the sign made explicit).
Attitude
    Euler angles are (roll, pitch, yaw) in rad with ``rot_wb = Rz(yaw) @ Ry(pitch) @ Rx(roll)``
    (paper eq. 3, with its typo in element (1,2) corrected). Quaternions are (w, x, y, z).
Time
    ``t_s`` is seconds in the log's own clock; each sample uses its own step ``dt``.

Public API
----------
``read(path)`` -> :class:`ImuLog`; ``calibrate(log)`` -> :class:`Calibration`;
``navigate(log, method="auto", settings=NavSettings(...))`` -> :class:`Trajectory` (``"auto"`` runs
``NavSettings.default_method``, the error-state filter ``eskf``; ``"kf-zvc"`` is the paper's method);
``write(traj, path)``; ``simulate(...)``; ``evaluate(traj, truth)``; ``Navigator`` (streaming).
The settings of every stage (``StaticSettings``, ``StationarySettings``, ``GyroKfSettings``,
``AccelKfSettings``, ``ZvcSettings``, ``LpfSettings``, ``EskfSettings``, ``ValiditySettings``,
``PlausibilitySettings``) and the named ``PRESETS`` build a :class:`NavSettings`. The package
layout is in ``docs/architecture.md``.
"""

from __future__ import annotations

from imunav.calibrate import calibrate
from imunav.errors import (
    CalibrationError,
    EvaluationError,
    ImuNavError,
    ImuNavWarning,
    ReaderError,
    RecordError,
    SettingsError,
    UnitsError,
)
from imunav.evaluate import EvaluationReport, evaluate
from imunav.pipeline import navigate
from imunav.presets import PRESETS, get_preset
from imunav.readers import read, read_truth
from imunav.records import Calibration, GroundTruth, ImuLog, Trajectory
from imunav.settings import (
    AccelKfSettings,
    EskfSettings,
    GyroKfSettings,
    LpfSettings,
    NavSettings,
    PlausibilitySettings,
    StaticSettings,
    StationarySettings,
    ValiditySettings,
    ZvcSettings,
)
from imunav.sim import SensorErrors, simulate
from imunav.streaming import Navigator
from imunav.writers import write, write_summary

__version__ = "0.1.0"

__all__ = [
    "PRESETS",
    "AccelKfSettings",
    "Calibration",
    "CalibrationError",
    "EskfSettings",
    "EvaluationError",
    "EvaluationReport",
    "GroundTruth",
    "GyroKfSettings",
    "ImuLog",
    "ImuNavError",
    "ImuNavWarning",
    "LpfSettings",
    "NavSettings",
    "Navigator",
    "PlausibilitySettings",
    "ReaderError",
    "RecordError",
    "SensorErrors",
    "SettingsError",
    "StaticSettings",
    "StationarySettings",
    "Trajectory",
    "UnitsError",
    "ValiditySettings",
    "ZvcSettings",
    "__version__",
    "calibrate",
    "evaluate",
    "get_preset",
    "navigate",
    "read",
    "read_truth",
    "simulate",
    "write",
    "write_summary",
]
