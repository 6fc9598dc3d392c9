"""Stage 3 of the evaluation, metrics: :func:`evaluate` and its :class:`EvaluationReport`.

End-point error, the paper's per-axis accuracy, RMSE and ATE, attitude RMSE, error over time,
drift after fixed horizons, gyro-bias error. The attitude error convention is in
:mod:`imunav.evaluate`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from imunav.evaluate.alignment import Alignment, align, yaw_offset
from imunav.evaluate.association import associate, readonly, vec3
from imunav.records import FloatArray, GroundTruth, Trajectory, path_length_m

#: Default horizons of the drift metric, s.
DEFAULT_HORIZONS_S: tuple[float, ...] = (1.0, 5.0, 10.0, 30.0)
#: Per-axis true displacement below which the paper's accuracy % is undefined (None), m.
ACCURACY_MIN_DISPLACEMENT_M = 0.1
#: Truth path length below which the end-point error is not given in % of it, m.
MIN_PATH_LENGTH_M = 1e-3

#: Times after the start at which ``as_dict`` reports the position error (``error_after_m``), s:
#: a flight's error 10 s and 30 s after the first sample common to ours and the truth (issues 9, 10).
ERROR_AFTER_S: tuple[float, ...] = (10.0, 30.0)


def paper_accuracy_pct(
    estimated_m: float, true_m: float, min_true_m: float = ACCURACY_MIN_DISPLACEMENT_M
) -> float | None:
    """The paper's accuracy of a final displacement, ``100 (1 - |est - true| / |true|)``, %.

    paper Table 1: 1.9625 m for 2 m -> 98.12 %; 0.9624 m for 1 m -> 96.24 %. None where
    ``|true| < min_true_m`` (the ratio is undefined or meaningless); may be negative when the
    error exceeds the true displacement (not clipped).
    """
    if abs(true_m) < min_true_m:
        return None
    return 100.0 * (1.0 - abs(estimated_m - true_m) / abs(true_m))


@dataclass(frozen=True)
class DriftStat:
    """Dead-reckoning drift over ``horizon_s`` from windows re-initialised to the truth.

    Attributes
    ----------
    horizon_s : float
    step_s : float
        Spacing of the window starts, s.
    n_windows : int
    median_m, p90_m : float
        Median and 90th percentile of the 3-D drift, m.
    median_horizontal_m, p90_horizontal_m : float
        The same for the horizontal (x, y) drift, m.
    median_vel_reinit_m, p90_vel_reinit_m : float or None
        3-D drift with the velocity error at each window start removed as well (see
        :func:`drift_windows`); None when the trajectory has no velocity to compare.
    """

    horizon_s: float
    step_s: float
    n_windows: int
    median_m: float
    p90_m: float
    median_horizontal_m: float
    p90_horizontal_m: float
    median_vel_reinit_m: float | None = None
    p90_vel_reinit_m: float | None = None


def drift_windows(
    t_s: FloatArray,
    pos_w_m: FloatArray,
    truth_pos_m: FloatArray,
    yaw_err_rad: FloatArray | None,
    *,
    horizon_s: float,
    step_s: float,
    vel_w_mps: FloatArray | None = None,
    truth_vel_mps: FloatArray | None = None,
) -> FloatArray:
    """Drift vectors (k, 3), m, of windows ``[t_i, t_i + horizon_s]`` starting every ``step_s``.

    For each window our position change minus the truth's, after rotating ours by ``-yaw_err``
    at the window start (the heading error accumulated before the window is removed, as if the
    attitude had been re-initialised to the truth there; tilt is not, it is observable):
    ``Rz(-d_i) (p(t_i + h) - p(t_i)) - (p_true(t_i + h) - p_true(t_i))``. The velocity is not
    re-initialised, so a constant velocity error ``v`` gives ``|v| h``. Ends are interpolated
    linearly. Empty (0, 3) when the overlap is shorter than the horizon.

    With ``vel_w_mps`` and ``truth_vel_mps`` (m, 3) given, the velocity error at the window start
    is re-initialised too: ``(Rz(-d_i) v(t_i) - v_true(t_i)) * h`` is subtracted, which leaves
    what the attitude and accelerometer errors do within the window.
    """
    if not horizon_s > 0 or not step_s > 0:
        raise ValueError(f"horizon_s and step_s must be > 0, got {horizon_s}, {step_s}")
    t0, t1 = float(t_s[0]), float(t_s[-1])
    starts_t = np.arange(t0, t1 - horizon_s + 1e-9, step_s)
    if starts_t.size == 0:
        return np.zeros((0, 3))
    i0 = np.minimum(np.searchsorted(t_s, starts_t - 1e-12), t_s.size - 1)
    ts, te = t_s[i0], t_s[i0] + horizon_s
    keep = te <= t1 + 1e-9
    i0, ts, te = i0[keep], ts[keep], np.minimum(te[keep], t1)

    def at(x: FloatArray, tq: FloatArray) -> FloatArray:
        return np.stack([np.interp(tq, t_s, x[:, k]) for k in range(3)], axis=1)

    d_ours = at(pos_w_m, te) - pos_w_m[i0]
    d_true = at(truth_pos_m, te) - truth_pos_m[i0]
    if yaw_err_rad is not None:
        back = Rotation.from_euler("z", -yaw_err_rad[i0][:, None])
        d_ours = np.asarray(back.apply(d_ours), dtype=np.float64)
    else:
        back = Rotation.identity(i0.size)
    drift = d_ours - d_true
    if vel_w_mps is not None and truth_vel_mps is not None:
        v_err = np.asarray(back.apply(vel_w_mps[i0]), dtype=np.float64) - truth_vel_mps[i0]
        drift = drift - v_err * (te - ts)[:, None]
    return np.asarray(drift, dtype=np.float64)


def _rms(x: FloatArray, axis: int | None = 0) -> FloatArray:
    return np.asarray(np.sqrt(np.mean(np.square(x), axis=axis)), dtype=np.float64)


Vec3 = tuple[float, float, float]
OptVec3 = tuple[float | None, float | None, float | None]


@dataclass(frozen=True, eq=False)
class EvaluationReport:
    """Metrics of one trajectory against one ground truth (SI units unless the name says so).

    Attributes
    ----------
    method, alignment, alignment_note : str
        The navigation method, the alignment used and what it did.
    truth_source : str
        ``truth.meta["source"]`` when given.
    t_start_s, t_end_s : float
        The associated time span (log clock), s; ``n_samples`` trajectory samples in it.
    truth_path_length_m : float
        Length of the (interpolated) truth path over the span, m.
    end_point_error_m : float
        |our final position - aligned truth final position|, m.
    end_point_error_pct : float or None
        The same in % of ``truth_path_length_m`` (None for a path shorter than 1 mm).
    final_displacement_m, true_displacement_m : (3,)
        Final minus first position over the span, ours and the aligned truth's, world frame, m.
    accuracy_pct : (3,) of float or None
        paper's accuracy per world axis (:func:`paper_accuracy_pct`), None where the true
        displacement is below ``accuracy_min_m``.
    pos_rmse_m : (3,)
        RMSE of the position error per world axis, m. ``ate_m`` is the RMSE of the 3-D error.
    att_rmse_deg : (3,) or None
        RMSE of the attitude error about world x, y, z ("roll", "pitch", "yaw"), deg.
    vel_h_rmse_mps : float
        RMSE of the horizontal velocity (norm of the x, y error), m/s; the truth's velocity is its
        own or central differences of its positions (:meth:`GroundTruth.velocity_at`).
    tilt_rmse_deg, att_total_rmse_deg : float or None
        RMSE of the tilt error (sqrt(e_x^2 + e_y^2)) and of the whole error angle |e|, deg.
    final_att_err_deg : (3,) or None
        Attitude error at the last sample, deg.
    drift : tuple of DriftStat
        One entry per horizon that fits in the span; ``skipped_horizons_s`` lists the others.
    gyro_bias_rmse_b_radps, gyro_bias_final_err_b_radps : (3,) or None
        Where both sides have gyro biases: RMSE and final value of ours minus true, body frame.
    t_s : (m,)
        Times of the series, s. ``pos_err_w_m`` (m, 3): ours minus aligned truth, m;
        ``att_err_deg`` (m, 3) or None: world-frame rotation-vector error, deg.
    """

    method: str
    alignment: str
    alignment_note: str
    truth_source: str
    t_start_s: float
    t_end_s: float
    n_samples: int
    truth_path_length_m: float
    end_point_error_m: float
    end_point_error_pct: float | None
    final_displacement_m: Vec3
    true_displacement_m: Vec3
    accuracy_pct: OptVec3
    pos_rmse_m: Vec3
    ate_m: float
    vel_h_rmse_mps: float
    att_rmse_deg: Vec3 | None
    tilt_rmse_deg: float | None
    att_total_rmse_deg: float | None
    final_att_err_deg: Vec3 | None
    drift: tuple[DriftStat, ...]
    skipped_horizons_s: tuple[float, ...]
    gyro_bias_rmse_b_radps: Vec3 | None
    gyro_bias_final_err_b_radps: Vec3 | None
    alignment_rot: FloatArray = field(repr=False)
    alignment_trans_m: FloatArray = field(repr=False)
    t_s: FloatArray = field(repr=False)
    pos_err_w_m: FloatArray = field(repr=False)
    att_err_deg: FloatArray | None = field(repr=False)

    @property
    def duration_s(self) -> float:
        """Length of the associated span, s."""
        return self.t_end_s - self.t_start_s

    def error_after(self, after_s: float) -> float | None:
        """3-D position error ``after_s`` after the first common sample (where the alignment put
        truth on ours), m, interpolated; None beyond the span."""
        tq = self.t_start_s + after_s
        if not after_s >= 0.0 or tq > self.t_end_s + 1e-9:
            return None
        return float(np.linalg.norm([np.interp(tq, self.t_s, self.pos_err_w_m[:, k]) for k in range(3)]))

    def drift_at(self, horizon_s: float) -> DriftStat | None:
        """The drift entry of ``horizon_s``, or None when it was skipped."""
        for d in self.drift:
            if abs(d.horizon_s - horizon_s) < 1e-9:
                return d
        return None

    def as_dict(self, *, series: bool = False) -> dict[str, Any]:
        """Plain-Python view (floats, lists, None) for JSON; the time series only when ``series``."""
        out: dict[str, Any] = {
            "method": self.method,
            "alignment": self.alignment,
            "alignment_note": self.alignment_note,
            "truth_source": self.truth_source,
            "t_start_s": self.t_start_s,
            "t_end_s": self.t_end_s,
            "duration_s": self.duration_s,
            "n_samples": self.n_samples,
            "truth_path_length_m": self.truth_path_length_m,
            "end_point_error_m": self.end_point_error_m,
            "end_point_error_pct": self.end_point_error_pct,
            "final_displacement_m": list(self.final_displacement_m),
            "true_displacement_m": list(self.true_displacement_m),
            "accuracy_pct": list(self.accuracy_pct),
            "pos_rmse_m": list(self.pos_rmse_m),
            "ate_m": self.ate_m,
            "vel_h_rmse_mps": self.vel_h_rmse_mps,
            "att_rmse_deg": None if self.att_rmse_deg is None else list(self.att_rmse_deg),
            "tilt_rmse_deg": self.tilt_rmse_deg,
            "att_total_rmse_deg": self.att_total_rmse_deg,
            "final_att_err_deg": None if self.final_att_err_deg is None else list(self.final_att_err_deg),
            "drift": [vars(d).copy() for d in self.drift],
            "skipped_horizons_s": list(self.skipped_horizons_s),
            "error_after_m": {f"{h:g}": self.error_after(h) for h in ERROR_AFTER_S},
            "gyro_bias_rmse_b_radps": (
                None if self.gyro_bias_rmse_b_radps is None else list(self.gyro_bias_rmse_b_radps)
            ),
            "gyro_bias_final_err_b_radps": (
                None if self.gyro_bias_final_err_b_radps is None else list(self.gyro_bias_final_err_b_radps)
            ),
            "alignment_rot": self.alignment_rot.tolist(),
            "alignment_trans_m": self.alignment_trans_m.tolist(),
        }
        if series:
            out["t_s"] = self.t_s.tolist()
            out["pos_err_w_m"] = self.pos_err_w_m.tolist()
            out["att_err_deg"] = None if self.att_err_deg is None else self.att_err_deg.tolist()
        return out


def evaluate(
    traj: Trajectory,
    truth: GroundTruth,
    *,
    alignment: Alignment = "origin-yaw",
    horizons_s: tuple[float, ...] = DEFAULT_HORIZONS_S,
    drift_step_s: float | None = None,
    accuracy_min_m: float = ACCURACY_MIN_DISPLACEMENT_M,
) -> EvaluationReport:
    """Compare a trajectory with ground truth.

    Parameters
    ----------
    traj : Trajectory
        Our result, world frame of the package conventions.
    truth : GroundTruth
        Reference in its own world frame (z up), same clock as ``traj.t_s``.
    alignment : {"origin-yaw", "se3", "none"}
        How the truth is moved into our frame (see :func:`align`).
    horizons_s : tuple of float
        Drift horizons, s; those longer than the overlap are skipped (listed in the report).
    drift_step_s : float, optional
        Spacing of the drift windows' starts, s; default ``min(h / 2, 1 s)`` per horizon ``h``.
    accuracy_min_m : float
        Per-axis true displacement below which the paper's accuracy is None, m.

    Raises
    ------
    EvaluationError
        No time overlap, or an undetermined se3 alignment.
    """
    assoc = associate(traj, truth)
    al = align(assoc, alignment)
    pos, tpos, t = assoc.pos_w_m, al.truth_pos_m, assoc.t_s
    err = pos - tpos

    d_ours = pos[-1] - pos[0]
    d_true = tpos[-1] - tpos[0]
    path = path_length_m(tpos)
    epe = float(np.linalg.norm(err[-1]))

    att_err = att_rmse = final_att = None
    tilt_rmse = total_rmse = None
    yaw_err: FloatArray | None = None
    if al.truth_rot is not None:
        e = np.asarray((assoc.rot_wb * al.truth_rot.inv()).as_rotvec(), dtype=np.float64)
        att_err = np.degrees(e)
        att_rmse = vec3(_rms(att_err))
        final_att = vec3(att_err[-1])
        tilt_rmse = float(_rms(np.hypot(att_err[:, 0], att_err[:, 1]), axis=None))
        total_rmse = float(_rms(np.linalg.norm(att_err, axis=1), axis=None))
        yaw_err = yaw_offset(assoc.rot_wb, al.truth_rot)

    drift: list[DriftStat] = []
    skipped: list[float] = []
    span = float(t[-1] - t[0])
    vel, tvel = traj.vel_w_mps[assoc.index], truth.velocity_at(t) @ al.rot.T
    for h in horizons_s:
        step = drift_step_s if drift_step_s is not None else min(0.5 * h, 1.0)
        if h > span + 1e-9:
            skipped.append(float(h))
            continue
        dv = drift_windows(t, pos, tpos, yaw_err, horizon_s=float(h), step_s=step)
        if dv.shape[0] == 0:
            skipped.append(float(h))
            continue
        n3, n2 = np.linalg.norm(dv, axis=1), np.hypot(dv[:, 0], dv[:, 1])
        nv = np.linalg.norm(
            drift_windows(
                t, pos, tpos, yaw_err, horizon_s=float(h), step_s=step, vel_w_mps=vel, truth_vel_mps=tvel
            ),
            axis=1,
        )
        drift.append(
            DriftStat(
                horizon_s=float(h),
                step_s=float(step),
                n_windows=int(dv.shape[0]),
                median_m=float(np.median(n3)),
                p90_m=float(np.percentile(n3, 90)),
                median_horizontal_m=float(np.median(n2)),
                p90_horizontal_m=float(np.percentile(n2, 90)),
                median_vel_reinit_m=float(np.median(nv)),
                p90_vel_reinit_m=float(np.percentile(nv, 90)),
            )
        )

    bias_rmse = bias_final = None
    if traj.gyro_bias_b_radps is not None and truth.gyro_bias_b_radps is not None:
        tb = np.stack([np.interp(t, truth.t_s, truth.gyro_bias_b_radps[:, k]) for k in range(3)], axis=1)
        berr = traj.gyro_bias_b_radps[assoc.index] - tb
        bias_rmse, bias_final = vec3(_rms(berr)), vec3(berr[-1])

    return EvaluationReport(
        method=traj.method,
        alignment=al.alignment,
        alignment_note=al.note,
        truth_source=str(truth.meta.get("source", "")),
        t_start_s=float(t[0]),
        t_end_s=float(t[-1]),
        n_samples=int(t.size),
        truth_path_length_m=path,
        end_point_error_m=epe,
        end_point_error_pct=100.0 * epe / path if path >= MIN_PATH_LENGTH_M else None,
        final_displacement_m=vec3(d_ours),
        true_displacement_m=vec3(d_true),
        accuracy_pct=(
            paper_accuracy_pct(float(d_ours[0]), float(d_true[0]), accuracy_min_m),
            paper_accuracy_pct(float(d_ours[1]), float(d_true[1]), accuracy_min_m),
            paper_accuracy_pct(float(d_ours[2]), float(d_true[2]), accuracy_min_m),
        ),
        pos_rmse_m=vec3(_rms(err)),
        ate_m=float(_rms(np.linalg.norm(err, axis=1), axis=None)),
        vel_h_rmse_mps=float(_rms(np.hypot(vel[:, 0] - tvel[:, 0], vel[:, 1] - tvel[:, 1]), axis=None)),
        att_rmse_deg=att_rmse,
        tilt_rmse_deg=tilt_rmse,
        att_total_rmse_deg=total_rmse,
        final_att_err_deg=final_att,
        drift=tuple(drift),
        skipped_horizons_s=tuple(skipped),
        gyro_bias_rmse_b_radps=bias_rmse,
        gyro_bias_final_err_b_radps=bias_final,
        alignment_rot=al.rot,
        alignment_trans_m=al.trans_m,
        t_s=readonly(t),
        pos_err_w_m=readonly(err),
        att_err_deg=None if att_err is None else readonly(att_err),
    )


__all__ = [
    "ACCURACY_MIN_DISPLACEMENT_M",
    "DEFAULT_HORIZONS_S",
    "ERROR_AFTER_S",
    "MIN_PATH_LENGTH_M",
    "DriftStat",
    "EvaluationReport",
    "drift_windows",
    "evaluate",
    "paper_accuracy_pct",
]
