"""The error-state filter of imunav.kalman.eskf in plain matrix form, per sample (the test oracle).

Same model, epochs and decisions as the numba kernels, written with numpy matrices and scipy
rotations: Phi_k = I + F_k dt (+ the dt^2/2 position terms) multiplied into Phi per sample, the
covariance propagated at the same epochs, every update as S = H P H^T + R, K = P H^T S^-1.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation
from scipy.stats import chi2

from imunav.kalman.eskf import EskfSettings, EskfState
from imunav.kalman.eskf_kernels import C_P, N_BA, N_BG, N_POS, N_QUAT, N_VEL

I3 = np.eye(3)


def skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_of(q_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(q_wxyz, -1))


def quat_of(rot: Rotation) -> np.ndarray:
    q = np.roll(rot.as_quat(), 1)
    return q if q[0] >= 0 else -q  # sign is irrelevant; compared via rotation matrices


@dataclass
class ReferenceEskf:
    settings: EskfSettings
    gravity: float
    hover_force: float
    p: np.ndarray
    v: np.ndarray
    rot: Rotation
    bg: np.ndarray
    ba: np.ndarray
    P: np.ndarray
    t_prev: float | None = None
    t_epoch: float = 0.0
    Phi: np.ndarray = field(default_factory=lambda: np.eye(15))
    Qs: np.ndarray = field(default_factory=lambda: np.zeros(15))
    block: list[tuple[float, np.ndarray, np.ndarray, bool, np.ndarray]] = field(default_factory=list)
    status: int = 0
    rejected_s: float = 0.0
    hold: np.ndarray | None = None
    hover_dev_mps2: float = 0.0  # the acceleration rejection's reference - hover_force
    counts: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(
            (
                "accepted",
                "rejected",
                "forced",
                "aux_rejected",
                "grav_ok",
                "grav_no",
                "still_rejected",
                "turn_accepted",
            ),
            0,
        )
    )
    # flight phase and drag aiding (imunav.kalman.eskf_aiding)
    airborne: bool = False
    motion_s: float = 0.0
    rest_run_s: float = 0.0
    drag_rejected_s: float = 0.0
    prev_rate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    flight: dict[str, int] = field(
        default_factory=lambda: dict.fromkeys(
            ("takeoffs", "landings", "drag_accepted", "drag_rejected", "vertical_prior_updates"), 0
        )
    )

    @property
    def gates(self) -> tuple[float, float, float]:
        """chi2 quantiles (3 dof) of the rest, auxiliary and motion gates."""
        if not hasattr(self, "_gates"):
            s = self.settings
            probs = (s.gate_probability, s.aux_gate_probability, s.motion_gate_probability)
            self._gates = tuple(float(chi2.ppf(p, 3)) for p in probs)
        return self._gates  # type: ignore[return-value]

    @classmethod
    def from_state(
        cls, state: EskfState, settings: EskfSettings, gravity: float, hover_force: float
    ) -> ReferenceEskf:
        nom = state.nom
        return cls(
            settings,
            gravity,
            hover_force,
            nom[N_POS : N_POS + 3].copy(),
            nom[N_VEL : N_VEL + 3].copy(),
            rot_of(nom[N_QUAT : N_QUAT + 4]),
            nom[N_BG : N_BG + 3].copy(),
            nom[N_BA : N_BA + 3].copy(),
            state.cov[C_P].copy(),
        )

    # --- prediction
    def predict(self, t: float, gyro: np.ndarray, accel: np.ndarray, cand: int) -> bool:
        if self.t_prev is None:
            self.block.append((0.0, gyro, accel, cand, self.v.copy()))
            self.t_prev = t
            self.t_epoch = t
            return False
        dt = t - self.t_prev
        self.t_prev = t
        w = gyro - self.bg
        f = accel - self.ba
        rot_mid = self.rot * Rotation.from_rotvec(0.5 * w * dt)
        R = rot_mid.as_matrix()
        f_w = R @ f
        self.rot = self.rot * Rotation.from_rotvec(w * dt)
        v1 = self.v + (f_w - np.array([0.0, 0.0, self.gravity])) * dt
        self.p = self.p + 0.5 * (self.v + v1) * dt
        self.v = v1
        self.block.append((dt, gyro, accel, cand, v1.copy()))
        A = -skew(f_w)
        Phi_k = np.eye(15)
        Phi_k[0:3, 3:6] = dt * I3
        Phi_k[0:3, 6:9] = 0.5 * dt * dt * A
        Phi_k[0:3, 12:15] = -0.5 * dt * dt * R
        Phi_k[3:6, 6:9] = dt * A
        Phi_k[3:6, 12:15] = -dt * R
        Phi_k[6:9, 9:12] = -dt * R
        self.Phi = Phi_k @ self.Phi
        s = self.settings
        q = np.zeros(15)
        q[3:6] = s.accel_noise_mps2_per_sqrt_hz**2 * dt
        q[6:9] = s.gyro_noise_radps_per_sqrt_hz**2 * dt + s.gyro_scale_std**2 * np.linalg.norm(w) * dt
        q[9:12] = s.gyro_bias_rw_radps_per_sqrt_s**2 * dt
        q[12:15] = s.accel_bias_rw_mps2_per_sqrt_s**2 * dt
        self.Qs = self.Qs + q
        return bool(t - self.t_epoch + 0.5 * dt >= s.cov_period_s)

    def propagate(self) -> None:
        Q = np.diag(self.Qs)
        self.P = self.Phi @ self.P @ self.Phi.T + 0.5 * (self.Phi @ Q @ self.Phi.T + Q)
        self.P = 0.5 * (self.P + self.P.T)
        self.Phi = np.eye(15)
        self.Qs = np.zeros(15)
        self.t_epoch = self.t_prev if self.t_prev is not None else 0.0

    # --- updates
    def update(
        self,
        H: np.ndarray,
        y: np.ndarray,
        r: float,
        gate: float,
        force: bool,
        thrust_b: np.ndarray | None = None,
    ) -> tuple[bool, float]:
        """m-D update, R = r I; with ``thrust_b`` the gain is kept off vertical position and velocity
        and off the accelerometer bias along thrust_b, and the covariance takes the Joseph form."""
        S = H @ self.P @ H.T + r * np.eye(H.shape[0])
        nis = float(y @ np.linalg.solve(S, y))
        if not (force or nis <= gate):
            return False, nis
        K = self.P @ H.T @ np.linalg.inv(S)
        if thrust_b is not None:
            K[2, :] = 0.0
            K[5, :] = 0.0
            K[12:15, :] -= np.outer(thrust_b, thrust_b @ K[12:15, :])
            A = np.eye(15) - K @ H
            self.P = A @ self.P @ A.T + r * K @ K.T  # Joseph: right for the restricted gain
        else:
            self.P = self.P - K @ H @ self.P
        self.P = 0.5 * (self.P + self.P.T)
        self._inject(K @ y)
        return True, nis

    def _inject(self, dx: np.ndarray) -> None:
        self.p = self.p + dx[0:3]
        self.v = self.v + dx[3:6]
        self.rot = Rotation.from_rotvec(dx[6:9]) * self.rot
        self.bg = self.bg + dx[9:12]
        self.ba = self.ba + dx[12:15]

    def drag_update(
        self, g_mean: np.ndarray, f_mean: np.ndarray, v_mean: np.ndarray, block_t: float, force: bool
    ) -> bool:
        drag = self.settings.drag
        assert drag is not None
        w = g_mean - self.bg
        alpha = (w - self.prev_rate) / block_t
        arm = drag.lever_arm_b_m
        f_cm = f_mean - self.ba - (np.cross(alpha, arm) + np.cross(w, np.cross(w, arm)))
        R = self.rot.as_matrix()
        v_b = R.T @ v_mean - np.cross(w, arm)
        U = drag.rotor_axes_b.T[0:2]  # rotor x, y axes in the IMU frame (rows)
        mu = drag.drag_per_s
        y = U @ f_cm + mu * (U @ v_b)
        W = (R @ U.T).T  # the same axes in the world frame
        H = np.zeros((2, 15))
        H[:, 3:6] = -mu[:, None] * W
        H[:, 6:9] = -mu[:, None] * np.cross(W, v_mean)
        H[:, 12:15] = U
        self.prev_rate = w
        r = drag.drag_std_mps2**2 + self.settings.accel_noise_mps2_per_sqrt_hz**2 / block_t
        gate = float(chi2.ppf(self.settings.drag_gate_probability, 2))
        return self.update(H, y, r, gate, force, drag.rotor_axes_b[:, 2])[0]

    def flight_aiding(
        self, rest_applied: bool, g_mean: np.ndarray, f_mean: np.ndarray, v_mean: np.ndarray, block_t: float
    ) -> None:
        s = self.settings
        if rest_applied:
            self.rest_run_s += block_t
            self.motion_s = 0.0
        else:
            self.motion_s += block_t
            self.rest_run_s = 0.0
        if not self.airborne and self.motion_s >= s.ground_switch_s:
            self.airborne = True
            self.flight["takeoffs"] += 1
        elif self.airborne and self.rest_run_s >= s.ground_switch_s:
            self.airborne = False
            self.flight["landings"] += 1
        aiding = self.airborne and not rest_applied and block_t > 0
        if s.drag is not None:
            if aiding:
                force = self.drag_rejected_s >= s.rest_force_after_s
                if self.drag_update(g_mean, f_mean, v_mean, block_t, force):
                    self.flight["drag_accepted"] += 1
                    self.drag_rejected_s = 0.0
                else:
                    self.flight["drag_rejected"] += 1
                    self.drag_rejected_s += block_t
            else:
                self.prev_rate = g_mean - self.bg
                self.drag_rejected_s = 0.0
        if s.vertical_prior_mps is not None and aiding:
            H = np.zeros((1, 15))
            H[0, 5] = 1.0
            self.update(H, -self.v[2:3], s.vertical_prior_mps**2 / block_t, np.inf, True, None)
            self.flight["vertical_prior_updates"] += 1

    def _h(self, col: int) -> np.ndarray:
        H = np.zeros((3, 15))
        H[:, col : col + 3] = I3
        return H

    def gravity_update(self, f_mean: np.ndarray, r: float, gate: float, force: bool) -> tuple[bool, float]:
        R = self.rot.as_matrix()
        g_w = np.array([0.0, 0.0, self.gravity])
        H = np.zeros((3, 15))
        H[:, 6:9] = R.T @ skew(g_w)
        H[:, 12:15] = I3
        return self.update(H, f_mean - (R.T @ g_w + self.ba), r, gate, force)

    def epoch(self) -> int:
        s = self.settings
        gate_rest, gate_aux, gate_motion = self.gates
        n = len(self.block)
        n_rest = sum(1 for b in self.block if b[3])
        n_turn = sum(1 for b in self.block if b[3] == 2)  # a turn in place: zero velocity, not still
        turn = n_turn > 0
        block_t = sum(b[0] for b in self.block)
        g_mean = np.mean([b[1] for b in self.block], axis=0)
        f_mean = np.mean([b[2] for b in self.block], axis=0)
        status = 0
        motion_gravity = n > 0 and n_rest == n_turn  # no still candidate in the block
        if n > 0 and n_rest == n and block_t > 0:
            r_rate = s.gyro_noise_radps_per_sqrt_hz**2 / block_t + s.zero_rate_floor_radps**2
            r_grav = s.accel_noise_mps2_per_sqrt_hz**2 / block_t + s.gravity_floor_mps2**2
            r_zupt = s.zupt_std_mps**2
            if turn:  # velocity |w| r and centripetal |w|^2 r of an IMU off the turn's axis
                w2 = float(np.sum((g_mean - self.bg) ** 2))
                r_zupt += w2 * s.turn_lever_arm_m**2
                r_grav += w2 * w2 * s.turn_lever_arm_m**2
            still = True
            if s.still_test:  # NIS of the zero-rate and gravity updates, not applied (gate -1)
                nis_rate = 0.0 if turn else self.update(self._h(9), g_mean - self.bg, r_rate, -1.0, False)[1]
                nis_grav = self.gravity_update(f_mean, r_grav + s.still_floor_mps2**2, -1.0, False)[1]
                still = nis_rate <= gate_rest and nis_grav <= gate_rest
            force = still and not turn and self.rejected_s >= s.rest_force_after_s
            if still:
                ok, nis = self.update(self._h(3), -self.v, r_zupt, gate_rest, force)
            else:
                ok, nis = False, np.inf
                self.counts["still_rejected"] += 1
            if ok:
                motion_gravity = False
                status = 6 if turn else (3 if nis > gate_rest else 1)
                self.counts["turn_accepted" if turn else ("forced" if status == 3 else "accepted")] += 1
                self.rejected_s = 0.0
                if (
                    s.zero_rate
                    and not turn
                    and not self.update(self._h(9), g_mean - self.bg, r_rate, gate_aux, force)[0]
                ):
                    self.counts["aux_rejected"] += 1
                if s.rest_gravity and not self.gravity_update(f_mean, r_grav, gate_aux, force)[0]:
                    self.counts["aux_rejected"] += 1
                if turn:
                    self.hold = None
                elif s.position_hold:
                    if self.hold is not None:
                        ok2 = self.update(
                            self._h(0), self.hold - self.p, s.position_hold_std_m**2, gate_aux, force
                        )[0]
                        if not ok2:
                            self.counts["aux_rejected"] += 1
                    else:
                        self.hold = self.p.copy()
            else:
                status = 2
                self.counts["rejected"] += 1
                self.rejected_s = self.rejected_s + block_t if still and not turn else 0.0
                self.hold = None
        else:
            self.rejected_s = 0.0
            self.hold = None
        reference = self.hover_force + self.hover_dev_mps2
        near_g = n > 0 and abs(np.linalg.norm(f_mean) - reference) <= s.accel_rejection_mps2
        drag_air = s.drag is not None and self.airborne
        if motion_gravity and s.motion_gravity and near_g and not drag_air:
            ok = self.gravity_update(f_mean, s.gravity_motion_std_mps2**2, gate_motion, False)[0]
            self.counts["grav_ok" if ok else "grav_no"] += 1
        tilt_var = self.P[6, 6] + self.P[7, 7]
        if n > 0 and tilt_var <= s.hover_tilt_std_rad**2:  # the mean world-vertical specific force
            fz_w = float((self.rot.as_matrix() @ f_mean)[2])
            alpha = min(1.0, block_t / s.hover_tau_s)
            self.hover_dev_mps2 += alpha * (fz_w - self.hover_force - self.hover_dev_mps2)
        if n > 0:
            v_mean = np.mean([b[4] for b in self.block], axis=0)
            self.flight_aiding(status in (1, 3), g_mean, f_mean, v_mean, block_t)
        self.status = status
        self.block = []
        return status


def eskf_reference(
    t_s: np.ndarray,
    gyro_b: np.ndarray,
    accel_b: np.ndarray,
    rest_candidate: np.ndarray,
    state: EskfState,
    settings: EskfSettings,
    gravity: float,
    hover_force: float,
) -> dict[str, np.ndarray]:
    """Per-sample pos, vel, rot matrices, biases, P diagonal, rest flags (the kernel's outputs);
    ``hover_force`` the static period's |mean f| (the acceleration rejection's reference)."""
    ref = ReferenceEskf.from_state(state, settings, gravity, hover_force)
    n = t_s.size
    out = {
        "pos": np.empty((n, 3)),
        "vel": np.empty((n, 3)),
        "rot": np.empty((n, 3, 3)),
        "bg": np.empty((n, 3)),
        "ba": np.empty((n, 3)),
        "pos_std": np.empty((n, 3)),
        "vel_std": np.empty((n, 3)),
        "flag": np.empty(n, dtype=np.int8),
        "P": np.empty((n, 15, 15)),
    }
    for k in range(n):
        code = int(rest_candidate[k])  # 0 none, 1 still, 2 turning in place (bool: 0 / 1)
        cand = code != 0
        status = ref.status
        if ref.predict(t_s[k], gyro_b[k], accel_b[k], code):
            ref.propagate()
            status = ref.epoch()
        no_flag = 5 if settings.drag is not None and ref.airborne and ref.drag_rejected_s == 0.0 else 0
        out["flag"][k] = no_flag if not cand else (4 if status == 0 else status)
        out["pos"][k] = ref.p
        out["vel"][k] = ref.v
        out["rot"][k] = ref.rot.as_matrix()
        out["bg"][k] = ref.bg
        out["ba"][k] = ref.ba
        out["pos_std"][k] = np.sqrt(np.diag(ref.P)[0:3])
        out["vel_std"][k] = np.sqrt(np.diag(ref.P)[3:6])
        out["P"][k] = ref.P
    out["counts"] = np.array(
        [ref.counts[k] for k in ("accepted", "rejected", "forced", "aux_rejected", "grav_ok", "grav_no")]
        + [ref.counts["still_rejected"], ref.counts["turn_accepted"]]
    )
    out["flight"] = np.array(list(ref.flight.values()))
    out["hover_dev_mps2"] = np.array(ref.hover_dev_mps2)
    return out
