"""``imunav compare``: every navigation method on one log, one table, one overlay figure, one JSON.

The caller reads the log and says how one method is navigated (``navigate(name) -> (trajectory,
the log navigated)``: the CLI passes its own gap- and ``--static``-aware navigation, so a log is
navigated here exactly as ``imunav run`` navigates it). Per method the numbers come from the
code that already computes them: :func:`imunav.apps.summary.run_summary` (end point, path, rest
and valid shares, longest unaided stretch, final position std) and, with ground truth,
:func:`imunav.evaluate.evaluate` (end-point error, ATE, tilt RMSE). A method that fails with an
:class:`~imunav.errors.ImuNavError` gets a row saying so; when every method fails, the first
error is raised (the command then fails as ``imunav run`` would).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from imunav.apps.summary import run_summary
from imunav.errors import ImuNavError, SettingsError
from imunav.evaluate import Alignment, EvaluationReport, evaluate
from imunav.methods import METHODS, get_method
from imunav.records import FloatArray, GroundTruth, ImuLog, Trajectory
from imunav.report.document import markdown_table

#: Navigates one method by name: (trajectory, the log it navigated, e.g. one segment between gaps).
NavigateFn = Callable[[str], tuple[Trajectory, ImuLog]]

FIGURE_NAME = "compare.png"
JSON_NAME = "compare.json"


@dataclass(frozen=True)
class MethodResult:
    """One method's row: its run summary and evaluation, or the error that stopped it."""

    method: str
    traj: Trajectory | None = None
    summary: dict[str, Any] | None = None
    report: EvaluationReport | None = None
    error: str | None = None

    def as_dict(self) -> dict[str, Any]:
        """The row's numbers, JSON-ready (None where a method has no such quantity)."""
        if self.summary is None:
            return {"method": self.method, "ok": False, "error": self.error}
        s = self.summary
        out: dict[str, Any] = {
            "method": self.method,
            "ok": True,
            "final_pos_w_m": s["final_pos_w_m"],
            "path_length_m": s["distance_m"],
            "stationary_share": s["stationary_share"],
            "valid_share": s.get("valid_share"),
            "longest_unaided_s": s.get("longest_unaided_s"),
            "final_pos_std_m": s.get("final_pos_std_m"),
            "navigated_span_s": s.get("navigated_span_s"),
        }
        if self.report is not None:
            r = self.report
            out["end_point_error_m"] = r.end_point_error_m
            out["end_point_error_pct"] = r.end_point_error_pct
            out["ate_m"] = r.ate_m
            out["tilt_rmse_deg"] = r.tilt_rmse_deg
        return out


@dataclass(frozen=True)
class Comparison:
    """Every method's result on one log, and the truth they were evaluated against (if any)."""

    source: str
    results: tuple[MethodResult, ...]
    truth: GroundTruth | None = None
    alignment: str = "origin-yaw"

    @property
    def ok(self) -> tuple[MethodResult, ...]:
        """The methods that ran."""
        return tuple(r for r in self.results if r.summary is not None)

    def as_dict(self) -> dict[str, Any]:
        """The table's numbers, JSON-ready."""
        return {
            "source": self.source,
            "truth": None if self.truth is None else self.truth.meta.get("source"),
            "alignment": self.alignment if self.truth is not None else None,
            "methods": [r.as_dict() for r in self.results],
        }


def parse_methods(text: str | None) -> list[str]:
    """``--methods raw,kf``: known names in the order given, without repeats; None or "all": every one."""
    if text is None or text.strip() == "all":
        return list(METHODS)
    names = list(dict.fromkeys(n.strip() for n in text.split(",") if n.strip()))
    if not names:
        raise SettingsError(f"--methods: expected names separated by commas, got {text!r}")
    for name in names:
        get_method(name)  # SettingsError naming the known methods
    return names


def compare_methods(
    navigate: NavigateFn,
    methods: Sequence[str],
    *,
    source: str = "",
    truth: GroundTruth | None = None,
    alignment: Alignment = "origin-yaw",
) -> Comparison:
    """Run every method of ``methods`` through ``navigate`` (and :func:`evaluate` with ``truth``).

    Raises
    ------
    ImuNavError
        The first method's error when every method failed.
    """
    results: list[MethodResult] = []
    first: ImuNavError | None = None
    for name in methods:
        try:
            traj, log = navigate(name)
            report = None if truth is None else evaluate(traj, truth, alignment=alignment)
        except ImuNavError as err:
            first = first or err
            results.append(MethodResult(name, error=f"{type(err).__name__}: {err}"))
            continue
        summary = run_summary(log, traj)
        summary["navigated_span_s"] = [float(traj.t_s[0]), float(traj.t_s[-1])]
        results.append(MethodResult(name, traj, summary, report))
    if first is not None and not any(r.summary is not None for r in results):
        raise first
    return Comparison(source, tuple(results), truth, alignment)


def _f(x: float | None, fmt: str = ".3f") -> str:
    return "-" if x is None else format(x, fmt)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f}"


def comparison_table(c: Comparison) -> str:
    """The markdown table: one row per method (a failed method: its error in the second column)."""
    header = [
        "method",
        "final x (m)",
        "final y (m)",
        "final z (m)",
        "path (m)",
        "rest (%)",
        "valid (%)",
        "longest unaided (s)",
        "final pos std (m)",
    ]
    if c.truth is not None:
        header += ["end error (m)", "ATE (m)", "tilt RMSE (deg)"]
    rows = []
    for r in c.results:
        d = r.as_dict()
        if not d["ok"]:
            rows.append([r.method, f"failed: {r.error}"])
            continue
        row = [
            r.method,
            *(_f(v) for v in d["final_pos_w_m"]),
            _f(d["path_length_m"]),
            _pct(d["stationary_share"]),
            _pct(d["valid_share"]),
            _f(d["longest_unaided_s"], ".2f"),
            _f(d["final_pos_std_m"], ".3g"),
        ]
        if c.truth is not None:
            row += [_f(d.get("end_point_error_m")), _f(d.get("ate_m")), _f(d.get("tilt_rmse_deg"), ".2f")]
        rows.append(row)
    return markdown_table(header, rows)


def format_comparison(c: Comparison) -> str:
    """What ``imunav compare`` prints: one line naming the log (and truth), then the table."""
    line = f"compare    {c.source or '-'}"
    s = c.ok[0].summary if c.ok else None
    if s is not None:
        line += f": {s['samples']} samples navigated at {s['rate_hz']:.1f} Hz"
    if c.truth is not None:
        line += f"; against {c.truth.meta.get('source') or 'ground truth'}, alignment `{c.alignment}`"
    return line + "\n\n" + comparison_table(c)


def _truth_in_our_frame(c: Comparison) -> FloatArray | None:
    """The truth positions moved into our world frame by the first evaluated method's alignment."""
    reports = [r.report for r in c.ok if r.report is not None]
    if c.truth is None or not reports:
        return None
    rot, trans = reports[0].alignment_rot, reports[0].alignment_trans_m
    return np.asarray(c.truth.pos_w_m @ rot.T + trans, dtype=np.float64)


def plot_comparison(c: Comparison, path: str | Path) -> Path:
    """Write the overlay figure: x-y track of every method (and the truth), position error vs time.

    The error panel (the norm of ``EvaluationReport.pos_err_w_m``) is drawn only with a truth.
    """
    from imunav.report.plots import _pyplot

    plt = _pyplot()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    truth_w = _truth_in_our_frame(c)
    panels = 2 if truth_w is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(6.5 * panels, 6), squeeze=False)
    ax = axes[0, 0]
    if truth_w is not None:
        ax.plot(truth_w[:, 0], truth_w[:, 1], "k--", lw=1.2, label="truth", zorder=3)
    t0 = min(float(r.traj.t_s[0]) for r in c.ok if r.traj is not None)
    for k, r in enumerate(c.ok):
        if r.traj is None:
            continue
        color = f"C{k}"
        pos = r.traj.pos_w_m
        ax.plot(pos[:, 0], pos[:, 1], color=color, lw=1.0, label=r.method)
        ax.plot(pos[-1, 0], pos[-1, 1], "s", color=color, ms=5)
        if r.report is not None and panels == 2:
            err = np.linalg.norm(r.report.pos_err_w_m, axis=1)
            axes[0, 1].plot(r.report.t_s - t0, err, color=color, lw=1.0, label=r.method)
    ax.plot(0, 0, "go", label="start")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"XY track per method: {Path(c.source).name or 'log'}")
    if panels == 2:
        ax = axes[0, 1]
        ax.set_xlabel(f"time from {t0:.3f} s [s]")
        ax.set_ylabel("position error |e| [m]")
        ax.set_title(f"position error vs truth (alignment {c.alignment})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def run_compare(
    navigate: NavigateFn,
    methods: Sequence[str],
    out_dir: str | Path,
    *,
    source: str = "",
    truth: GroundTruth | None = None,
    alignment: Alignment = "origin-yaw",
) -> tuple[Comparison, Path, Path]:
    """:func:`compare_methods`, then ``out_dir/compare.png`` and ``out_dir/compare.json``.

    Returns
    -------
    (comparison, figure path, JSON path)
    """
    from imunav.writers import write_summary

    c = compare_methods(navigate, methods, source=source, truth=truth, alignment=alignment)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    png = plot_comparison(c, out / FIGURE_NAME)
    js = write_summary(c.as_dict(), out / JSON_NAME)
    return c, png, js


__all__ = [
    "Comparison",
    "MethodResult",
    "NavigateFn",
    "compare_methods",
    "comparison_table",
    "format_comparison",
    "parse_methods",
    "plot_comparison",
    "run_compare",
]
