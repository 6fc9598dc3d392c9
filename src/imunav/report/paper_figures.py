"""The paper's Figures 3-6, redrawn from simulated runs in the paper's panel layout.

* Fig. 3 -- static test, gyroscope: (a) raw, (b) filtered and compensated;
* Fig. 4 -- static test, accelerometer: (a) raw, (b) filtered and compensated;
* Fig. 5 -- roll test: (a) gyro of a roll-and-back movement, (b) its roll estimate KF vs KF-ZVC,
  (c) gyro of the 46° roll, (d) its roll estimate KF vs KF-ZVC;
* Fig. 6 -- translation test: (a), (b) X / Y acceleration raw vs filtered, (c) position per axis
  LPF vs KF, (d) XY path of the KF vs the reference.

As in the paper the x axis is the sample index ("iteration"); the dotted line is the
uncompensated signal, the solid line the compensated one. Stationary periods (paper Alg. 1) are
shaded. matplotlib (Agg) is imported inside the functions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from imunav.records import GroundTruth, ImuLog, Trajectory
from imunav.report.plots import AXES, _pyplot, compensated_signals, shade_stationary

_COLORS = ("tab:red", "tab:green", "tab:blue")


@dataclass(frozen=True, eq=False)
class Run:
    """One simulated run and what the methods made of it.

    Attributes
    ----------
    log : ImuLog
        The simulated readings.
    truth : GroundTruth
        The simulator's truth.
    trajs : mapping of str to Trajectory
        Navigation results by label (``"kf"``, ``"kf-zvc"``, ``"lpf"``, ...).
    """

    log: ImuLog
    truth: GroundTruth
    trajs: dict[str, Trajectory]


def _iterations(traj: Trajectory) -> Any:
    return np.arange(traj.t_s.size)


def _save(plt: Any, fig: Any, path: Path) -> Path:
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _triad(ax: Any, k: Any, values: Any, title: str, ylabel: str) -> None:
    for i in range(3):
        ax.plot(k, values[:, i], "-", lw=0.8, color=_COLORS[i], label=AXES[i].upper())
    ax.set_title(title, fontsize=10)
    ax.set_ylabel(ylabel)
    ax.set_xlabel("iteration")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, ncol=3)


def fig3_static_gyro(run: Run, path: str | Path) -> Path:
    """Fig. 3: static gyro signal, (a) raw vs (b) after filtering and compensation (kf-zvc)."""
    plt = _pyplot()
    traj = run.trajs["kf-zvc"]
    n0 = run.log.t_s.size - traj.t_s.size
    rate, _acc = compensated_signals(traj)
    k = _iterations(traj)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    _triad(axs[0], k, run.log.gyro_b_radps[n0:], "(a) gyroscope signal, raw", "rate [rad/s]")
    shade_stationary(axs[1], k, traj.stationary)
    _triad(axs[1], k, rate, "(b) after filtering and compensation (KF-ZVC)", "rate [rad/s]")
    lim = float(np.max(np.abs(run.log.gyro_b_radps[n0:]))) * 1.1
    for ax in axs:
        ax.set_ylim(-lim, lim)
    fig.suptitle("Fig. 3  Gyroscope signal, static condition")
    return _save(plt, fig, Path(path))


def fig4_static_accel(run: Run, path: str | Path) -> Path:
    """Fig. 4: static accelerometer, (a) raw specific force vs (b) compensated (world, g on z)."""
    plt = _pyplot()
    traj = run.trajs["kf-zvc"]
    n0 = run.log.t_s.size - traj.t_s.size
    _rate, acc_w = compensated_signals(traj)
    g = traj.calibration.gravity_mps2 if traj.calibration is not None else 0.0
    shown = acc_w.copy()
    shown[:, 2] += g  # the paper's Fig. 4 (b) keeps gravity on Z (9.812 m/s^2)
    k = _iterations(traj)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    _triad(axs[0], k, run.log.accel_b_mps2[n0:], "(a) accelerometer signal before filtering", "[m/s²]")
    shade_stationary(axs[1], k, traj.stationary)
    _triad(axs[1], k, shown, "(b) after filtering and compensation (world frame, + g on Z)", "[m/s²]")
    fig.suptitle("Fig. 4  Accelerometer signal, static condition")
    return _save(plt, fig, Path(path))


def _roll_panel(ax: Any, run: Run, title: str, inset: tuple[float, float, float, float], legend: str) -> None:
    kfz = run.trajs["kf-zvc"]
    k = _iterations(kfz)
    shade_stationary(ax, k, kfz.stationary)
    euler = run.truth.euler_rad
    true_deg = np.zeros(k.size) if euler is None else np.degrees(euler[euler.shape[0] - k.size :, 0])
    ax.plot(k, true_deg, color="0.4", lw=0.8, label="true")
    styles = {
        "kf": (":", "tab:red", 1.4, "KF"),
        "kf-zvc": ("-", "tab:blue", 1.0, "KF-ZVC"),
        "kf (no bias compensation)": ("--", "tab:orange", 0.9, "KF, no bias comp."),
    }
    err_ax = ax.inset_axes(inset)
    for name, (style, color, lw, label) in styles.items():
        if name not in run.trajs:
            continue
        roll = np.degrees(run.trajs[name].euler_rad[:, 0])
        ax.plot(k, roll, style, color=color, lw=lw, label=label)
        err_ax.plot(k, roll - true_deg, style, color=color, lw=lw)
    err_ax.set_title("roll error [deg]", fontsize=7)
    err_ax.tick_params(labelsize=6)
    err_ax.grid(True, alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.set_ylabel("roll [deg]")
    ax.set_xlabel("iteration")
    ax.grid(True, alpha=0.3)
    ax.legend(loc=legend, fontsize=8)


def fig5_roll(roll_and_back: Run, roll46: Run, path: str | Path) -> Path:
    """Fig. 5: gyro signal and roll estimate KF vs KF-ZVC; (a, b) roll and back, (c, d) 46° roll."""
    plt = _pyplot()
    fig, axs = plt.subplots(2, 2, figsize=(12, 7.5))
    for row, (run, what) in enumerate(((roll_and_back, "roll movement"), (roll46, "46° rolling"))):
        traj = run.trajs["kf-zvc"]
        n0 = run.log.t_s.size - traj.t_s.size
        a, b = (("a", "b"), ("c", "d"))[row]
        gyro = run.log.gyro_b_radps[n0:]
        _triad(axs[row, 0], _iterations(traj), gyro, f"({a}) gyroscope signal, {what}", "rate [rad/s]")
        inset = (0.32, 0.12, 0.36, 0.3) if row == 0 else (0.08, 0.5, 0.4, 0.3)
        _roll_panel(
            axs[row, 1],
            run,
            f"({b}) roll estimation, {what}",
            inset,
            "upper left" if row == 0 else "lower right",
        )
    fig.suptitle("Fig. 5  Gyroscope signal of the roll movement test")
    return _save(plt, fig, Path(path))


def fig6_translation(run: Run, path: str | Path, *, lpf_labels: Sequence[str] = ("lpf",)) -> Path:
    """Fig. 6: translation test; acceleration raw vs filtered, position LPF vs KF, XY path.

    ``run.trajs`` must hold ``"kf-zvc"`` (the paper's "KF", with compensation) and the LPF
    variants named in ``lpf_labels``.
    """
    plt = _pyplot()
    kfz = run.trajs["kf-zvc"]
    n0 = run.log.t_s.size - kfz.t_s.size
    _rate, acc_w = compensated_signals(kfz)
    k = _iterations(kfz)
    tpos = run.truth.pos_w_m[run.truth.t_s.size - kfz.t_s.size :]
    fig, axs = plt.subplots(2, 2, figsize=(12, 8))
    for i, ax in enumerate(axs[0]):
        shade_stationary(ax, k, kfz.stationary)
        ax.plot(k, run.log.accel_b_mps2[n0:, i], ":", color="tab:gray", lw=1.0, label="before filtering")
        ax.plot(k, acc_w[:, i], "-", color=_COLORS[i], lw=1.0, label="filtered + compensated")
        ax.set_title(f"({'ab'[i]}) accelerometer signal, {AXES[i].upper()} axis", fontsize=10)
        ax.set_ylabel("[m/s²]")
        ax.set_xlabel("iteration")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax = axs[1, 0]
    styles = ("--", "-.", ":")
    for j, label in enumerate(lpf_labels):
        traj = run.trajs[label]
        for i in range(2):
            ax.plot(
                k,
                traj.pos_w_m[:, i],
                styles[j % 3],
                color=_COLORS[i],
                lw=1.0,
                label=f"{label.upper()}-{AXES[i].upper()}",
            )
    for i in range(2):
        ax.plot(k, kfz.pos_w_m[:, i], "-", color=_COLORS[i], lw=1.6, label=f"KF-{AXES[i].upper()}")
        ax.plot(k, tpos[:, i], "-", color="0.3", lw=0.6, label="true" if i == 0 else None)
    ax.set_title("(c) position estimation in the translation test", fontsize=10)
    ax.set_ylabel("position [m]")
    ax.set_xlabel("iteration")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax = axs[1, 1]
    ax.plot(tpos[:, 0], tpos[:, 1], "k--", lw=1.0, label="reference")
    ax.plot(kfz.pos_w_m[:, 0], kfz.pos_w_m[:, 1], color="tab:blue", lw=1.4, label="KF (kf-zvc)")
    ax.plot(0.0, 0.0, "go", label="start")
    ax.plot(kfz.pos_w_m[-1, 0], kfz.pos_w_m[-1, 1], "rs", label="end (KF)")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("(d) trajectory on the 2-D plane", fontsize=10)
    fig.suptitle("Fig. 6  Acceleration signal, position estimation and trajectory (translation test)")
    return _save(plt, fig, Path(path))
