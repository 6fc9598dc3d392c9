"""The main job on embedded data (``make demo``, ``imunav demo``).

1. The embedded simulated quadrotor flight (three legs with stops, MEMS errors, seed fixed; made
   by ``imunav simulate``, see ``data/README.md``): every method, trajectories, figures, and an
   evaluation against its ground truth, side by side.
2. A real recording: x-io's foot-mounted walk (MIT, ``data/xio_short_walk.csv.gz``), a ~25 m loop
   that ends where it started: loop-closure error of each method, beside the authors' 82 mm.
3. The paper's experiments reproduced on simulated data (few seeds, for speed).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import TextIO

import numpy as np

from imunav.methods import METHODS

SAMPLE = "sample_quad_legs"
WALK = "xio_short_walk.csv.gz"


def sample_path(name: str = SAMPLE) -> Path:
    """Folder of an embedded sample (``imu0.csv``, ``truth.tum``) inside the installed package."""
    return Path(str(resources.files("imunav") / "data" / name))


def _walk(out_dir: Path, out: TextIO) -> None:
    """The real foot-mounted walk: loop-closure error of every method (preset ``foot`` for all)."""
    import warnings

    from imunav.apps.suite import XIO_PUBLISHED_M
    from imunav.errors import ImuNavWarning
    from imunav.pipeline import navigate
    from imunav.presets import get_preset
    from imunav.readers import read
    from imunav.report.document import markdown_table
    from imunav.report.plots import plot_run
    from imunav.writers import write

    path = sample_path("") / WALK
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ImuNavWarning)
        log = read(path)
    print(f"\n== real recording: {WALK} (x-io Gait-Tracking, MIT; foot-mounted, loop of ~25 m)", file=out)
    for w in caught:
        print(f"reader     {w.message}", file=out)
    wdir = out_dir / "xio_short_walk"
    wdir.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in METHODS:
        traj = navigate(log, name, get_preset("foot"), intermediates=name == "kf-zvc")
        write(traj, wdir / f"{name}.tum")
        if name == "kf-zvc":
            plot_run(log, traj, wdir / "figures")
        rows.append(
            [
                name,
                f"{float(np.linalg.norm(traj.pos_w_m[-1] - traj.pos_w_m[0])):.3f}",
                f"{traj.path_length_m:.1f}",
            ]
        )
    rows.append(["x-io (published)", f"{XIO_PUBLISHED_M['short_walk']:.3f}", "-"])
    table = markdown_table(["method", "loop-closure error [m]", "path [m]"], rows)
    (out_dir / "xio_short_walk.md").write_text(
        f"# x-io short walk: loop closure\n\n{table}\n", encoding="utf-8"
    )
    print("\n" + table + "\n", file=out)
    print(f"wrote      {wdir} and {out_dir / 'xio_short_walk.md'}", file=out)


def run_demo(out_dir: Path, out: TextIO, *, reproduce_seeds: int = 10) -> int:
    """Run the demo into ``out_dir``; print what it did to ``out``; return the exit code."""
    from imunav.apps.summary import format_summary, run_summary
    from imunav.evaluate import evaluate
    from imunav.pipeline import navigate
    from imunav.readers import read, read_truth
    from imunav.report.document import markdown_table
    from imunav.report.evaluation import plot_errors
    from imunav.report.plots import plot_run
    from imunav.writers import write, write_summary

    out_dir.mkdir(parents=True, exist_ok=True)
    src = sample_path()
    log = read(src / "imu0.csv")
    truth = read_truth(src / "truth.tum")
    print(f"== embedded sample: {src.name} (simulated, ground truth known)", file=out)
    rows = []
    for name in METHODS:
        traj = navigate(log, name, intermediates=name == "kf-zvc")
        mdir = out_dir / SAMPLE / name
        mdir.mkdir(parents=True, exist_ok=True)
        write(traj, mdir / "trajectory.tum")
        write(traj, mdir / "trajectory.csv")
        summary = run_summary(log, traj)
        write_summary(summary, mdir / "summary.json")
        rep = evaluate(traj, truth)
        plot_errors(rep, mdir / "errors.png")
        if name == "kf-zvc":
            print(format_summary(summary), file=out)
            plot_run(log, traj, mdir / "figures", truth_xy=truth.pos_w_m[:, :2])
        rows.append(
            [
                name,
                f"{rep.end_point_error_m:.3f}",
                f"{rep.end_point_error_pct:.2f}" if rep.end_point_error_pct is not None else "-",
                f"{rep.ate_m:.3f}",
                f"{rep.tilt_rmse_deg:.3f}" if rep.tilt_rmse_deg is not None else "-",
                f"{rep.att_rmse_deg[2]:.3f}" if rep.att_rmse_deg is not None else "-",
            ]
        )
    table = markdown_table(
        ["method", "end error [m]", "end error [% path]", "ATE [m]", "tilt RMSE [deg]", "yaw RMSE [deg]"],
        rows,
    )
    (out_dir / "sample_evaluation.md").write_text(
        f"# {SAMPLE}: methods against ground truth\n\nalignment: origin-yaw\n\n{table}\n", encoding="utf-8"
    )
    print("\n" + table + "\n", file=out)
    print(
        f"wrote      {out_dir / SAMPLE} (trajectories, summaries, figures)"
        f" and {out_dir / 'sample_evaluation.md'}",
        file=out,
    )

    _walk(out_dir, out)
    from imunav.report.reproduce import reproduce

    print(f"\n== the paper's experiments, reproduced on simulated data ({reproduce_seeds} seeds)", file=out)
    result = reproduce(out_dir / "reproduce", seeds=reproduce_seeds, progress=False)
    print(f"wrote      {result.report_md} and {result.report_html}", file=out)
    return 0
