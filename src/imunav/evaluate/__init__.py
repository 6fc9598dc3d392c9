"""Evaluation of a trajectory against ground truth: association, alignment, metrics.

Stages, in order (one function each)
    1. time association  :func:`associate` - truth interpolated onto the trajectory's times over the
       time overlap only (positions linearly, attitude by scipy ``Slerp``);
    2. frame alignment   :func:`align` - ``"origin-yaw"`` (default), ``"se3"`` (Umeyama, no scale)
       or ``"none"``; the truth is moved into *our* world frame, never the other way round;
    3. metrics           :func:`evaluate` - end-point error, the paper's per-axis accuracy, RMSE and
       ATE, attitude RMSE, error over time, drift after fixed horizons, gyro-bias error.

Why "origin-yaw" is the default: an IMU-only navigator defines its own world frame (origin at the
first sample, z up from gravity, yaw 0 along the sensor's initial heading). Roll and pitch are
observable from gravity, so a tilt error is a real error and must not be aligned away; position
origin and yaw are conventions, so they are aligned, once, at the first associated sample.
``"se3"`` (a least-squares rotation + translation over the whole run) also hides tilt and heading
drift and is reported for comparison with visual-inertial benchmarks only.

Attitude error convention: ``rot_err = rot_wb_ours @ rot_wb_truth.T`` as a rotation vector in the
world frame, ``e = (e_x, e_y, e_z)``. ``e_x, e_y`` (about world x, y) are the tilt errors ("roll /
pitch" in the table; equal to the roll and pitch differences when level at yaw 0), ``e_z`` is the
heading error ("yaw"). This is wrapped by construction (|e| <= 180 deg) and does not blow up near
pitch +-90 deg as Euler-angle differences do (EuRoC's IMU is mounted with x up, pitch ~ -70 deg).

Modules: :mod:`~imunav.evaluate.association`, :mod:`~imunav.evaluate.alignment`,
:mod:`~imunav.evaluate.metrics` (maths only); the markdown summary and the error plot are
presentation, in :mod:`imunav.report.evaluation`.
"""

from __future__ import annotations

from imunav.evaluate.alignment import ALIGNMENTS, Aligned, Alignment, align, umeyama, yaw_offset
from imunav.evaluate.association import Association, associate
from imunav.evaluate.metrics import (
    ACCURACY_MIN_DISPLACEMENT_M,
    DEFAULT_HORIZONS_S,
    MIN_PATH_LENGTH_M,
    DriftStat,
    EvaluationReport,
    drift_windows,
    evaluate,
    paper_accuracy_pct,
)

__all__ = [
    "ACCURACY_MIN_DISPLACEMENT_M",
    "ALIGNMENTS",
    "DEFAULT_HORIZONS_S",
    "MIN_PATH_LENGTH_M",
    "Aligned",
    "Alignment",
    "Association",
    "DriftStat",
    "EvaluationReport",
    "align",
    "associate",
    "drift_windows",
    "evaluate",
    "paper_accuracy_pct",
    "umeyama",
    "yaw_offset",
]
