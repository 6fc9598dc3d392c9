"""Presentation of an :class:`~imunav.evaluate.EvaluationReport`: the markdown summary and the error plot.

What ``imunav evaluate`` prints (:func:`evaluation_markdown`) and the PNG it writes per method
(:func:`plot_errors`); the suite and the demo draw the same plot. The metrics themselves are
computed in :mod:`imunav.evaluate` (maths only, no presentation).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imunav.evaluate import EvaluationReport
from imunav.evaluate.metrics import ERROR_AFTER_S
from imunav.report.document import markdown_table


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "n/a" if x is None else format(x, fmt)


def evaluation_markdown(report: EvaluationReport) -> str:
    """A short human-readable summary of ``report``: one line, the metrics table, the drift table."""
    r = report
    rows = [
        [
            "final displacement, ours (m)",
            *(_f(v) for v in r.final_displacement_m),
            _f(float(np.linalg.norm(r.final_displacement_m))),
        ],
        [
            "final displacement, truth (m)",
            *(_f(v) for v in r.true_displacement_m),
            _f(float(np.linalg.norm(r.true_displacement_m))),
        ],
        ["paper accuracy (%)", *(_f(v, ".2f") for v in r.accuracy_pct), ""],
        ["position RMSE (m)", *(_f(v) for v in r.pos_rmse_m), f"ATE {_f(r.ate_m)}"],
    ]
    if r.att_rmse_deg is not None:
        rows.append(
            [
                "attitude RMSE (deg, roll/pitch/yaw about world x/y/z)",
                *(_f(v, ".2f") for v in r.att_rmse_deg),
                f"tilt {_f(r.tilt_rmse_deg, '.2f')}, all {_f(r.att_total_rmse_deg, '.2f')}",
            ]
        )
    if r.gyro_bias_rmse_b_radps is not None:
        rows.append(
            [
                "gyro bias RMSE (deg/s, body)",
                *(_f(float(np.degrees(v)), ".4f") for v in r.gyro_bias_rmse_b_radps),
                "",
            ]
        )
    lines = [
        f"**{r.method}** vs {r.truth_source or 'ground truth'}: "
        f"{r.duration_s:.1f} s, {r.n_samples} samples, alignment `{r.alignment}`"
        + (f" ({r.alignment_note})" if r.alignment_note else ""),
        "",
        markdown_table(["metric", "x", "y", "z", "total"], rows),
    ]
    pct = f" ({_f(r.end_point_error_pct, '.2f')} % of {r.truth_path_length_m:.2f} m)"
    lines += ["", f"End-point error {r.end_point_error_m:.3f} m{pct if r.end_point_error_pct else ''}."]
    after = "; ".join(f"+{h:g} s: {_f(r.error_after(h), '.3f')} m" for h in ERROR_AFTER_S)
    lines += [
        "",
        f"Position error after the first common sample: {after}. "
        f"Horizontal velocity RMSE {r.vel_h_rmse_mps:.3f} m/s.",
    ]
    if r.drift:
        header = [
            "horizon (s)",
            "windows",
            "median drift (m)",
            "p90 drift (m)",
            "median, velocity re-initialised (m)",
            "p90, velocity re-initialised (m)",
        ]
        drift_rows = [
            [
                f"{d.horizon_s:g}",
                f"{d.n_windows}",
                f"{d.median_m:.3f}",
                f"{d.p90_m:.3f}",
                _f(d.median_vel_reinit_m),
                _f(d.p90_vel_reinit_m),
            ]
            for d in r.drift
        ]
        lines += ["", markdown_table(header, drift_rows)]
    if r.skipped_horizons_s:
        skipped = ", ".join(f"{h:g} s" for h in r.skipped_horizons_s)
        lines.append(f"Horizons longer than the span skipped: {skipped}.")
    return "\n".join(lines) + "\n"


def plot_errors(report: EvaluationReport, path: str | Path) -> Path:
    """Write a PNG of the position (and attitude) error over time per world axis.

    Parameters
    ----------
    report : EvaluationReport
    path : str or Path
        Output file (parent folders are created).

    Returns
    -------
    Path
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = 2 if report.att_err_deg is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(9, 3.2 * rows), sharex=True, squeeze=False)
    t = report.t_s - report.t_s[0]
    ax = axes[0, 0]
    for k, name in enumerate("xyz"):
        ax.plot(t, report.pos_err_w_m[:, k], label=name)
    ax.plot(t, np.linalg.norm(report.pos_err_w_m, axis=1), "k--", lw=0.8, label="|e|")
    ax.set_ylabel("position error (m)")
    ax.set_title(f"{report.method} vs {report.truth_source or 'truth'} (alignment {report.alignment})")
    ax.legend(loc="upper left", ncol=4)
    ax.grid(alpha=0.3)
    if report.att_err_deg is not None:
        ax = axes[1, 0]
        for k, name in enumerate(("roll (world x)", "pitch (world y)", "yaw (world z)")):
            ax.plot(t, report.att_err_deg[:, k], label=name)
        ax.set_ylabel("attitude error (deg)")
        ax.legend(loc="upper left", ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel(f"time from {report.t_start_s:.3f} s (s)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


__all__ = ["evaluation_markdown", "plot_errors"]
