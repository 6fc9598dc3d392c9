"""The Monte-Carlo runners of the reproduction: one seed of each paper test, and their statistics.

Each ``run_*`` simulates one of the paper's tests (§3.1 static, §3.2 roll, §3.3 translation with
Table 1's grid) for one seed with the paper's sensor levels (:meth:`SensorErrors.paper`), navigates
it with the variants the report compares, and returns flat metrics keyed
``experiment.variant.metric`` plus the run (for the figures). :func:`collect` stacks the seeds;
:func:`done_when_targets` states the targets on the means.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from imunav.evaluate import EvaluationReport, evaluate
from imunav.frames import STANDARD_GRAVITY_MPS2
from imunav.pipeline import NavSettings, navigate
from imunav.records import Calibration, FloatArray, GroundTruth, ImuLog, Trajectory
from imunav.report.paper_figures import Run
from imunav.report.paper_values import paper
from imunav.report.plots import compensated_signals
from imunav.sim import SensorErrors, simulate

RATE_HZ = 100.0  # paper §3.3: "713 data sampling of 0.01 seconds rate"
DEFAULT_SEEDS = 50
FIGURE_SEED = 0
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class Target:
    """A done-when target: our value, the bound, and whether it is met."""

    name: str
    ours: float
    bound: float
    relation: str  # ">=" or "<"
    met: bool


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


def run_static(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
    log, truth = _simulate("paper-static", seed)
    traj = navigate(log, "kf-zvc", settings, intermediates=True)
    n0 = log.t_s.size - traj.t_s.size
    rate, acc_w = compensated_signals(traj)
    acc_w[:, 2] += traj.calibration.gravity_mps2 if traj.calibration is not None else 0.0
    signals = {
        "raw_gyro": log.gyro_b_radps[n0:],
        "comp_gyro": rate,
        "raw_accel": log.accel_b_mps2[n0:],
        "comp_accel": acc_w,
    }
    out: Metrics = {"static.stationary_fraction": float(np.mean(traj.stationary))}
    for name, sig in signals.items():
        for i, ax in enumerate(AXES):
            out[f"static.{name}.min_{ax}"] = float(np.min(sig[:, i]))
            out[f"static.{name}.max_{ax}"] = float(np.max(sig[:, i]))
    return out, Run(log, truth, {"kf-zvc": traj})


def _roll_trajs(log: ImuLog, settings: NavSettings) -> dict[str, Trajectory]:
    kf = navigate(log, "kf", settings)
    assert kf.calibration is not None
    return {
        "kf": kf,
        "kf-zvc": navigate(log, "kf-zvc", settings, intermediates=True),
        "kf (no bias compensation)": navigate(log, "kf", settings, calibration=uncompensated(kf.calibration)),
    }


def run_roll(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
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


def run_translation(seed: int, settings: NavSettings) -> tuple[Metrics, Run]:
    log, truth = _simulate("paper-translation", seed)
    lpf = navigate(log, "lpf", settings)
    assert lpf.calibration is not None
    held = replace(settings, gyro_kf=replace(settings.gyro_kf, tilt_source="hold"))
    trajs = {
        "raw": navigate(log, "raw", settings),
        "lpf": lpf,
        "lpf (no calibration)": navigate(log, "lpf", settings, calibration=uncompensated(lpf.calibration)),
        "kf": navigate(log, "kf", settings),
        "kf-zvc": navigate(log, "kf-zvc", settings, intermediates=True),
        "kf-zvc (tilt held)": navigate(log, "kf-zvc", held),
    }
    out: Metrics = {"translation.samples": float(len(log)), "translation.rate_hz": log.rate_hz}
    for name, traj in trajs.items():
        _pos_metrics(out, f"translation.{name}", _eval(traj, truth))
    for r, (_label, exponent, k) in enumerate(TABLE1_GRID, start=1):
        traj = navigate(log, "kf-zvc", _grid_settings(settings, exponent, k))
        _pos_metrics(out, f"table1.r{r}", _eval(traj, truth))
    return out, Run(log, truth, trajs)


def run_roll_and_back(seed: int, settings: NavSettings) -> Run:
    log, truth = _simulate("roll", seed, roll_deg=paper("roll.angle_deg"), and_back=True)
    return Run(log, truth, _roll_trajs(log, settings))


# --------------------------------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Stats:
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


def collect(per_seed: Sequence[Metrics], single: Metrics) -> Stats:
    keys = per_seed[0].keys()
    return Stats({k: np.array([m[k] for m in per_seed], dtype=np.float64) for k in keys}, dict(single))


def progress_bar(done: int, total: int, enabled: bool, width: int = 30) -> None:
    if not enabled:
        return
    filled = round(width * done / total)
    sys.stderr.write(f"\rreproduce [{'#' * filled}{'.' * (width - filled)}] {done}/{total} seeds")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def seed_tuple(seeds: int | Iterable[int]) -> tuple[int, ...]:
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


def end_error_ratio(st: Stats, lpf: str) -> float:
    return st.mean(f"translation.{lpf}.end_error_xy") / st.mean("translation.kf-zvc.end_error_xy")


def done_when_targets(st: Stats) -> tuple[Target, ...]:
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
        ge("LPF far worse than KF: end-error ratio lpf / kf-zvc >= 10", end_error_ratio(st, "lpf"), 10.0),
        ge(
            "... the same with `lpf (no calibration)` (our reading of the paper's LPF)",
            end_error_ratio(st, "lpf (no calibration)"),
            10.0,
        ),
    )


def run_seeds(
    seeds: Sequence[int], figure_seed: int, settings: NavSettings, *, progress: bool = True
) -> tuple[Stats, dict[str, Run]]:
    """Run the three tests for every seed (and the figure seed, when not among them).

    Returns the statistics over ``seeds`` (the figure seed's metrics as ``single``) and the figure
    seed's runs keyed ``static``, ``roll``, ``translation``.
    """
    per_seed: list[Metrics] = []
    runs: dict[str, Run] = {}
    single: Metrics = {}
    extra = 0 if figure_seed in seeds else 1
    total = len(seeds) + extra
    progress_bar(0, total, progress)
    for i, seed in enumerate((*seeds, figure_seed) if extra else seeds):
        m_static, r_static = run_static(seed, settings)
        m_roll, r_roll = run_roll(seed, settings)
        m_tr, r_tr = run_translation(seed, settings)
        metrics = {**m_static, **m_roll, **m_tr}
        if i < len(seeds):
            per_seed.append(metrics)
        if seed == figure_seed:
            single = metrics
            runs = {"static": r_static, "roll": r_roll, "translation": r_tr}
        progress_bar(i + 1, total, progress)
    return collect(per_seed, single), runs


__all__ = [
    "AXES",
    "DEFAULT_SEEDS",
    "FIGURE_SEED",
    "RATE_HZ",
    "ROLL_VARIANTS",
    "TABLE1_GRID",
    "TRANSLATION_VARIANTS",
    "Metrics",
    "Stats",
    "Target",
    "collect",
    "done_when_targets",
    "end_error_ratio",
    "progress_bar",
    "run_roll",
    "run_roll_and_back",
    "run_seeds",
    "run_static",
    "run_translation",
    "seed_tuple",
    "uncompensated",
]
