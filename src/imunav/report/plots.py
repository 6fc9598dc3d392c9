"""Run figures: raw vs compensated signals, angles, position per axis, XY path; rest shaded."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from imunav.errors import SettingsError
from imunav.records import BoolArray, FloatArray, ImuLog, Trajectory
from imunav.runs import stationary_runs

if TYPE_CHECKING:
    from matplotlib.axes import Axes

AXES = ("x", "y", "z")
ANGLES = ("roll", "pitch", "yaw")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def shade_stationary(ax: Axes, t_s: FloatArray, stationary: BoolArray) -> None:
    """Shade the stationary periods of ``stationary`` on ``ax``."""
    for i, (a, b) in enumerate(stationary_runs(stationary)):
        ax.axvspan(t_s[a], t_s[b - 1], color="0.85", lw=0, label="stationary" if i == 0 else None)


def shade_invalid(ax: Axes, t_s: FloatArray, valid: BoolArray) -> None:
    """Hatch the stretches where the solution is not valid (too long without a rest update)."""
    for i, (a, b) in enumerate(stationary_runs(~valid)):
        ax.axvspan(
            t_s[a],
            t_s[b - 1],
            facecolor="none",
            edgecolor="tab:red",
            hatch="//",
            lw=0,
            alpha=0.35,
            label="not valid" if i == 0 else None,
        )


def compensated_signals(traj: Trajectory) -> tuple[FloatArray, FloatArray]:
    """Body rates and world acceleration as the filters used them (biases removed, zero at rest).

    Read from the run itself (``navigate(..., intermediates=True)``); with ZVC they are zero
    where the body was at rest, as the paper's Fig. 3-4 show them.
    """
    from imunav.methods import get_method

    if traj.compensated_rate_b_radps is None or traj.compensated_accel_w_mps2 is None:
        raise SettingsError("the compensated signals need navigate(..., intermediates=True)")
    rate = np.array(traj.compensated_rate_b_radps)
    acc_w = np.array(traj.compensated_accel_w_mps2)
    if get_method(traj.method).zvc:
        rate[traj.stationary] = 0.0
        acc_w[traj.stationary] = 0.0
    return rate, acc_w


def plot_run(
    log: ImuLog, traj: Trajectory, out_dir: str | Path, *, truth_xy: FloatArray | None = None
) -> list[Path]:
    """Write the run's PNG figures into ``out_dir``; return their paths."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = traj.t_s - traj.t_s[0]
    n0 = log.t_s.size - traj.t_s.size
    rate, acc_w = compensated_signals(traj)
    paths: list[Path] = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    def per_axis(
        name: str,
        title: str,
        ylabels: list[str],
        curves: list[tuple[FloatArray, dict[str, Any]]],
        band: FloatArray | None = None,
    ) -> None:
        """Three stacked axes (x, y, z or roll, pitch, yaw), rest shaded, one line per curve;
        ``band``: a +-2 sigma band around the first curve, and the invalid stretches hatched."""
        fig, axs = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
        for i, ax in enumerate(axs):
            shade_stationary(ax, t, traj.stationary)
            if band is not None:
                centre = curves[0][0][:, i]
                ax.fill_between(
                    t,
                    centre - 2 * band[:, i],
                    centre + 2 * band[:, i],
                    color="tab:purple",
                    alpha=0.15,
                    lw=0,
                    label="±2 sigma (error budget)" if i == 0 else None,
                )
                if traj.valid is not None:
                    shade_invalid(ax, t, traj.valid)
            for data, style in curves:
                ax.plot(t, data[:, i], **style)
            ax.set_ylabel(ylabels[i])
        if any("label" in style for _data, style in curves):
            axs[0].legend(loc="upper right", fontsize=8)
        axs[-1].set_xlabel("time [s]")
        fig.suptitle(title)
        save(fig, name)

    per_axis(
        "gyro.png",
        f"Gyroscope, raw vs compensated ({traj.method})",
        [f"gyro {a} [rad/s]" for a in AXES],
        [
            (log.gyro_b_radps[n0:], {"lw": 0.6, "color": "tab:gray", "label": "raw"}),
            (rate, {"lw": 0.9, "color": "tab:blue", "label": "compensated"}),
        ],
    )
    per_axis(
        "accel.png",
        "Accelerometer: raw specific force (body) vs compensated acceleration (world)",
        [f"accel {a} [m/s²]" for a in AXES],
        [
            (log.accel_b_mps2[n0:], {"lw": 0.6, "color": "tab:gray", "label": "raw f_b"}),
            (acc_w, {"lw": 0.9, "color": "tab:red", "label": "compensated a_w"}),
        ],
    )
    per_axis(
        "angles.png",
        "Attitude",
        [f"{a} [deg]" for a in ANGLES],
        [(np.degrees(traj.euler_rad), {"color": "tab:green"})],
    )
    per_axis(
        "position.png",
        "Position per axis (world)"
        + ("; hatched: not valid (unaided too long)" if traj.valid is not None else ""),
        [f"{a} [m]" for a in AXES],
        [(traj.pos_w_m, {"color": "tab:purple", "label": "position"})],
        band=traj.pos_std_m,
    )

    fig, ax = plt.subplots(figsize=(6.5, 6))
    ax.plot(traj.pos_w_m[:, 0], traj.pos_w_m[:, 1], color="tab:purple", label=traj.method)
    if truth_xy is not None:
        ax.plot(truth_xy[:, 0], truth_xy[:, 1], "k--", lw=1, label="reference")
    ax.plot(0, 0, "go", label="start")
    ax.plot(traj.pos_w_m[-1, 0], traj.pos_w_m[-1, 1], "rs", label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("XY path")
    save(fig, "path_xy.png")
    return paths
