"""15-state error-state Kalman filter (ESKF) with gated rest updates and an RTS smoother.

Nominal state: pos_w, vel_w, quat_wb (w, x, y, z), gyro_bias_b, accel_bias_b; world z up.
Error state (15): dp_w, dv_w, dtheta_w (a small rotation in the WORLD frame:
``rot_wb_true = Exp(dtheta_w) rot_wb``), dbg_b, dba_b. The maths is in
:mod:`imunav.kalman.eskf_kernels` (scalar numba steps that a fused pipeline loop can inline) and
:mod:`imunav.kalman.eskf_batch` (epoch logic, batch loop, smoother backward pass), the settings
in :mod:`imunav.kalman.eskf_settings`; this module holds the initial state and the array-level
wrappers.

Updates (all 3-D, chi-square gated on the normalised innovation squared NIS = y^T S^-1 y against
the quantile of chi2 with 3 degrees of freedom at the given probability; 0.999 -> 16.27):

* at a rest candidate (every sample of a covariance block flagged by the caller's detector):
  first the stillness test (zero-rate and gravity NIS, not applied, within the rest gate: a
  steady tilted acceleration fools Alg. 1, not this); then zero velocity (gated); then zero
  angular rate (block-mean gyro
  = bias), gravity direction (block-mean specific force = rot_wb^T g + ba: roll, pitch and,
  once the body has yawed or tilted, the horizontal accelerometer bias) and optional position
  hold. The rest updates use block means over the covariance period.
* at a turn in place (a block with a CAND_TURN sample, :mod:`imunav.candidates`: the body yaws
  at zero velocity, as at a yaw at hover): the same without the zero-rate look (the rate is the
  yaw, not the bias) and never forced. The zero velocity while the body turns is what makes the
  horizontal accelerometer bias observable before the next rest.
* in motion (optional): gravity direction with acceleration rejection: only when
  | |f| - reference | <= ``accel_rejection_mps2`` and the innovation passes its own gate; the
  reference starts at |f_static| and follows the vertical accelerometer bias (``hover_tau_s``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from imunav.frames import euler_to_quat_wxyz
from imunav.kalman.eskf_batch import eskf_kernel, eskf_rts_apply, eskf_rts_backward
from imunav.kalman.eskf_kernels import (
    C_P,
    C_PHI,
    CAND_NONE,
    CAND_TURN,
    COV_LAYERS,
    ERR_SIZE,
    FLIGHT_DRAG,
    N_AUX_REJECTED,
    N_BA,
    N_BG,
    N_DRAG_ACCEPTED,
    N_DRAG_REJECTED,
    N_EPOCHS,
    N_GRAV_ACCEPTED,
    N_GRAV_REJECTED,
    N_LANDINGS,
    N_QUAT,
    N_REST_ACCEPTED,
    N_REST_FORCED,
    N_REST_REJECTED,
    N_STILL_REJECTED,
    N_TAKEOFFS,
    N_TURN_ACCEPTED,
    N_VERT_UPDATES,
    NOM_SIZE,
    REST_ACCEPTED,
    REST_FORCED,
    REST_TURN,
    X_ATT,
    X_BA,
    X_BG,
    X_POS,
)
from imunav.kalman.eskf_settings import (
    EskfSettings,
    gravity_of,
    params_array,
    settings_from_calibration,
    settings_from_kalibr,
)
from imunav.records import ASSUMED_CALIBRATION_SAMPLES, BoolArray, Calibration, FloatArray

#: Rest candidates per sample: a bool mask (True: CAND_STILL) or CAND_* codes (int8).
RestCodes = BoolArray | NDArray[np.int8]

__all__ = [
    "EskfOutput",
    "EskfSettings",
    "EskfSmoothed",
    "EskfState",
    "eskf_filter",
    "eskf_smooth",
    "gravity_of",
    "initial_state",
    "params_array",
    "rest_and_aided",
    "settings_from_calibration",
    "settings_from_kalibr",
]


#: The default settings (frozen: safe as a default argument).
DEFAULT_SETTINGS = EskfSettings()


class EskfState(NamedTuple):
    """The filter state the kernels update in place: ``nom`` (NOM_SIZE,), ``cov`` (5, 15, 15)."""

    nom: FloatArray
    cov: FloatArray

    def copy(self) -> EskfState:
        """An independent copy."""
        return EskfState(self.nom.copy(), self.cov.copy())

    def counters(self) -> dict[str, int]:
        """Covariance epochs and accepted / rejected / forced update counts."""
        names = {
            "epochs": N_EPOCHS,
            "rest_accepted": N_REST_ACCEPTED,
            "rest_rejected": N_REST_REJECTED,
            "rest_forced": N_REST_FORCED,
            "still_rejected": N_STILL_REJECTED,
            "turn_accepted": N_TURN_ACCEPTED,
            "aux_rejected": N_AUX_REJECTED,
            "motion_gravity_accepted": N_GRAV_ACCEPTED,
            "motion_gravity_rejected": N_GRAV_REJECTED,
            "takeoffs": N_TAKEOFFS,
            "landings": N_LANDINGS,
            "drag_accepted": N_DRAG_ACCEPTED,
            "drag_rejected": N_DRAG_REJECTED,
            "vertical_prior_updates": N_VERT_UPDATES,
        }
        return {key: int(self.nom[i]) for key, i in names.items()}


#: Prior std of what is fixed by convention at the start (position, velocity, yaw): not 0, so
#: the smoother's predicted covariances stay invertible.
_TINY_STD = 1e-6


def initial_state(calib: Calibration, settings: EskfSettings) -> EskfState:
    """State before the first sample: at the origin, at rest, levelled attitude, gyro bias mu_0.

    P0: position, velocity and yaw tiny; roll/pitch (ba_std^2 + mean(accel_var)/n) / g^2; gyro
    bias var/n per axis (or ``gyro_bias_std_radps``^2); accelerometer bias ba_std^2 across the
    static vertical u. Along u the static period read |mean f| = g_true + b_u + noise: with the
    filter's g known to ``gravity_std_mps2`` (not None), that residual r = |mean f| - g is a
    look at b_u, so b_u starts at k r with variance (1 - k) ba_std^2, k = ba_std^2 / (ba_std^2 +
    gravity_std^2 + mean(accel_var)/n) (one scalar Kalman update; r = 0 when g is the static
    period's; no look for an assumed calibration, ``--no-static``). The rest updates on the
    static segment then correlate tilt and accelerometer bias; their gravity look takes g as
    exact, so they tighten b_u well below ``gravity_std_mps2`` and a local-gravity error stays in
    b_u (give ``gravity_mps2`` where it is known: 9.78 m/s^2 taken as 9.80665 is ~0.1 deg of tilt
    after a 45 deg roll). A gravity-magnitude error state would carry it honestly.
    """
    nom = np.zeros(NOM_SIZE)
    nom[N_QUAT : N_QUAT + 4] = euler_to_quat_wxyz(calib.euler0_rad)
    nom[N_BG : N_BG + 3] = calib.gyro_bias_b_radps
    cov = np.zeros((COV_LAYERS, ERR_SIZE, ERR_SIZE))
    cov[C_PHI] = np.eye(ERR_SIZE)
    g = gravity_of(calib, settings)
    mean_var = float(np.mean(calib.accel_var_b)) / calib.n_samples
    tilt_var = (settings.accel_bias_std_mps2**2 + mean_var) / g**2
    diag = np.empty(ERR_SIZE)
    diag[X_POS : X_ATT + 3] = _TINY_STD**2  # position, velocity, yaw
    diag[X_ATT : X_ATT + 2] = tilt_var
    if settings.gyro_bias_std_radps is None:
        diag[X_BG : X_BG + 3] = np.maximum(calib.gyro_var_b / calib.n_samples, _TINY_STD**2)
    else:
        diag[X_BG : X_BG + 3] = settings.gyro_bias_std_radps**2
    bias_var = max(settings.accel_bias_std_mps2**2, _TINY_STD**2)
    diag[X_BA : X_BA + 3] = bias_var
    cov[C_P] = np.diag(diag)
    norm_mps2 = float(np.linalg.norm(calib.accel_mean_b_mps2))
    measured = calib.n_samples > ASSUMED_CALIBRATION_SAMPLES  # an assumed one (--no-static) read nothing
    if settings.gravity_mps2 is not None and norm_mps2 > 0.0 and measured:
        up_b = calib.accel_mean_b_mps2 / norm_mps2
        gain = bias_var / (bias_var + settings.gravity_std_mps2**2 + mean_var)
        nom[N_BA : N_BA + 3] = gain * (calib.gravity_mps2 - g) * up_b
        along = np.outer(up_b, up_b)
        cov[C_P, X_BA : X_BA + 3, X_BA : X_BA + 3] = (
            bias_var * (np.eye(3) - along) + (1.0 - gain) * bias_var * along
        )
    return EskfState(nom, cov)


class EskfOutput(NamedTuple):
    """Per-sample filter output, each (n, 3) unless said: world frame, SI.

    ``euler_rad`` (roll, pitch, yaw) of rot_wb = Rz Ry Rx; ``pos_std_m`` / ``vel_std_mps`` per axis
    from the last epoch's covariance; ``rest_flag`` (n,) int8: 0 not a candidate, 1 accepted, 2
    rejected, 3 forced, 4 not yet decided, 5 in the air with its last drag update accepted
    (not a candidate);
    ``state`` the final state.
    """

    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    euler_rad: FloatArray
    gyro_bias_b_radps: FloatArray
    accel_bias_b_mps2: FloatArray
    pos_std_m: FloatArray
    vel_std_mps: FloatArray
    rest_flag: np.ndarray[Any, np.dtype[np.int8]]
    state: EskfState


def rest_and_aided(rest_flag: np.ndarray[Any, np.dtype[np.int8]]) -> tuple[BoolArray, BoolArray]:
    """From ``rest_flag``: (rest updates applied: accepted or forced; aided: those, the accepted
    turns in place and the samples in the air with drag aiding), the stationary flag and the
    validity clock's resets."""
    rest = (rest_flag == REST_ACCEPTED) | (rest_flag == REST_FORCED)
    return rest, rest | (rest_flag == REST_TURN) | (rest_flag == FLIGHT_DRAG)


def _store_capacity(t_s: FloatArray, period_s: float) -> int:
    n = t_s.size
    if n < 2:
        return n + 1
    max_dt = float(np.max(np.diff(t_s)))
    step = period_s - 0.5 * max_dt
    if step <= 0.0:
        return n + 1
    return min(n + 1, int((t_s[-1] - t_s[0]) / step) + 3)


def _run(
    t_s: FloatArray,
    gyro_b: FloatArray,
    accel_b: FloatArray,
    rest_candidate: RestCodes,
    params: FloatArray,
    state: EskfState,
    capacity: int,
) -> tuple[EskfOutput, tuple[NDArray[np.int64], FloatArray, FloatArray, FloatArray, FloatArray]]:
    n = t_s.size
    for name, arr in (("gyro_b", gyro_b), ("accel_b", accel_b)):
        if arr.shape != (n, 3):
            raise ValueError(f"expected {name} of shape ({n}, 3), got {arr.shape}")
    if rest_candidate.shape != (n,):
        raise ValueError(f"expected rest_candidate of shape ({n},), got {rest_candidate.shape}")
    if not (rest_candidate.dtype == np.bool_ or np.issubdtype(rest_candidate.dtype, np.integer)):
        raise ValueError(f"rest_candidate must be a bool mask or integer codes, got {rest_candidate.dtype}")
    if (
        n
        and rest_candidate.dtype != np.bool_
        and (rest_candidate.min() < CAND_NONE or rest_candidate.max() > CAND_TURN)
    ):
        raise ValueError("rest_candidate holds codes other than CAND_NONE, CAND_STILL, CAND_TURN")
    codes = np.ascontiguousarray(rest_candidate, dtype=np.int8)  # a bool mask: CAND_STILL where True
    pos, vel, euler, bg, ba, pos_std, vel_std = (np.empty((n, 3)) for _ in range(7))
    flag = np.empty(n, dtype=np.int8)
    store_k = np.zeros(capacity, dtype=np.int64)
    store_phi, store_pp, store_pf = (np.zeros((capacity, ERR_SIZE, ERR_SIZE)) for _ in range(3))
    store_dx = np.zeros((capacity, ERR_SIZE))
    eskf_kernel(
        np.ascontiguousarray(t_s, dtype=np.float64),
        np.ascontiguousarray(gyro_b, dtype=np.float64),
        np.ascontiguousarray(accel_b, dtype=np.float64),
        codes,
        params,
        state.nom,
        state.cov,
        pos,
        vel,
        euler,
        bg,
        ba,
        pos_std,
        vel_std,
        flag,
        store_k,
        store_phi,
        store_pp,
        store_pf,
        store_dx,
    )
    out = EskfOutput(pos, vel, euler, bg, ba, pos_std, vel_std, flag, state)
    return out, (store_k, store_phi, store_pp, store_pf, store_dx)


def eskf_filter(
    t_s: FloatArray,
    gyro_b: FloatArray,
    accel_b: FloatArray,
    rest_candidate: RestCodes,
    calib: Calibration,
    settings: EskfSettings = DEFAULT_SETTINGS,
    *,
    state: EskfState | None = None,
    params: FloatArray | None = None,
) -> EskfOutput:
    """Run the causal filter over raw readings (n, 3) with rest candidates (n,).

    ``rest_candidate``: a bool mask (True: at rest) or the codes CAND_NONE / CAND_STILL /
    CAND_TURN of :mod:`imunav.kalman.eskf_kernels` (a turn in place: zero velocity, not still).

    ``state`` (from a previous call's ``output.state``) continues a log chunk by chunk with the
    same numbers as one call; it is not modified (a copy is advanced). ``params``: the settings'
    :func:`params_array`, when the caller keeps it between chunks (it costs ~0.2 ms to build).
    """
    st = initial_state(calib, settings) if state is None else state.copy()
    if params is None:
        params = params_array(settings, calib)
    out, _store = _run(t_s, gyro_b, accel_b, rest_candidate, params, st, 0)
    return out


class EskfSmoothed(NamedTuple):
    """Smoothed per-sample pos_w_m, vel_w_mps, euler_rad, biases (n, 3) and their std per axis.

    ``epoch_sample`` (m,) are the sample indices of the covariance epochs (0: the initial state),
    where ``pos_std_m`` is the smoothed covariance's and between which it is interpolated.
    """

    pos_w_m: FloatArray
    vel_w_mps: FloatArray
    euler_rad: FloatArray
    gyro_bias_b_radps: FloatArray
    accel_bias_b_mps2: FloatArray
    pos_std_m: FloatArray
    vel_std_mps: FloatArray
    epoch_sample: NDArray[np.int64]
    filtered: EskfOutput


def eskf_smooth(
    t_s: FloatArray,
    gyro_b: FloatArray,
    accel_b: FloatArray,
    rest_candidate: RestCodes,
    calib: Calibration,
    settings: EskfSettings = DEFAULT_SETTINGS,
) -> EskfSmoothed:
    """Filter forward, then RTS-smooth offline (a whole log from the initial state).

    The forward pass stores, at the covariance epochs only, Phi, P before and after the updates
    and the injected correction (4 x 15 x 15 + 15 floats per epoch, ~5.5 kB). The backward pass
    gives the smoothed correction of the filtered nominal at each epoch; between epochs it is
    interpolated linearly in time (from the correction at epoch e to the correction of the
    prediction just before epoch e+1, ``corr_{e+1} + dx_{e+1}``) and applied to the filtered
    nominal: p + dp, v + dv, Exp(dtheta_w) rot_wb, biases + dbias.
    """
    params = params_array(settings, calib)
    st = initial_state(calib, settings)
    t = np.ascontiguousarray(t_s, dtype=np.float64)
    out, store = _run(
        t, gyro_b, accel_b, rest_candidate, params, st, _store_capacity(t, settings.cov_period_s)
    )
    store_k, store_phi, store_pp, store_pf, store_dx = store
    m = int(st.nom[N_EPOCHS]) + 1
    if m > store_k.size:
        raise RuntimeError(f"epoch store too small: {m} epochs, room for {store_k.size}")
    corr = np.zeros((m, ERR_SIZE))
    std = np.zeros((m, ERR_SIZE))
    if m > 0:
        eskf_rts_backward(store_phi, store_pp, store_pf, store_dx, m, corr, std)
    ks = store_k[:m].copy()
    pos, vel, euler, bg, ba, pos_std, vel_std = (np.array(a) for a in out[:7])
    eskf_rts_apply(t, ks, corr, std, store_dx, pos, vel, euler, bg, ba, pos_std, vel_std)
    return EskfSmoothed(
        pos,
        vel,
        euler,
        bg,
        ba,
        pos_std,
        vel_std,
        ks,
        out,
    )
