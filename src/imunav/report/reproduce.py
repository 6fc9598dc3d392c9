"""Reproduce the paper's experiments (§3.1-3.3, Table 1, Fig. 3-6) on simulated data.

:func:`reproduce` simulates the paper's three tests with the paper's sensor error levels
(:meth:`imunav.sim.SensorErrors.paper`), runs the methods over ``N`` Monte-Carlo seeds, and writes
``report.md``, a self-contained ``report.html`` (figures embedded as base64 PNG) and the
figures ``fig3_static_gyro.png`` ... ``fig6_translation.png`` (drawn from one representative seed).

Everything in the report's tables is computed from the simulated runs. The only constants are
the paper's own numbers, in :data:`PAPER` (each with the section it comes from). The paper's
accuracy is :func:`imunav.evaluate.paper_accuracy_pct` (``100 (1 - |final - true| / |true|)``), the
RMSE is :func:`imunav.evaluate.evaluate`'s position RMSE per world axis over the whole run.

Modules: :mod:`~imunav.report.paper_values` (the paper's numbers), :mod:`~imunav.report.experiments`
(the Monte-Carlo runners), :mod:`~imunav.report.sections` and
:mod:`~imunav.report.sections_translation` (the prose), :mod:`~imunav.report.document` (markdown and
HTML); this module composes them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from imunav.pipeline import NavSettings
from imunav.report.document import Document
from imunav.report.experiments import (
    DEFAULT_SEEDS,
    FIGURE_SEED,
    Target,
    done_when_targets,
    run_roll_and_back,
    run_seeds,
    seed_tuple,
    uncompensated,
)
from imunav.report.paper_figures import fig3_static_gyro, fig4_static_accel, fig5_roll, fig6_translation
from imunav.report.paper_values import PAPER, PaperValue, paper
from imunav.report.sections import Context, section_intro, section_roll, section_static
from imunav.report.sections_translation import section_differences, section_table1, section_translation


@dataclass(frozen=True, eq=False)
class ReproductionResult:
    """What :func:`reproduce` wrote and found.

    Attributes
    ----------
    out_dir : Path
    report_md, report_html : Path
    figures : tuple of Path
        The PNG figures (paper Fig. 3-6).
    seeds : tuple of int
        The Monte-Carlo seeds.
    figure_seed : int
        The representative run of the figures and of the "seed" columns.
    elapsed_s : float
        Wall time of the call, s.
    targets : tuple of Target
    summary : mapping of str to float
        Our Monte-Carlo means, keyed ``experiment.variant.metric`` (what the tables show).
    """

    out_dir: Path
    report_md: Path
    report_html: Path
    figures: tuple[Path, ...]
    seeds: tuple[int, ...]
    figure_seed: int
    elapsed_s: float
    targets: tuple[Target, ...]
    summary: Mapping[str, float] = field(default_factory=dict)

    @property
    def all_met(self) -> bool:
        """True when every target is met."""
        return all(t.met for t in self.targets)


def _write_report(out: Path, c: Context) -> tuple[Path, Path]:
    d = Document()
    for section in (
        section_intro,
        section_static,
        section_roll,
        section_translation,
        section_table1,
        section_differences,
    ):
        section(d, c)
    md_path, html_path = out / "report.md", out / "report.html"
    md_path.write_text(d.markdown(), encoding="utf-8")
    html_path.write_text(d.html("imunav: reproduction of Lasmadi et al. 2017"), encoding="utf-8")
    return md_path, html_path


# --------------------------------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------------------------------


def reproduce(
    out_dir: str | Path,
    *,
    seeds: int | Sequence[int] = DEFAULT_SEEDS,
    progress: bool = True,
    settings: NavSettings | None = None,
    figure_seed: int = FIGURE_SEED,
) -> ReproductionResult:
    """Run the paper's experiments on simulated data and write the reproduction report.

    Parameters
    ----------
    out_dir : str or Path
        Folder for ``report.md``, ``report.html`` and the figures (created if missing).
    seeds : int or sequence of int
        Monte-Carlo seeds: a count ``N`` (seeds ``0 .. N-1``) or the seeds themselves.
    progress : bool
        Print a text progress bar on stderr.
    settings : NavSettings, optional
        Method settings (default ``NavSettings()``, the package defaults).
    figure_seed : int
        The representative run drawn in the figures (default 0).

    Returns
    -------
    ReproductionResult
        Paths written, seeds, targets and our Monte-Carlo means.

    Raises
    ------
    ValueError
        ``seeds`` is not a positive count or a non-empty sequence of distinct ints.
    """
    t0 = time.perf_counter()
    seed_list = seed_tuple(seeds)
    s = settings or NavSettings()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    st, runs = run_seeds(seed_list, figure_seed, s, progress=progress)

    figures = {
        "fig3": fig3_static_gyro(runs["static"], out / "fig3_static_gyro.png"),
        "fig4": fig4_static_accel(runs["static"], out / "fig4_static_accel.png"),
        "fig5": fig5_roll(run_roll_and_back(figure_seed, s), runs["roll"], out / "fig5_roll.png"),
        "fig6": fig6_translation(
            runs["translation"], out / "fig6_translation.png", lpf_labels=("lpf", "lpf (no calibration)")
        ),
    }
    targets = done_when_targets(st)
    ctx = Context(st, seed_list, figure_seed, s, figures, targets, time.perf_counter() - t0)
    md, htm = _write_report(out, ctx)
    return ReproductionResult(
        out_dir=out,
        report_md=md,
        report_html=htm,
        figures=tuple(figures.values()),
        seeds=seed_list,
        figure_seed=figure_seed,
        elapsed_s=time.perf_counter() - t0,
        targets=targets,
        summary=MappingProxyType({k: st.mean(k) for k in st.values}),
    )


__all__ = ["PAPER", "PaperValue", "ReproductionResult", "Target", "paper", "reproduce", "uncompensated"]
