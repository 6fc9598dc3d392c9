"""Reproduce the paper's experiments (§3.1-3.3, Table 1, Fig. 3-6) on simulated data.

:func:`reproduce` simulates the paper's three tests with the paper's sensor error levels
(:meth:`imunav.sim.SensorErrors.paper`), runs the methods over ``N`` Monte-Carlo seeds, and writes
``report.md``, a self-contained ``report.html`` (figures embedded as base64 PNG) and the
figures ``fig3_static_gyro.png`` ... ``fig6_translation.png`` (drawn from one representative seed).

Everything in the report's tables is computed from the simulated runs. The only constants are
the paper's own numbers, in :data:`PAPER` (each with the section it comes from). The paper's
accuracy is :func:`imunav.evaluate.paper_accuracy_pct` (``100 (1 - |final - true| / |true|)``), the
RMSE is :func:`imunav.evaluate.evaluate`'s position RMSE per world axis over the whole run.
"""

from __future__ import annotations

import base64
import html
import math
import re
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from imunav.evaluate import EvaluationReport, evaluate, paper_accuracy_pct
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.pipeline import NavSettings, navigate
from imunav.records import Calibration, FloatArray, GroundTruth, ImuLog, Trajectory
from imunav.report.paper_figures import (
    Run,
    fig3_static_gyro,
    fig4_static_accel,
    fig5_roll,
    fig6_translation,
)
from imunav.report.plots import compensated_signals
from imunav.sim import SCENARIOS, SensorErrors, simulate

RATE_HZ = 100.0  # paper §3.3: "713 data sampling of 0.01 seconds rate"
DEFAULT_SEEDS = 50
FIGURE_SEED = 0
_AXES = ("x", "y", "z")


# --------------------------------------------------------------------------------------------------
# the paper's own numbers (the only constants of the report)
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperValue:
    """One number printed in the paper, with where it is printed and what it is."""

    value: float
    section: str
    what: str


def _table1() -> dict[str, PaperValue]:
    # Q = beta = 0.00617^e, R = k cov(a_i); then final X, Y (m), RMSE X, Y (m), accuracy X, Y (%)
    rows = (
        (0.25, 1, 3.5436, 2.0508, 0.0626, 0.0394, 22.82, -5.08),
        (0.5, 1, 2.6569, 0.4743, 0.0246, 0.0197, 67.15, 47.43),
        (1.0, 1, 2.0102, 0.7610, 3.8355e-04, 0.0090, 99.49, 76.1),
        (1.0, 10, 1.9625, 0.9624, 0.0014, 0.0014, 98.12, 96.24),
        (1.0, 100, 1.9491, 0.9311, 0.0019, 0.0026, 97.45, 93.11),
        (1.0, 1000, 1.9451, 0.8964, 0.0021, 0.0039, 94.51, 89.64),
    )
    names = ("beta_exponent", "k", "final_x_m", "final_y_m", "rmse_x_m", "rmse_y_m", "acc_x_pct", "acc_y_pct")
    out = {"table1.beta_base": PaperValue(0.00617, "Table 1, §3.3", "base of Q = beta")}
    for r, row in enumerate(rows, start=1):
        for name, value in zip(names, row, strict=True):
            out[f"table1.r{r}.{name}"] = PaperValue(float(value), "Table 1", f"row {r}: {name}")
    return out


#: Every number of the paper that the report compares with, keyed ``experiment.quantity``.
PAPER: Mapping[str, PaperValue] = MappingProxyType(
    {
        # §3.1 static test, Fig. 3 (a): raw gyro amplitude range per axis, rad/s
        "static.gyro_min_x_radps": PaperValue(-0.0020, "§3.1", "raw gyro X minimum"),
        "static.gyro_max_x_radps": PaperValue(0.0026, "§3.1", "raw gyro X maximum"),
        "static.gyro_min_y_radps": PaperValue(-0.0067, "§3.1", "raw gyro Y minimum"),
        "static.gyro_max_y_radps": PaperValue(0.0061, "§3.1", "raw gyro Y maximum"),
        "static.gyro_min_z_radps": PaperValue(-0.0060, "§3.1", "raw gyro Z minimum"),
        "static.gyro_max_z_radps": PaperValue(0.0069, "§3.1", "raw gyro Z maximum"),
        "static.gyro_compensated_radps": PaperValue(0.0, "§3.1, Fig. 3 (b)", "compensated gyro, all axes"),
        "static.accel_compensated_xy_mps2": PaperValue(0.0, "§3.1, Fig. 4 (b)", "compensated accel X, Y"),
        "static.accel_compensated_z_mps2": PaperValue(9.812, "§3.1, Fig. 4 (b)", "compensated accel Z"),
        # §3.2 roll test, Fig. 5 (c, d)
        "roll.angle_deg": PaperValue(46.0, "§3.2", "roll angle of the test"),
        "roll.kf_final_error_deg": PaperValue(4.8615, "§3.2", "final roll error, KF"),
        "roll.kfzvc_final_error_deg": PaperValue(1.9050, "§3.2", "final roll error, KF-ZVC"),
        "roll.kfzvc_final_rad": PaperValue(0.8361, "§3.2", "final roll estimate, KF-ZVC"),
        "roll.iteration_a": PaperValue(160, "§3.2", "iteration where drift starts"),
        "roll.kf_at_a_rad": PaperValue(0.0110, "§3.2", "KF roll at iteration 160, rad"),
        "roll.kf_at_a_deg": PaperValue(0.6303, "§3.2", "KF roll at iteration 160, deg as printed"),
        "roll.kfzvc_at_a_rad": PaperValue(0.00024, "§3.2", "KF-ZVC roll at iteration 160, rad"),
        "roll.kfzvc_at_a_deg": PaperValue(0.0014, "§3.2", "KF-ZVC roll at iteration 160, deg as printed"),
        "roll.iteration_b": PaperValue(645, "§3.2", "second iteration quoted"),
        "roll.kf_at_b_rad": PaperValue(0.0459, "§3.2", "KF roll at iteration 645, rad"),
        "roll.kf_at_b_deg": PaperValue(2.6299, "§3.2", "KF roll at iteration 645, deg as printed"),
        "roll.kfzvc_at_b_rad": PaperValue(0.0100, "§3.2", "KF-ZVC roll at iteration 645, rad"),
        "roll.kfzvc_at_b_deg": PaperValue(0.0573, "§3.2", "KF-ZVC roll at iteration 645, deg as printed"),
        # §3.3 translation test, Fig. 6
        "translation.samples": PaperValue(713, "§3.3", "samples in the test"),
        "translation.dt_s": PaperValue(0.01, "§3.3", "sampling interval"),
        "translation.cov_samples": PaperValue(200, "§3.3", "samples of cov(a_i)"),
        "translation.true_x_m": PaperValue(2.0, "§3.3", "true final X"),
        "translation.true_y_m": PaperValue(1.0, "§3.3", "true final Y"),
        "translation.lpf_x_m": PaperValue(35.8510, "§3.3", "final X by LPF"),
        "translation.lpf_y_m": PaperValue(17.9774, "§3.3", "final Y by LPF"),
        "translation.kf_x_m": PaperValue(1.9625, "§3.3", "final X by KF (with compensation)"),
        "translation.kf_y_m": PaperValue(0.9624, "§3.3", "final Y by KF (with compensation)"),
        "translation.kf_acc_x_pct": PaperValue(98.12, "§3.3", "KF-X accuracy"),
        "translation.kf_acc_y_pct": PaperValue(96.24, "§3.3", "KF-Y accuracy"),
        **_table1(),
    }
)


def paper(key: str) -> float:
    """The paper's number ``key`` of :data:`PAPER`."""
    return PAPER[key].value


# --------------------------------------------------------------------------------------------------
# result records
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Target:
    """A done-when target: our value, the bound, and whether it is met."""

    name: str
    ours: float
    bound: float
    relation: str  # ">=" or "<"
    met: bool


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


# --------------------------------------------------------------------------------------------------
# experiments: one seed each
# --------------------------------------------------------------------------------------------------

Metrics = dict[str, float]

#: Table 1's grid: (label of Q, beta exponent of 0.00617, k of R = k cov(a_i)).
TABLE1_GRID: tuple[tuple[str, float, float], ...] = (
    ("0.00617^(1/4)", 0.25, 1.0),
    ("0.00617^(1/2)", 0.5, 1.0),
    ("0.00617", 1.0, 1.0),
    ("0.00617", 1.0, 10.0),
    ("0.00617", 1.0, 100.0),
    ("0.00617", 1.0, 1000.0),
)

#: Translation-test variants beside Table 1's grid (label -> how it is run).
TRANSLATION_VARIANTS = ("raw", "lpf", "lpf (no calibration)", "kf", "kf-zvc", "kf-zvc (tilt held)")
ROLL_VARIANTS = ("kf", "kf-zvc", "kf (no bias compensation)")


def _simulate(scenario: str, seed: int, **kwargs: Any) -> tuple[ImuLog, GroundTruth]:
    return simulate(scenario, rate_hz=RATE_HZ, errors=SensorErrors.paper(), seed=seed, **kwargs)


def uncompensated(calib: Calibration) -> Calibration:
    """``calib`` without bias compensation and levelling: our reading of the paper's baselines.

    Gyro bias 0, initial attitude level, gravity the nominal 9.80665 m/s^2 (so the accelerometer's
    bias and the mounting tilt stay in the signal); the noise statistics are kept.
    """
    return replace(
        calib,
        gyro_bias_b_radps=np.zeros(3),
        euler0_rad=np.zeros(3),
        gravity_mps2=STANDARD_GRAVITY_MPS2,
    )


def _eval(traj: Trajectory, truth: GroundTruth) -> EvaluationReport:
    return evaluate(traj, truth, horizons_s=())


def _pos_metrics(out: Metrics, prefix: str, ev: EvaluationReport) -> None:
    for i, ax in enumerate(("x", "y")):
        acc = ev.accuracy_pct[i]
        out[f"{prefix}.final_{ax}"] = ev.final_displacement_m[i]
        out[f"{prefix}.rmse_{ax}"] = ev.pos_rmse_m[i]
        out[f"{prefix}.acc_{ax}"] = math.nan if acc is None else acc
    err = np.subtract(ev.final_displacement_m[:2], ev.true_displacement_m[:2])
    out[f"{prefix}.end_error_xy"] = float(np.hypot(err[0], err[1]))


def _run_static(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
    log, truth = _simulate("paper-static", seed)
    traj = navigate(log, "kf-zvc", settings)
    n0 = log.t_s.size - traj.t_s.size
    rate, acc_w = compensated_signals(log, traj)
    acc_w[:, 2] += traj.calibration.gravity_mps2 if traj.calibration is not None else 0.0
    signals = {
        "raw_gyro": log.gyro_b_radps[n0:],
        "comp_gyro": rate,
        "raw_accel": log.accel_b_mps2[n0:],
        "comp_accel": acc_w,
    }
    out: Metrics = {"static.stationary_fraction": float(np.mean(traj.stationary))}
    for name, sig in signals.items():
        for i, ax in enumerate(_AXES):
            out[f"static.{name}.min_{ax}"] = float(np.min(sig[:, i]))
            out[f"static.{name}.max_{ax}"] = float(np.max(sig[:, i]))
    return out, Run(log, truth, {"kf-zvc": traj})


def _roll_trajs(log: ImuLog, settings: NavSettings) -> dict[str, Trajectory]:
    kf = navigate(log, "kf", settings)
    assert kf.calibration is not None
    return {
        "kf": kf,
        "kf-zvc": navigate(log, "kf-zvc", settings),
        "kf (no bias compensation)": navigate(log, "kf", settings, calibration=uncompensated(kf.calibration)),
    }


def _run_roll(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
    log, truth = _simulate("paper-roll", seed, roll_deg=paper("roll.angle_deg"))
    trajs = _roll_trajs(log, settings)
    out: Metrics = {}
    ia, ib = int(paper("roll.iteration_a")), int(paper("roll.iteration_b"))
    for name, traj in trajs.items():
        ev = _eval(traj, truth)
        assert ev.final_att_err_deg is not None  # the simulator gives attitude
        out[f"roll.{name}.final_error_deg"] = abs(ev.final_att_err_deg[0])
        out[f"roll.{name}.final_deg"] = float(np.degrees(traj.euler_rad[-1, 0]))
        out[f"roll.{name}.at_a_deg"] = float(np.degrees(traj.euler_rad[ia, 0]))
        out[f"roll.{name}.at_b_deg"] = float(np.degrees(traj.euler_rad[ib, 0]))
    return out, Run(log, truth, trajs)


def _grid_settings(settings: NavSettings, exponent: float, k: float) -> NavSettings:
    beta = paper("table1.beta_base") ** exponent
    return replace(settings, accel_kf=replace(settings.accel_kf, beta=beta, r_factor=k))


def _run_translation(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
    log, truth = _simulate("paper-translation", seed)
    lpf = navigate(log, "lpf", settings)
    assert lpf.calibration is not None
    held = replace(settings, gyro_kf=replace(settings.gyro_kf, tilt_source="hold"))
    trajs = {
        "raw": navigate(log, "raw", settings),
        "lpf": lpf,
        "lpf (no calibration)": navigate(log, "lpf", settings, calibration=uncompensated(lpf.calibration)),
        "kf": navigate(log, "kf", settings),
        "kf-zvc": navigate(log, "kf-zvc", settings),
        "kf-zvc (tilt held)": navigate(log, "kf-zvc", held),
    }
    out: Metrics = {"translation.samples": float(len(log)), "translation.rate_hz": log.rate_hz}
    for name, traj in trajs.items():
        _pos_metrics(out, f"translation.{name}", _eval(traj, truth))
    for r, (_label, exponent, k) in enumerate(TABLE1_GRID, start=1):
        traj = navigate(log, "kf-zvc", _grid_settings(settings, exponent, k))
        _pos_metrics(out, f"table1.r{r}", _eval(traj, truth))
    return out, Run(log, truth, trajs)


def _run_roll_and_back(seed: int, settings: NavSettings) -> Run:
    log, truth = _simulate("roll", seed, roll_deg=paper("roll.angle_deg"), and_back=True)
    return Run(log, truth, _roll_trajs(log, settings))


# --------------------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Stats:
    """Per-seed values of every metric, and the representative seed's."""

    values: Mapping[str, FloatArray]
    single: Mapping[str, float]

    def mean(self, key: str) -> float:
        return float(np.nanmean(self.values[key]))

    def std(self, key: str) -> float:
        return float(np.nanstd(self.values[key]))

    def frac(self, key: str, pred: Callable[[FloatArray], np.ndarray]) -> float:
        return float(np.mean(pred(self.values[key])))

    def ms(self, key: str, fmt: str = ".4f") -> str:
        """``mean ± std`` of ``key``."""
        return f"{self.mean(key):{fmt}} ± {self.std(key):{fmt}}"

    def one(self, key: str, fmt: str = ".4f") -> str:
        return f"{self.single[key]:{fmt}}"


def _collect(per_seed: Sequence[Metrics], single: Metrics) -> _Stats:
    keys = per_seed[0].keys()
    return _Stats({k: np.array([m[k] for m in per_seed], dtype=np.float64) for k in keys}, dict(single))


def _progress(done: int, total: int, enabled: bool, width: int = 30) -> None:
    if not enabled:
        return
    filled = round(width * done / total)
    sys.stderr.write(f"\rreproduce [{'#' * filled}{'.' * (width - filled)}] {done}/{total} seeds")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _seed_tuple(seeds: int | Iterable[int]) -> tuple[int, ...]:
    if isinstance(seeds, bool):
        raise ValueError(f"seeds must be a count or a sequence of ints, got {seeds!r}")
    if isinstance(seeds, int):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1, got {seeds}")
        return tuple(range(seeds))
    out = tuple(int(s) for s in seeds)
    if not out or len(set(out)) != len(out):
        raise ValueError(f"seeds must be a non-empty sequence of distinct ints, got {seeds!r}")
    return out


# --------------------------------------------------------------------------------------------------
# a tiny document model rendered to both markdown and HTML
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _H:
    level: int
    text: str


@dataclass(frozen=True)
class _P:
    text: str


@dataclass(frozen=True)
class _Ul:
    items: tuple[str, ...]


@dataclass(frozen=True)
class _Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class _Img:
    path: Path
    caption: str


_Block = _H | _P | _Ul | _Table | _Img

_STYLE = (
    "body{font-family:sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;line-height:1.45}"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
    "th,td{border:1px solid #bbb;padding:3px 7px;text-align:right}"
    "th{background:#eee}td:first-child,th:first-child{text-align:left}"
    "code{background:#f3f3f3;padding:0 3px}img{max-width:100%}figcaption{font-style:italic}"
)


@dataclass
class _Doc:
    """A list of blocks rendered to markdown and to the same content as standalone HTML."""

    blocks: list[_Block] = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        self.blocks.append(_H(level, text))

    def p(self, text: str) -> None:
        self.blocks.append(_P(text))

    def ul(self, items: Sequence[str]) -> None:
        self.blocks.append(_Ul(tuple(items)))

    def table(self, header: Sequence[str], rows: Sequence[Sequence[str]]) -> None:
        self.blocks.append(_Table(tuple(header), tuple(tuple(r) for r in rows)))

    def img(self, path: Path, caption: str) -> None:
        self.blocks.append(_Img(path, caption))

    def markdown(self) -> str:
        out: list[str] = []
        for b in self.blocks:
            if isinstance(b, _H):
                out.append(f"{'#' * b.level} {b.text}")
            elif isinstance(b, _P):
                out.append(b.text)
            elif isinstance(b, _Ul):
                out.append("\n".join(f"- {item}" for item in b.items))
            elif isinstance(b, _Table):
                lines = ["| " + " | ".join(b.header) + " |", "|" + "---|" * len(b.header)]
                lines += ["| " + " | ".join(r) + " |" for r in b.rows]
                out.append("\n".join(lines))
            else:
                out.append(f"![{b.caption}]({b.path.name})\n\n*{b.caption}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        body: list[str] = []
        for b in self.blocks:
            if isinstance(b, _H):
                body.append(f"<h{b.level}>{_inline(b.text)}</h{b.level}>")
            elif isinstance(b, _P):
                body.append(f"<p>{_inline(b.text)}</p>")
            elif isinstance(b, _Ul):
                body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
            elif isinstance(b, _Table):
                head = "".join(f"<th>{_inline(x)}</th>" for x in b.header)
                trs = "".join("<tr>" + "".join(f"<td>{_inline(x)}</td>" for x in r) + "</tr>" for r in b.rows)
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{trs}</tbody></table>")
            else:
                b64 = base64.b64encode(b.path.read_bytes()).decode("ascii")
                body.append(
                    f'<figure><img alt="{html.escape(b.caption)}" src="data:image/png;base64,{b64}">'
                    f"<figcaption>{_inline(b.caption)}</figcaption></figure>"
                )
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body)
            + "\n</body></html>\n"
        )


def _inline(text: str) -> str:
    """Markdown inline ``code`` and **bold** to HTML (after escaping)."""
    out = html.escape(text, quote=False)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)


# --------------------------------------------------------------------------------------------------
# the report
# --------------------------------------------------------------------------------------------------


def _f(x: float, fmt: str = ".4f") -> str:
    return "n/a" if not math.isfinite(x) else f"{x:{fmt}}"


def _yes(met: bool) -> str:
    return "**met**" if met else "**not met**"


def _end_error_ratio(st: _Stats, lpf: str) -> float:
    return st.mean(f"translation.{lpf}.end_error_xy") / st.mean("translation.kf-zvc.end_error_xy")


def _paper_lpf_end_error_m() -> float:
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    return math.hypot(paper("translation.lpf_x_m") - tx, paper("translation.lpf_y_m") - ty)


def _paper_end_error_ratio() -> float:
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    lpf = math.hypot(paper("translation.lpf_x_m") - tx, paper("translation.lpf_y_m") - ty)
    kf = math.hypot(paper("translation.kf_x_m") - tx, paper("translation.kf_y_m") - ty)
    return lpf / kf


def _targets(st: _Stats) -> tuple[Target, ...]:
    def ge(name: str, ours: float, bound: float) -> Target:
        return Target(name, ours, bound, ">=", bool(ours >= bound))

    acc_x, acc_y = st.mean("translation.kf-zvc.acc_x"), st.mean("translation.kf-zvc.acc_y")
    roll = st.mean("roll.kf-zvc.final_error_deg")
    roll_bound = paper("roll.kfzvc_final_error_deg")
    return (
        ge("translation kf-zvc accuracy X (%) >= paper", acc_x, paper("translation.kf_acc_x_pct")),
        ge("translation kf-zvc accuracy Y (%) >= paper", acc_y, paper("translation.kf_acc_y_pct")),
        ge("translation kf-zvc accuracy X (%) >= 99.5 (aim)", acc_x, 99.5),
        ge("translation kf-zvc accuracy Y (%) >= 99.5 (aim)", acc_y, 99.5),
        Target("roll kf-zvc final error (deg) < paper", roll, roll_bound, "<", bool(roll < roll_bound)),
        ge("LPF far worse than KF: end-error ratio lpf / kf-zvc >= 10", _end_error_ratio(st, "lpf"), 10.0),
        ge(
            "... the same with `lpf (no calibration)` (our reading of the paper's LPF)",
            _end_error_ratio(st, "lpf (no calibration)"),
            10.0,
        ),
    )


@dataclass(frozen=True)
class _Ctx:
    """What every report section needs."""

    st: _Stats
    seeds: tuple[int, ...]
    figure_seed: int
    settings: NavSettings
    figures: Mapping[str, Path]
    targets: tuple[Target, ...]
    elapsed_s: float

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def seed_txt(self) -> str:
        s = self.seeds
        if s == tuple(range(s[0], s[0] + len(s))):
            return f"{s[0]}..{s[-1]}"
        return ", ".join(map(str, s))

    def row(self, label: str, paper_txt: str, key: str, fmt: str = ".4f") -> list[str]:
        """A table row: label, the paper's number, ours mean ± std, ours at the figure seed."""
        return [label, paper_txt, self.st.ms(key, fmt), self.st.one(key, fmt)]


def _kf_rate_radps() -> float:
    """The rate error the paper's KF roll drift implies (rad over samples at rest), rad/s."""
    return paper("roll.kf_at_b_rad") / (paper("roll.iteration_b") * paper("translation.dt_s"))


def _lpf_offsets_mps2() -> tuple[float, float, float]:
    """T and the constant accelerations that give the paper's LPF finals in T: 2 d / T^2."""
    T = paper("translation.samples") * paper("translation.dt_s")
    return T, 2 * paper("translation.lpf_x_m") / T**2, 2 * paper("translation.lpf_y_m") / T**2


def _section_intro(d: _Doc, c: _Ctx) -> None:
    from imunav import __version__

    errs, s = SensorErrors.paper(), c.settings
    d.h(1, "Reproduction of Lasmadi et al. 2017 on simulated data")
    d.p(
        f"Generated by `imunav.report.reproduce` (imunav {__version__}) in {c.elapsed_s:.1f} s. "
        f'**Monte-Carlo seeds: {c.n} ({c.seed_txt})**; the figures and the "seed {c.figure_seed}" '
        f"columns are the single representative run **seed {c.figure_seed}** (the paper's figures and "
        'numbers are single runs too). "ours" is the mean ± standard deviation over the seeds. Every '
        'number in the "ours" columns is computed by this run; the paper\'s numbers are the constants '
        "of `imunav.report.reproduce.PAPER`."
    )
    scen = "; ".join(
        f"`{name}` ({SCENARIOS[name].description})"
        for name in ("paper-static", "paper-roll", "paper-translation")
    )
    d.p(
        "Sensor: `SensorErrors.paper()` (constant bias + white noise, paper eq. 1-2): gyro bias "
        f"{list(errs.gyro.bias)} rad/s, gyro noise std {list(errs.gyro.noise_std)} rad/s (chosen so "
        "the static ranges match §3.1), accelerometer bias drawn per seed with std "
        f"{list(errs.accel.bias_sigma)} m/s², noise std {list(errs.accel.noise_std)} m/s² (the paper "
        f"gives no accelerometer levels). Rate {RATE_HZ:g} Hz. Scenarios: {scen}. Method settings: "
        f"`NavSettings()` unless given; accelerometer filter Q = β = {s.accel_kf.beta:g}, "
        f"R = {s.accel_kf.r_factor:g}·cov(a_i); gyro filter tilt measurement `{s.gyro_kf.tilt_source}`; "
        f"LPF order-{s.lpf.order} Butterworth at {s.lpf.cutoff_hz:g} Hz."
    )
    d.h(2, "Done-when targets")
    d.table(
        ["target", "ours (mean over seeds)", "bound", "result"],
        [[t.name, _f(t.ours, ".3f"), f"{t.relation} {t.bound:g}", _yes(t.met)] for t in c.targets],
    )
    st = c.st
    acc_x = st.frac("translation.kf-zvc.acc_x", lambda v: v >= paper("translation.kf_acc_x_pct"))
    acc_y = st.frac("translation.kf-zvc.acc_y", lambda v: v >= paper("translation.kf_acc_y_pct"))
    roll_ok = st.frac("roll.kf-zvc.final_error_deg", lambda v: v < paper("roll.kfzvc_final_error_deg"))
    d.p(
        f"Per seed: kf-zvc reaches the paper's X accuracy in {100 * acc_x:.0f} % and its Y accuracy in "
        f"{100 * acc_y:.0f} % of the seeds; the roll error is below the paper's in {100 * roll_ok:.0f} %. "
        f"The paper's own LPF / KF end-error ratio is {_paper_end_error_ratio():.0f}."
    )


def _section_static(d: _Doc, c: _Ctx) -> None:
    st = c.st
    d.h(2, "§3.1 Static test")
    d.p(
        "Signal amplitude (minimum / maximum over the run) per axis, before and after filtering and "
        "compensation (kf-zvc: calibrated bias removed, ZVC where Alg. 1 detects rest). The compensated "
        "accelerometer is the world-frame acceleration with g added back on Z, as in the paper's "
        f"Fig. 4 (b). Alg. 1 flagged {100 * st.mean('static.stationary_fraction'):.1f} % of the samples "
        "as stationary (mean over seeds)."
    )

    def both(key: str) -> tuple[str, str]:
        lo, hi = key.format(m="min"), key.format(m="max")
        return f"{st.ms(lo)} / {st.ms(hi)}", f"{st.one(lo)} / {st.one(hi)}"

    rows = []
    for ax in _AXES:
        pmin, pmax = paper(f"static.gyro_min_{ax}_radps"), paper(f"static.gyro_max_{ax}_radps")
        rows.append(
            [
                f"raw gyro {ax.upper()} (rad/s)",
                f"{pmin:.4f} / {pmax:.4f}",
                *both(f"static.raw_gyro.{{m}}_{ax}"),
            ]
        )
    p0 = paper("static.gyro_compensated_radps")
    for ax in _AXES:
        rows.append(
            [
                f"compensated gyro {ax.upper()} (rad/s)",
                f"{p0:.4f} / {p0:.4f}",
                *both(f"static.comp_gyro.{{m}}_{ax}"),
            ]
        )
    for ax in _AXES:
        rows.append(
            [f"raw accel {ax.upper()} (m/s²)", "not given (Fig. 4 a)", *both(f"static.raw_accel.{{m}}_{ax}")]
        )
    for ax in _AXES:
        pa = paper("static.accel_compensated_z_mps2" if ax == "z" else "static.accel_compensated_xy_mps2")
        rows.append(
            [
                f"compensated accel {ax.upper()} (m/s²)",
                f"{pa:.3f} / {pa:.3f}",
                *both(f"static.comp_accel.{{m}}_{ax}"),
            ]
        )
    d.table(
        ["quantity (min / max)", "paper", f"ours (mean ± std, {c.n} seeds)", f"seed {c.figure_seed}"], rows
    )
    d.img(
        c.figures["fig3"],
        f"Fig. 3 - static gyroscope signal, (a) raw, (b) compensated (seed {c.figure_seed})",
    )
    d.img(
        c.figures["fig4"],
        f"Fig. 4 - static accelerometer signal, (a) raw, (b) compensated (seed {c.figure_seed})",
    )


def _section_roll(d: _Doc, c: _Ctx) -> None:
    roll = paper("roll.angle_deg")
    ia, ib = int(paper("roll.iteration_a")), int(paper("roll.iteration_b"))
    d.h(2, f"§3.2 Roll test ({roll:g}°)")
    d.p(
        "Final roll error |estimate - truth| at the last sample, and the roll estimate at the two "
        f"iterations the paper quotes ({ia}, {ib}; in our scenario both lie in the rest before the "
        "rotation, where the truth is 0). **KF** = per-axis gyro filters without ZVC, calibrated bias "
        "removed (the package's `kf`); **kf (no bias compensation)** = the same with zero gyro bias, our "
        "reading of the paper's uncompensated KF; **KF-ZVC** = the full method."
    )
    nb = "kf (no bias compensation)"
    rows = [
        c.row(
            "final roll error, KF (deg)", f"{paper('roll.kf_final_error_deg'):.4f}", "roll.kf.final_error_deg"
        ),
        c.row(f"final roll error, {nb} (deg)", "—", f"roll.{nb}.final_error_deg"),
        c.row(
            "final roll error, KF-ZVC (deg)",
            f"{paper('roll.kfzvc_final_error_deg'):.4f}",
            "roll.kf-zvc.final_error_deg",
        ),
        c.row(
            "final roll, KF-ZVC (deg)",
            f"{math.degrees(paper('roll.kfzvc_final_rad')):.4f}",
            "roll.kf-zvc.final_deg",
        ),
    ]
    bad_units = []
    for ab, it in (("a", ia), ("b", ib)):
        for label, pk, ok in (("KF", "kf", "kf"), ("KF-ZVC", "kfzvc", "kf-zvc")):
            rad, deg = paper(f"roll.{pk}_at_{ab}_rad"), paper(f"roll.{pk}_at_{ab}_deg")
            rows.append(
                c.row(
                    f"roll at iteration {it}, {label} (deg)",
                    f"{deg:.4f} ({rad:.5f} rad)",
                    f"roll.{ok}.at_{ab}_deg",
                )
            )
            if not math.isclose(math.degrees(rad), deg, rel_tol=0.01):
                bad_units.append(f"{label} at {it}: {rad} rad is {math.degrees(rad):.4f}°, printed {deg}°")
    d.table(["quantity", "paper", f"ours (mean ± std, {c.n} seeds)", f"seed {c.figure_seed}"], rows)
    units = (
        "they disagree for " + "; ".join(bad_units) + " (a factor 10: the rad and degree values cannot both "
        "be right; the table shows the printed degrees)."
        if bad_units
        else "they agree."
    )
    rate = _kf_rate_radps()
    d.p(
        f"The paper gives these angles in rad and in degrees; checked against each other, {units} "
        f"Its KF drifts by {paper('roll.kf_at_b_rad')} rad in {ib} samples at rest: a rate error of about "
        f"{rate:.4f} rad/s, {rate / paper('static.gyro_max_x_radps'):.1f} times the largest X reading of "
        "its own static test, so the paper's roll-test sensor (or its KF) had a much larger uncompensated "
        "rate error than §3.1 shows. Our simulated sensor has the §3.1 levels, hence our much smaller KF "
        "error. Our roll at rest is off by the levelling error (the accelerometer bias over g: "
        f"{math.degrees(SensorErrors.paper().accel.bias_sigma[1] / STANDARD_GRAVITY_MPS2):.2f}° std), "
        "which no method here can observe."
    )
    d.img(
        c.figures["fig5"],
        "Fig. 5 - roll test gyro signal and roll estimate, KF (dotted) vs KF-ZVC (solid), inset: roll error; "
        f"(a, b) the `roll` scenario rolled {roll:g}° and back, (c, d) `paper-roll`, {roll:g}° "
        f"(seed {c.figure_seed})",
    )


def _paper_acc(est_key: str, true_key: str) -> str:
    a = paper_accuracy_pct(paper(est_key), paper(true_key))
    return "—" if a is None else f"{a:.2f}"


def _section_translation(d: _Doc, c: _Ctx) -> None:
    st = c.st
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    d.h(2, "§3.3 Translation test")
    d.p(
        f"{int(st.mean('translation.samples'))} samples at {st.mean('translation.rate_hz'):.0f} Hz "
        f"(paper: {int(paper('translation.samples'))} at {1 / paper('translation.dt_s'):.0f} Hz), "
        f"(0, 0) → ({tx:g}, {ty:g}) m. Final position (last minus first position per world axis) and the "
        "paper's accuracy `100·(1 - |final - true| / |true|)` (`imunav.evaluate.paper_accuracy_pct`; the "
        "paper's accuracy columns are recomputed the same way from its finals)."
    )
    paper_cells = {
        "lpf": ("translation.lpf_x_m", "translation.lpf_y_m"),
        "kf-zvc": ("translation.kf_x_m", "translation.kf_y_m"),
    }
    rows = []
    for v in TRANSLATION_VARIANTS:
        pre = f"translation.{v}"
        if v in paper_cells:
            kx, ky = paper_cells[v]
            px, py = f"{paper(kx):.4f}", f"{paper(ky):.4f}"
            pax, pay = _paper_acc(kx, "translation.true_x_m"), _paper_acc(ky, "translation.true_y_m")
        else:
            px = py = pax = pay = "—"
        rows.append(
            [
                f"`{v}`",
                px,
                st.ms(f"{pre}.final_x"),
                py,
                st.ms(f"{pre}.final_y"),
                pax,
                st.ms(f"{pre}.acc_x", ".2f"),
                pay,
                st.ms(f"{pre}.acc_y", ".2f"),
                f"{st.one(f'{pre}.final_x')} / {st.one(f'{pre}.final_y')}",
            ]
        )
    d.table(
        [
            "method",
            "paper X (m)",
            "ours X (m)",
            "paper Y (m)",
            "ours Y (m)",
            "paper acc. X (%)",
            "ours acc. X (%)",
            "paper acc. Y (%)",
            "ours acc. Y (%)",
            f"seed {c.figure_seed} X / Y (m)",
        ],
        rows,
    )
    same = max(
        float(
            np.max(np.abs(st.values[f"translation.kf.final_{a}"] - st.values[f"translation.raw.final_{a}"]))
        )
        for a in ("x", "y")
    )
    d.p(
        "Rows: `lpf` is the paper's LPF baseline as the package runs it (calibrated: gyro bias removed, "
        "levelled, gravity from the static mean, then a Butterworth low-pass); `lpf (no calibration)` is "
        "our reading of the paper's LPF: the same low-pass with gravity removed as the nominal "
        f"{STANDARD_GRAVITY_MPS2} m/s², no levelling and no bias removal; `kf` is the filters without ZVC "
        f"(without measurements they only predict: `kf` and `raw` differ by at most {same:.1e} m); "
        '`kf-zvc` is the paper\'s "KF" with compensation; `kf-zvc (tilt held)` is a diagnostic variant '
        "(the gyro filter holds roll and pitch at rest instead of measuring them from the gravity "
        "direction; see the differences below)."
    )
    T, ax_off, ay_off = _lpf_offsets_mps2()
    g = STANDARD_GRAVITY_MPS2
    tilt_x, tilt_y = math.degrees(math.asin(ax_off / g)), math.degrees(math.asin(ay_off / g))
    d.p(
        f"**What the paper's LPF numbers imply.** Over T = {int(paper('translation.samples'))} x "
        f"{paper('translation.dt_s')} s = {T:.2f} s a constant acceleration offset a moves the end by "
        f"0.5·a·T²; the paper's LPF finals need a ≈ 2·{paper('translation.lpf_x_m')}/{T:.2f}² = "
        f"{ax_off:.2f} m/s² on X and 2·{paper('translation.lpf_y_m')}/{T:.2f}² = {ay_off:.2f} m/s² on Y "
        f"(ignoring the true {tx:g} / {ty:g} m): gravity leaking through an unlevelled tilt of about "
        f"{tilt_x:.1f}° / {tilt_y:.1f}°, or an uncompensated accelerometer bias that large. Our simulated "
        f"sensor is level with accelerometer biases of std {SensorErrors.paper().accel.bias_sigma[0]:g} "
        "m/s², so even the uncalibrated LPF stays far below that."
    )
    d.img(
        c.figures["fig6"],
        "Fig. 6 - (a, b) acceleration X / Y raw (dotted) vs filtered and compensated (solid), (c) position "
        f"per axis LPF vs KF, (d) XY path of the KF vs the reference (seed {c.figure_seed})",
    )


def _section_table1(d: _Doc, c: _Ctx) -> None:
    st = c.st
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    d.h(2, "Table 1 regenerated (kf-zvc on the translation test)")
    d.p(
        f"Q = β, R = k·cov(a_i) ({int(paper('translation.cov_samples'))}-sample static covariance in the "
        f"paper; ours from the automatically found static period). True X / Y = {tx:g} / {ty:g} m. "
        f"Paper: its single run; ours: mean ± std over {c.n} seeds. Our RMSE is that of the position "
        "error per world axis against the simulator's true trajectory over the whole run "
        "(`evaluate(...).pos_rmse_m`, origin and yaw aligned at the first sample)."
    )
    rows = []
    for r, (qlabel, _e, k) in enumerate(TABLE1_GRID, start=1):
        pre = f"table1.r{r}"
        cells = [qlabel, f"{k:g}·cov(a_i)"]
        for name, pfmt, ofmt in (
            ("final_x", ".4f", ".4f"),
            ("final_y", ".4f", ".4f"),
            ("rmse_x", ".4g", ".4f"),
            ("rmse_y", ".4g", ".4f"),
            ("acc_x", ".2f", ".2f"),
            ("acc_y", ".2f", ".2f"),
        ):
            unit = "pct" if name.startswith("acc") else "m"
            cells += [f"{paper(f'{pre}.{name}_{unit}'):{pfmt}}", st.ms(f"{pre}.{name}", ofmt)]
        rows.append(cells)
    head = ["Q = β", "R"]
    for what in ("X (m)", "Y (m)", "RMSE X (m)", "RMSE Y (m)", "acc. X (%)", "acc. Y (%)"):
        head += [f"paper {what}", f"ours {what}"]
    d.table(head, rows)
    r_all = range(1, len(TABLE1_GRID) + 1)
    span_x = np.ptp([st.mean(f"table1.r{r}.final_x") for r in r_all])
    span_y = np.ptp([st.mean(f"table1.r{r}.final_y") for r in r_all])
    span_p = np.ptp([paper(f"table1.r{r}.final_x_m") for r in r_all])
    d.p(
        f"**The grid barely matters in our filter**: over the six rows our mean final X spans "
        f"{span_x:.2e} m and Y {span_y:.2e} m (the paper's X spans {span_p:.2f} m). In our reading of "
        "eq. (8)-(11) the accelerometer filter has a measurement (held position, zero velocity) only "
        "while Alg. 1 says the body is at rest; during the motion it only predicts, so Q and R change "
        "nothing there, and the offline linear detrending afterwards removes what they change at rest. "
        "The paper does not say what its filter measures during the motion; its strong dependence on Q "
        "and R suggests it filtered the acceleration signal itself (R = cov(a_i) is an acceleration "
        "variance), which we cannot reconstruct from the text."
    )
    d.p(
        "**RMSE.** The paper's RMSE values (e.g. 0.0014 m for a run ending 0.04 m off) are far too small "
        "to be the RMSE of a 2 m trajectory against its truth over the whole run, and the paper does not "
        "define them (perhaps an RMSE of a filter residual or of the signal against its filtered "
        "version). Ours is defined above; the two columns are not comparable."
    )
    chk, mismatch = [], []
    for r in r_all:
        cells = [f"row {r}"]
        for ax, true in (("x", tx), ("y", ty)):
            printed = paper(f"table1.r{r}.acc_{ax}_pct")
            again = paper_accuracy_pct(paper(f"table1.r{r}.final_{ax}_m"), true)
            again_f = math.nan if again is None else again
            cells += [f"{printed:.2f}", f"{again_f:.3f}"]
            if not abs(again_f - printed) <= 0.01:
                mismatch.append(
                    f"row {r} {ax.upper()}: printed {printed:.2f} %, its final gives {again_f:.2f} %"
                )
        chk.append(cells)
    d.p("The paper's accuracy columns recomputed from its own final positions with the same formula:")
    d.table(["Table 1", "printed acc. X (%)", "recomputed X", "printed acc. Y (%)", "recomputed Y"], chk)
    tail = ", except " + "; ".join(mismatch) + " (a typo in the paper)." if mismatch else "."
    d.p("All printed accuracies agree with the formula to rounding" + tail)


def _section_differences(d: _Doc, c: _Ctx) -> None:
    st = c.st
    nc = "translation.lpf (no calibration)"
    held = "translation.kf-zvc (tilt held)"
    _T, ax_off, _ay = _lpf_offsets_mps2()
    d.h(2, "Where our result differs from the paper's, and why")
    d.ul(
        [
            'The paper\'s data are not public: every "ours" number comes from simulated logs with the '
            "paper's static gyro levels (§3.1) and typical MEMS accelerometer levels. The paper's numbers "
            f"are single runs (its figures too); ours are means over {c.n} seeds with the seed-"
            f"{c.figure_seed} run beside them.",
            f"**LPF.** The paper's LPF ends at {paper('translation.lpf_x_m')} / "
            f"{paper('translation.lpf_y_m')} m; our calibrated `lpf` ends at "
            f"{st.mean('translation.lpf.final_x'):.3f} / {st.mean('translation.lpf.final_y'):.3f} m, "
            "because it removes the bias and levels from the static period before filtering. Our "
            "uncalibrated reading (`lpf (no calibration)`) ends on average "
            f"{st.mean(nc + '.end_error_xy'):.2f} m (std {st.std(nc + '.end_error_xy'):.2f} m) from the "
            "goal, "
            f"against {st.mean('translation.kf-zvc.end_error_xy'):.3f} m for kf-zvc: far worse, but nowhere "
            f"near the paper's {_paper_lpf_end_error_m():.1f} m, which needs the "
            f"≈ {ax_off:.1f} m/s² offset computed above, which our level sensor model does not have.",
            f"**Roll KF.** The paper's KF error ({paper('roll.kf_final_error_deg')}°) needs a rate error "
            f"of about {_kf_rate_radps():.4f} rad/s that its own static test does not show; our `kf` "
            "removes the calibrated bias, and even without bias compensation our §3.1-level bias only "
            f"gives {st.mean('roll.kf (no bias compensation).final_error_deg'):.2f}°.",
            f"**Roll KF-ZVC.** Our error ({st.mean('roll.kf-zvc.final_error_deg'):.3f}°) is far below the "
            f"paper's {paper('roll.kfzvc_final_error_deg')}°: the simulated sensor has no scale-factor "
            "error, misalignment or bias drift, and the gravity direction re-measures roll at rest after "
            "the turn.",
            f"**Translation KF-ZVC.** Ours: {st.mean('translation.kf-zvc.acc_x'):.2f} % / "
            f"{st.mean('translation.kf-zvc.acc_y'):.2f} % vs the paper's "
            f"{paper('translation.kf_acc_x_pct')} % / {paper('translation.kf_acc_y_pct')} %. Our mean "
            f"finals overshoot ({st.mean('translation.kf-zvc.final_x'):.4f} / "
            f"{st.mean('translation.kf-zvc.final_y'):.4f} m). With the tilt held at rest instead of "
            "measured from the centred window mean of the specific force the overshoot disappears "
            f"({st.mean(held + '.final_x'):.4f} / {st.mean(held + '.final_y'):.4f} m, "
            f"{st.mean(held + '.acc_x'):.2f} % / {st.mean(held + '.acc_y'):.2f} %): near a motion's start "
            "and end the centred window already holds horizontal acceleration, which the gyro filter "
            "takes for tilt (the same happens on noise-free data).",
            "**Table 1.** The paper's strong dependence on Q and R is not reproduced (see above); our "
            "final positions are the same for all six rows to within the spread printed there.",
            "**RMSE.** Not comparable (the paper's definition is unclear; see Table 1).",
        ]
    )
    tx, ty = paper("translation.true_x_m"), paper("translation.true_y_m")
    chk_x = paper_accuracy_pct(paper("translation.kf_x_m"), tx)
    chk_y = paper_accuracy_pct(paper("translation.kf_y_m"), ty)
    d.h(2, "How the numbers are computed")
    d.ul(
        [
            "final X / Y: last minus first position of the navigated trajectory, world frame "
            "(`evaluate(...).final_displacement_m`);",
            "accuracy: `imunav.evaluate.paper_accuracy_pct(final, true)` = 100·(1 - |final - true| / "
            "|true|) with the simulator's true displacement (check on the paper's own numbers: "
            f"{paper('translation.kf_x_m')} for {tx:g} m gives {_f(chk_x or math.nan, '.3f')} %, "
            f"{paper('translation.kf_y_m')} for {ty:g} m gives {_f(chk_y or math.nan, '.3f')} %);",
            "RMSE: root mean square of the position error per world axis over every sample of the run;",
            "roll error: |error about world X| at the last sample (`evaluate(...).final_att_err_deg[0]`);",
            "LPF / KF comparison: ratio of the mean horizontal end-point errors |(final - true)_XY|;",
            f"seeds: `simulate(scenario, rate_hz={RATE_HZ:g}, errors=SensorErrors.paper(), seed=s)` for "
            f"s in {c.seed_txt}; the same seed for all three tests.",
        ]
    )


def _write_report(out: Path, c: _Ctx) -> tuple[Path, Path]:
    d = _Doc()
    for section in (
        _section_intro,
        _section_static,
        _section_roll,
        _section_translation,
        _section_table1,
        _section_differences,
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
    seed_list = _seed_tuple(seeds)
    s = settings or NavSettings()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    per_seed: list[Metrics] = []
    runs: dict[str, Run] = {}
    single: Metrics = {}
    extra = 0 if figure_seed in seed_list else 1
    total = len(seed_list) + extra
    _progress(0, total, progress)
    for i, seed in enumerate((*seed_list, figure_seed) if extra else seed_list):
        m_static, r_static = _run_static(seed, s)
        m_roll, r_roll = _run_roll(seed, s)
        m_tr, r_tr = _run_translation(seed, s)
        metrics = {**m_static, **m_roll, **m_tr}
        if i < len(seed_list):
            per_seed.append(metrics)
        if seed == figure_seed:
            single = metrics
            runs = {"static": r_static, "roll": r_roll, "translation": r_tr}
        _progress(i + 1, total, progress)
    st = _collect(per_seed, single)

    figures = {
        "fig3": fig3_static_gyro(runs["static"], out / "fig3_static_gyro.png"),
        "fig4": fig4_static_accel(runs["static"], out / "fig4_static_accel.png"),
        "fig5": fig5_roll(_run_roll_and_back(figure_seed, s), runs["roll"], out / "fig5_roll.png"),
        "fig6": fig6_translation(
            runs["translation"], out / "fig6_translation.png", lpf_labels=("lpf", "lpf (no calibration)")
        ),
    }
    targets = _targets(st)
    ctx = _Ctx(st, seed_list, figure_seed, s, figures, targets, time.perf_counter() - t0)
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
