"""The floor under the simulated checks: the end-position error no IMU-only estimator can beat.

For a simulated log the truth is known, so the error-state model of strapdown navigation can be
linearised along the TRUE trajectory (world frame, z up; states: position, velocity, attitude
error, gyro bias, accelerometer bias). A Kalman filter over that linear-Gaussian model, told the
exact rest times (zero velocity, and zero rate so the gyro reads its bias, at every rest sample),
with the sensor's white noise and the biases' prior, gives at the last sample the covariance of
the best end-position estimate: the Cramér-Rao bound of this information (for a linear-Gaussian
model the filter covariance is the bound, and at the last sample the smoother's equals the
filter's). A real estimator also has to find the rests and its attitude, so it can only do
worse; sensor errors beyond white noise and constant biases (drift, scale, misalignment) raise
the bound, so the white-noise bound is a lower bound for the MEMS checks too.

``python -m imunav.report.bound 20`` prints, for the flight checks of
:mod:`imunav.report.acceptance`, the median and 90th percentile of the bound's end error in % of
the path, pooled over seeds and draws of that Gaussian, beside the checks' targets.

Error model (rad, m, s): ``dp' = dv``, ``dv' = [f_w x] phi + R_wb (b_a + n_a)``,
``phi' = -R_wb (b_g + n_g)``, biases constant; per sample of step dt the velocity gets
``(sigma_a dt)^2`` and the attitude ``(sigma_g dt)^2`` of noise (``sigma`` per sample).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from imunav.frames import euler_to_matrix, quat_wxyz_to_euler
from imunav.records import FloatArray, GroundTruth, ImuLog
from imunav.sim import SensorErrors

__all__ = ["end_position_cov", "pooled_end_error_pct"]

#: Variance of the exact-rest zero-velocity measurement, (m/s)^2: "known", numerically safe.
_EXACT_VAR = 1e-8
#: Prior variance of roll and pitch before the first rest, rad^2 (yaw is 0 by the world frame).
_TILT_PRIOR_VAR = 1e-2


def _skew(v: FloatArray) -> FloatArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def end_position_cov(
    t_s: FloatArray,
    rot_wb: FloatArray,
    accel_b_mps2: FloatArray,
    at_rest: np.ndarray,
    accel_noise_std: float,
    gyro_noise_std: float,
    *,
    accel_bias_std: float = 0.0,
    gyro_bias_std: float = 0.0,
) -> FloatArray:
    """Covariance (3, 3), m^2, of the best end-position estimate (see the module docstring).

    Parameters
    ----------
    t_s : (n,) sample times; rot_wb : (n, 3, 3) true attitude; accel_b_mps2 : (n, 3) true specific
        force; at_rest : (n,) bool, true zero velocity (and rate) at the sample.
    accel_noise_std, gyro_noise_std : per-sample white-noise std, m/s^2 and rad/s.
    accel_bias_std, gyro_bias_std : prior std of the constant biases (0: known).
    """
    f_w = np.einsum("nij,nj->ni", rot_wb, accel_b_mps2)
    p = np.zeros((15, 15))
    p[6:8, 6:8] = np.eye(2) * _TILT_PRIOR_VAR
    p[9:12, 9:12] = np.eye(3) * gyro_bias_std**2
    p[12:15, 12:15] = np.eye(3) * accel_bias_std**2
    # zero velocity; and zero rate (the gyro reads its bias) when the bias is unknown
    m = 6 if gyro_bias_std > 0.0 else 3
    h = np.zeros((m, 15))
    h[0:3, 3:6] = np.eye(3)
    if m == 6:
        h[3:6, 9:12] = np.eye(3)
    r = np.diag([_EXACT_VAR] * 3 + [max(gyro_noise_std**2, _EXACT_VAR)] * (m - 3))
    f = np.eye(15)
    for k in range(1, t_s.size):
        dt = float(t_s[k] - t_s[k - 1])
        f[0:3, 3:6] = np.eye(3) * dt
        f[3:6, 6:9] = _skew(f_w[k]) * dt
        f[3:6, 12:15] = rot_wb[k] * dt
        f[6:9, 9:12] = -rot_wb[k] * dt
        p = f @ p @ f.T
        p[3:6, 3:6] += np.eye(3) * (accel_noise_std * dt) ** 2
        p[6:9, 6:9] += np.eye(3) * (gyro_noise_std * dt) ** 2
        if at_rest[k]:
            s = h @ p @ h.T + r
            gain = np.linalg.solve(s, h @ p).T
            p = p - gain @ h @ p
            p = 0.5 * (p + p.T)
    return np.asarray(p[0:3, 0:3])


def _case_cov(log: ImuLog, truth: GroundTruth, errors: SensorErrors) -> FloatArray:
    """The bound for one simulated case (truth at the log's samples, noise levels of ``errors``)."""
    if truth.quat_wxyz is None or truth.vel_w_mps is None or truth.t_s.size != log.t_s.size:
        raise ValueError("the bound needs the simulator's attitude and velocity at every sample")
    rot_wb = euler_to_matrix(quat_wxyz_to_euler(truth.quat_wxyz))
    at_rest = np.linalg.norm(truth.vel_w_mps, axis=1) == 0.0
    gyro, accel = errors.gyro, errors.accel
    return end_position_cov(
        truth.t_s,
        rot_wb,
        log.accel_b_mps2,
        at_rest,
        float(np.mean(accel.noise_std)),
        float(np.mean(gyro.noise_std)),
        accel_bias_std=float(np.mean(accel.bias_sigma)),
        gyro_bias_std=float(np.mean(gyro.bias_sigma)),
    )


def pooled_end_error_pct(name: str, seeds: Sequence[int], draws: int = 4000) -> FloatArray:
    """End errors, % of path, of the bound for check ``name``: ``draws`` Gaussian draws per seed.

    The logs are the checks' own (:func:`imunav.report.acceptance.simulate_case`) with white noise
    only; the bound's filter knows the MEMS bias priors (constant biases, zero in these logs).
    """
    from imunav.report.acceptance import get_check, noise_only_errors, path_length, simulate_case

    rng = np.random.default_rng(2026)
    mems = SensorErrors()
    out = []
    for seed in seeds:
        log, truth = simulate_case(get_check(name), seed, noise_only_errors())
        cov = _case_cov(log, truth, mems)
        e = rng.multivariate_normal(np.zeros(3), cov, size=draws)
        out.append(np.linalg.norm(e, axis=1) / path_length(truth.pos_w_m) * 100.0)
    return np.concatenate(out)


def main(argv: list[str] | None = None) -> int:
    from imunav.report.acceptance import get_check

    parser = argparse.ArgumentParser(prog="python -m imunav.report.bound", description=__doc__.split("\n")[0])
    parser.add_argument("seeds", type=int, nargs="?", default=20)
    parser.add_argument("--checks", default="quad-minjerk,quad-yaw-translate,quad-legs-minjerk")
    args = parser.parse_args(argv)
    print("| check | target median (p90) | bound median (p90) |\n|---|---|---|")
    for name in args.checks.split(","):
        e = pooled_end_error_pct(name, range(args.seeds))
        chk = get_check(name)
        print(
            f"| {name} | {chk.target:g} ({chk.p90_target:g}) | "
            f"{np.median(e):.3g} ({np.percentile(e, 90):.3g}) |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
