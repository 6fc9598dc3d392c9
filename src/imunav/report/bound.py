"""The floor under the simulated checks: the end-position error of the best linearised estimate.

For a simulated log the truth is known, so the error-state model of strapdown navigation can be
linearised along the TRUE trajectory (world frame, z up; states: position, velocity, attitude
error, gyro bias, accelerometer bias). A Kalman filter over that linear-Gaussian model is told
what an IMU-only estimator could at best know: the exact times of zero velocity (including a yaw
at hover), the exact times the body is still (there the attitude is held and the gyro reads its
bias), the sensor's white noise and the biases' prior. Its covariance at the last sample (where
the smoother's equals the filter's) is the Cramér-Rao bound of that linearised model: no
estimator of it has a smaller mean squared end error. A real estimator also has to find the rests
and its attitude, and real sensors have more errors (drift, scale, misalignment), so it can only
do worse on average; the median and 90th percentile printed here are those of Gaussian draws
with that covariance, a reference for the checks' statistics, not a bound on each of them.

``python -m imunav.report.bound 20`` prints, for the flight checks of
:mod:`imunav.report.acceptance`, the median and 90th percentile of those draws' end error in % of
the path, pooled over seeds, beside the checks' targets; for the ``roll`` check, the final roll
error in degrees (the attitude block of the same covariance, about the body's x axis).

Error model (rad, m, s): ``dp' = dv``, ``dv' = [f_w x] phi + R_wb (b_a + diag(f_b) k_a + n_a)``,
``phi' = -R_wb (b_g + diag(w_b) k_g + n_g)`` in motion and ``phi' = 0`` while still, biases and
scale-factor errors ``k`` constant; per sample of step dt the velocity gets ``(sigma_a dt)^2`` and,
in motion, the attitude ``(sigma_g dt)^2`` of noise (``sigma`` per sample and axis). The
scale-factor errors (prior 0 unless given: ``--scale``) are what no IMU-only estimator can learn
from a yaw: the heading error they leave (``k_g`` x the angle turned) is unobservable. With
``--misalignment`` the accelerometer's error is a whole matrix ``dM`` (``dv'`` gets ``R_wb dM f_b``):
its diagonal the scale factors, its off-diagonal the axes' non-orthogonality, each with the
simulator's MEMS prior (uniform in +-0.1 deg, std 0.1 deg / sqrt(3)). That is what a tilt from
rest to rest cannot separate from the attitude (``python -m imunav.report.bound 20 --misalignment
--checks roll``).
"""

from __future__ import annotations

import argparse
import functools
from collections.abc import Iterator, Sequence

import numpy as np
from numpy.typing import ArrayLike

from imunav.frames import euler_to_matrix, quat_wxyz_to_euler, skew
from imunav.records import BoolArray, FloatArray, GroundTruth, ImuLog, path_length_m
from imunav.sim import SensorErrors
from imunav.sim.generate import STATIONARY_KEY

__all__ = ["end_state_cov", "pooled_end_error_pct", "pooled_roll_error_deg"]

#: Variance of an exact zero-velocity measurement, (m/s)^2: "known", and still invertible.
_EXACT_VEL_VAR_M2PS2 = 1e-12
#: Prior variance of roll and pitch before the first rest, rad^2 (yaw is 0 by the world frame).
_TILT_PRIOR_VAR_RAD2 = 1e-2
#: Error states: position, velocity, attitude, gyro bias, accel bias, gyro scale, and the
#: accelerometer's error matrix dM (row-major: its diagonal the scale factors).
_STATES = 27


def end_state_cov(
    t_s: FloatArray,
    rot_wb: FloatArray,
    force_b_mps2: FloatArray,
    zero_vel: BoolArray,
    still: BoolArray,
    accel_noise_mps2: ArrayLike,
    gyro_noise_radps: ArrayLike,
    *,
    accel_bias_std_mps2: ArrayLike = 0.0,
    gyro_bias_std_radps: ArrayLike = 0.0,
    rate_b_radps: FloatArray | None = None,
    accel_scale_std: ArrayLike = 0.0,
    gyro_scale_std: ArrayLike = 0.0,
    accel_misalignment_std_rad: float = 0.0,
) -> FloatArray:
    """Covariance of the best estimate of the linearised model's state at the last sample.

    Parameters
    ----------
    t_s : (n,) float
        Sample times, s.
    rot_wb : (n, 3, 3) float
        True attitude (body to world).
    force_b_mps2 : (n, 3) float
        Specific force in the body frame (the true one, or a reading: only its Jacobian is used).
    zero_vel, still : (n,) bool
        True zero velocity at the sample; true rest (zero velocity and zero rate).
    accel_noise_mps2, gyro_noise_radps : float or (3,)
        White-noise std per sample and axis.
    accel_bias_std_mps2, gyro_bias_std_radps : float or (3,)
        Prior std of the constant biases (0: known).
    rate_b_radps : (n, 3) float or None
        Body rate (true, or a reading: its Jacobian only); needed with a gyro scale prior.
    accel_scale_std, gyro_scale_std : float or (3,)
        Prior std of the constant scale-factor errors, a fraction (0: known).
    accel_misalignment_std_rad : float
        Prior std of each off-diagonal element of the accelerometer's error matrix, rad (0: known).

    Returns
    -------
    (27, 27) float
        Covariance at the last sample: position (m), velocity, attitude (rad, world frame), gyro
        and accelerometer biases, gyro scale factors, the accelerometer's error matrix (9,
        row-major: the scale factors at 18, 22, 26).
    """
    var_a, var_g, prior_bg, prior_ba, prior_kg, prior_ka = (
        np.broadcast_to(np.asarray(x, dtype=np.float64) ** 2, (3,))
        for x in (
            accel_noise_mps2,
            gyro_noise_radps,
            gyro_bias_std_radps,
            accel_bias_std_mps2,
            gyro_scale_std,
            accel_scale_std,
        )
    )
    if rate_b_radps is None:
        if np.any(prior_kg > 0.0):
            raise ValueError("a gyro scale prior needs rate_b_radps")
        rate_b_radps = np.zeros_like(force_b_mps2)
    force_skew_w = skew(np.einsum("nij,nj->ni", rot_wb, force_b_mps2))
    # states: dp, dv, phi, b_g, b_a (15), the gyro scale factors k_g (18), the accel matrix dM (27)
    p = np.zeros((_STATES, _STATES))
    p[6:8, 6:8] = np.eye(2) * _TILT_PRIOR_VAR_RAD2
    p[9:12, 9:12] = np.diag(prior_bg)
    p[12:15, 12:15] = np.diag(prior_ba)
    p[15:18, 15:18] = np.diag(prior_kg)
    accel_matrix_var = np.full((3, 3), float(accel_misalignment_std_rad) ** 2)
    accel_matrix_var[np.diag_indices(3)] = prior_ka
    p[18:27, 18:27] = np.diag(accel_matrix_var.ravel())
    # moving at zero velocity: the velocity is known; still: the gyro reads its bias too (a known
    # bias, prior 0, gains nothing from that look: its rows of P stay 0)
    h_still = np.zeros((6, _STATES))
    h_still[0:3, 3:6] = np.eye(3)
    h_still[3:6, 9:12] = np.eye(3)
    r_still = np.diag(
        np.concatenate([np.full(3, _EXACT_VEL_VAR_M2PS2), np.maximum(var_g, _EXACT_VEL_VAR_M2PS2)])
    )
    h_vel, r_vel = h_still[:3], r_still[:3, :3]
    f = np.eye(_STATES)
    for k in range(1, t_s.size):
        dt = float(t_s[k] - t_s[k - 1])
        f[0:3, 3:6] = np.eye(3) * dt
        f[3:6, 6:9] = force_skew_w[k] * dt
        f[3:6, 12:15] = rot_wb[k] * dt
        f[3:6, 18:27] = np.kron(rot_wb[k], force_b_mps2[k][None, :]) * dt  # d(R dM f)/d dM_ij = R[:, i] f_j
        # while still the attitude is held: the gyro's reading (bias + noise) is not integrated
        f[6:9, 9:12] = 0.0 if still[k] else -rot_wb[k] * dt
        f[6:9, 15:18] = 0.0 if still[k] else -rot_wb[k] * rate_b_radps[k] * dt  # R diag(w_b)
        p = f @ p @ f.T
        p[3:6, 3:6] += np.diag(var_a) * dt**2
        if not still[k]:
            p[6:9, 6:9] += np.diag(var_g) * dt**2
        if zero_vel[k]:
            h, r = (h_still, r_still) if still[k] else (h_vel, r_vel)
            gain = np.linalg.solve(h @ p @ h.T + r, h @ p).T
            p = p - gain @ h @ p
            p = 0.5 * (p + p.T)
    return p


def _case_cov(
    log: ImuLog, truth: GroundTruth, errors: SensorErrors, scale: bool = False, misalignment: bool = False
) -> FloatArray:
    """The end-state covariance for one simulated case (truth at the log's samples, noise levels of
    ``errors``; ``scale``: its scale-factor priors too; ``misalignment``: the accelerometer's
    non-orthogonality prior too, uniform in +-``misalignment_max_rad``)."""
    if truth.quat_wxyz is None or truth.vel_w_mps is None or truth.t_s.size != log.t_s.size:
        raise ValueError("the bound needs the simulator's attitude and velocity at every sample")
    rot_wb = euler_to_matrix(quat_wxyz_to_euler(truth.quat_wxyz))
    zero_vel = np.linalg.norm(truth.vel_w_mps, axis=1) == 0.0
    still = np.asarray(truth.meta[STATIONARY_KEY], dtype=bool) & zero_vel
    return end_state_cov(
        truth.t_s,
        rot_wb,
        log.accel_b_mps2,
        zero_vel,
        still,
        errors.accel.noise_std,
        errors.gyro.noise_std,
        accel_bias_std_mps2=errors.accel.bias_sigma,
        gyro_bias_std_radps=errors.gyro.bias_sigma,
        rate_b_radps=log.gyro_b_radps,
        accel_scale_std=errors.accel.scale_sigma if scale else 0.0,
        gyro_scale_std=errors.gyro.scale_sigma if scale else 0.0,
        accel_misalignment_std_rad=errors.accel.misalignment_max_rad / np.sqrt(3.0) if misalignment else 0.0,
    )


def _check_covs(
    name: str, seeds: Sequence[int], scale: bool, misalignment: bool = False
) -> Iterator[tuple[GroundTruth, FloatArray]]:
    """(truth, end-state covariance) per seed of check ``name``: its own logs with white noise only,
    the MEMS bias priors and, with ``scale``, its scale-factor priors (0.2 %); with
    ``misalignment``, the accelerometer's non-orthogonality prior too."""
    from imunav.report.acceptance import get_check, noise_only_errors, simulate_case

    mems = SensorErrors()
    for seed in seeds:
        log, truth = simulate_case(get_check(name), seed, noise_only_errors())
        yield truth, _case_cov(log, truth, mems, scale, misalignment)


def pooled_end_error_pct(
    name: str, seeds: Sequence[int], draws: int = 4000, scale: bool = False, misalignment: bool = False
) -> FloatArray:
    """End errors, % of path, of the bound for check ``name``: ``draws`` Gaussian draws per seed.

    The logs are the checks' own (:func:`imunav.report.acceptance.simulate_case`) with white noise
    only; the bound's filter knows the MEMS bias priors (constant biases, zero in these logs) and,
    with ``scale``, the MEMS scale-factor priors (0.2 %); with ``misalignment``, the
    accelerometer's non-orthogonality prior (0.1 deg) too.
    """
    rng = np.random.default_rng(2026)
    out = []
    for truth, cov in _check_covs(name, seeds, scale, misalignment):
        e = rng.multivariate_normal(np.zeros(3), cov[0:3, 0:3], size=draws)
        out.append(np.linalg.norm(e, axis=1) / path_length_m(truth.pos_w_m) * 100.0)
    return np.concatenate(out)


def pooled_roll_error_deg(
    seeds: Sequence[int], draws: int = 4000, scale: bool = False, misalignment: bool = False
) -> FloatArray:
    """Final roll errors, deg, of the floor on the ``roll`` check: ``draws`` Gaussian draws per seed
    of the attitude error about the body's x axis at the end (the check's roll is about it), logs
    and priors as :func:`pooled_end_error_pct`."""
    rng = np.random.default_rng(2026)
    out = []
    for truth, cov in _check_covs("roll", seeds, scale, misalignment):
        assert truth.quat_wxyz is not None  # _case_cov has checked it
        x_w = euler_to_matrix(quat_wxyz_to_euler(truth.quat_wxyz[-1:]))[0][:, 0]
        std_rad = float(np.sqrt(x_w @ cov[6:9, 6:9] @ x_w))
        out.append(np.degrees(np.abs(rng.normal(0.0, std_rad, draws))))
    return np.concatenate(out)


def main(argv: list[str] | None = None) -> int:
    """``python -m imunav.report.bound [SEEDS] [--checks A,B]``: the table of the module docstring."""
    from imunav.report.acceptance import ROLL_TARGET_DEG, get_check

    parser = argparse.ArgumentParser(prog="python -m imunav.report.bound", description=__doc__.split("\n")[0])
    parser.add_argument("seeds", type=int, nargs="?", default=20)
    parser.add_argument("--checks", default="quad-minjerk,quad-yaw-translate,quad-legs-minjerk,roll")
    parser.add_argument("--scale", action="store_true", help="also the floor with MEMS scale-factor priors")
    parser.add_argument(
        "--misalignment",
        action="store_true",
        help="also the floor with the scale factors and the accelerometer's 0.1 deg non-orthogonality",
    )
    args = parser.parse_args(argv)
    columns = [("floor median (p90)", False, False)]
    if args.scale:
        columns.append(("with 0.2 % scale factors", True, False))
    if args.misalignment:
        columns.append(("and accel non-orthogonality", True, True))
    heads = " | ".join(c[0] for c in columns)
    print(f"| check | target median (p90) | {heads} |\n|---|---|{'---|' * len(columns)}")
    for name in args.checks.split(","):
        pooled = pooled_roll_error_deg if name == "roll" else functools.partial(pooled_end_error_pct, name)
        cols = [pooled(range(args.seeds), scale=sc, misalignment=mis) for _, sc, mis in columns]
        chk = get_check(name)
        text = " | ".join(f"{np.median(e):.3g} ({np.percentile(e, 90):.3g})" for e in cols)
        target = f"{ROLL_TARGET_DEG:g} deg" if name == "roll" else f"{chk.target:g} ({chk.p90_target:g})"
        print(f"| {name} | {target} | {text} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
