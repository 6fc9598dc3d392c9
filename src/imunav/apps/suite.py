"""The real-data evaluation suite: every recording under ``../shared/data``, every method, one table.

Layout and what is known of each set: ``../shared/data/SOURCES.md``. Each dataset is one function
that yields :class:`SuiteRow` entries (one per method); a missing folder gives a ``skipped`` row
with the reason, and any error in one dataset/method is caught and written in its row
(``failed``), so the suite always finishes and always writes ``eval_real.md`` / ``eval_real.json``.

References used (what "truth" means in each row)
    EuRoC V1_01      Vicon pose of the IMU (``groundtruth_20hz_tum.txt``), attitude and position.
    EuRoC V1_02      native EuRoC state ground truth incl. the true gyro biases (``b_w`` columns).
    PX4 sample.ulg   PX4 EKF2's own ``vehicle_attitude`` (an estimate, not truth) for attitude;
                     the log was on a bench, so the true displacement is ~0 (position "truth" = 0).
    xio walks        loop closure: the walk ends where it started (final displacement 0).
    ANSFL flights    DJI RTK-GNSS log (position; heading/pitch/roll of the drone, not of the IMU).
    robot_loc. bags  wheel odometry (a rough reference, not truth).
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from imunav.apps.suite_table import (
    HORIZONS_S,
    REINIT_HORIZONS_S,
    Status,
    SuiteResult,
    SuiteRow,
    short_error,
    skipped_rows,
    suite_json,
    suite_markdown,
)
from imunav.errors import CalibrationError, ImuNavWarning
from imunav.evaluate import EvaluationReport, evaluate
from imunav.readers import read, read_truth
from imunav.records import GroundTruth, ImuLog, Trajectory
from imunav.report.evaluation import plot_errors
from imunav.settings import NavSettings

METHODS: tuple[str, ...] = ("raw", "lpf", "kf", "kf-zvc", "eskf")

#: End-point errors published by the Gait-Tracking authors (xioTechnologies/Gait-Tracking README), m.
XIO_PUBLISHED_M: dict[str, float] = {"short_walk": 0.082, "long_walk": 0.421}
#: Gaps bridged, announced in the rows' notes (the default, 5 periods, would end these logs early):
#: the long walk's one 7-sample gap, the PX4 sample's six gaps of up to 16 periods.
XIO_MAX_GAP_PERIODS = 10.0
PX4_MAX_GAP_PERIODS = 20.0
#: Approximate walked distance of each xio loop (SOURCES.md), m.
XIO_WALK_M: dict[str, float] = {"short_walk": 25.0, "long_walk": 60.0}
#: EuRoC: documented static period at the start (SOURCES.md: 0-3.5 s), used when the search refuses, s.
EUROC_STATIC_S = 3.0
#: ANSFL flights have no static period: calibrate on the first second, quietness checks off.
ANSFL_STATIC_S = 1.0


# --------------------------------------------------------------------------------------------------
# context shared by the dataset functions
# --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Ctx:
    data_dir: Path
    out_dir: Path
    methods: tuple[str, ...]
    plots: bool


Runner = Callable[[_Ctx], Iterator[SuiteRow]]


def _rel(ctx: _Ctx, path: Path) -> str:
    try:
        return str(path.relative_to(ctx.data_dir))
    except ValueError:
        return str(path)


def _report_metrics(rep: EvaluationReport) -> dict[str, Any]:
    d = rep.as_dict()
    d.pop("alignment_rot")
    d.pop("alignment_trans_m")
    return d


def _navigate(log: ImuLog, method: str, **kw: Any) -> Trajectory:
    from imunav.pipeline import navigate

    return navigate(log, method, **kw)


def _per_method(
    ctx: _Ctx,
    base: SuiteRow,
    log: ImuLog,
    work: Callable[[Trajectory], tuple[dict[str, Any], EvaluationReport | None, str]],
    *,
    nav_kw: dict[str, Any] | None = None,
    fallback_kw: dict[str, Any] | None = None,
    fallback_note: str = "",
    variants: Sequence[tuple[str, str, dict[str, Any]]] | None = None,
) -> Iterator[SuiteRow]:
    """Navigate with each method and evaluate; a failure of one method fails only its row.

    ``variants``: (row label, method, navigate keywords) instead of ``ctx.methods`` with ``nav_kw``."""
    for label, m, kw in variants or [(m, m, nav_kw or {}) for m in ctx.methods]:
        t0 = time.perf_counter()
        note = base.notes
        try:
            try:
                traj = _navigate(log, m, **kw)
            except CalibrationError as err:
                if fallback_kw is None:
                    raise
                traj = _navigate(log, m, **(kw | fallback_kw))
                why = short_error(err).split(";")[0]
                note = "; ".join(x for x in (note, f"{fallback_note} (automatic search: {why})") if x)
            metrics, rep, extra = work(traj)
            metrics["stationary_pct"] = 100.0 * float(np.mean(traj.stationary))
            metrics["reader_warnings"] = list(log.meta.get("warnings", []))
            if extra:
                note = "; ".join(x for x in (note, extra) if x)
            if rep is not None and ctx.plots:
                png = ctx.out_dir / "plots" / f"{base.dataset}_{label}.png"
                plot_errors(rep, png)
                metrics["plot"] = str(png.relative_to(ctx.out_dir))
            yield replace(
                base, method=label, status="ok", metrics=metrics, notes=note, seconds=time.perf_counter() - t0
            )
        except Exception as err:  # one dataset/method must never stop the suite
            yield replace(
                base, method=label, status="failed", reason=short_error(err), seconds=time.perf_counter() - t0
            )


def _guarded(
    ctx: _Ctx, dataset: str, group: str, rows: Callable[[], Iterator[SuiteRow]]
) -> Iterator[SuiteRow]:
    produced: list[SuiteRow] = []
    try:
        for r in rows():
            produced.append(r)
            yield r
    except Exception as err:
        done = {r.method for r in produced}
        for m in ctx.methods:
            if m not in done:
                yield SuiteRow(
                    dataset=dataset, group=group, method=m, status="failed", reason=short_error(err)
                )


# --------------------------------------------------------------------------------------------------
# datasets
# --------------------------------------------------------------------------------------------------


def _evaluated(
    truth: GroundTruth, alignment: str = "origin-yaw"
) -> Callable[[Trajectory], tuple[dict[str, Any], EvaluationReport | None, str]]:
    def work(traj: Trajectory) -> tuple[dict[str, Any], EvaluationReport | None, str]:
        rep = evaluate(traj, truth, alignment=alignment, horizons_s=HORIZONS_S)  # type: ignore[arg-type]
        return _report_metrics(rep), rep, ""

    return work


def _euroc(ctx: _Ctx, name: str, imu: Path, gt: Path, truth_note: str, notes: str) -> Iterator[SuiteRow]:
    base = SuiteRow(
        dataset=name,
        group=name,
        method="",
        status="ok",
        imu_file=_rel(ctx, imu),
        truth=f"{truth_note} ({gt.name})",
        alignment="origin-yaw",
        notes=notes,
    )
    if not imu.is_file() or not gt.is_file():
        yield from skipped_rows(name, name, ctx.methods, f"missing {imu} or {gt}")
        return
    log, truth = read(imu), read_truth(gt)
    if "state_groundtruth" in gt.name and truth.gyro_bias_b_radps is None:
        base = replace(base, notes=base.notes + "; the truth reader returned no b_w columns")
    yield from _per_method(ctx, base, log, _evaluated(truth), **_documented_static(log, EUROC_STATIC_S))


def _euroc_v101(ctx: _Ctx) -> Iterator[SuiteRow]:
    folder = ctx.data_dir / "euroc_V1_01_easy"
    yield from _euroc(
        ctx,
        "euroc_V1_01",
        folder / "imu0_data.csv",
        folder / "groundtruth_20hz_tum.txt",
        "Vicon pose of the IMU, 20 Hz",
        "quadrotor, 145.6 s, ~58 m path; static 0-3.5 s, landed 143.5-145.6 s",
    )


def _documented_static(log: ImuLog, seconds: float) -> dict[str, Any]:
    """Fallback when the automatic static-period search refuses: the period SOURCES.md documents."""
    t0 = float(log.t_s[0])
    return {
        "fallback_kw": {"static": (t0, t0 + seconds)},
        "fallback_note": f"calibrated on the documented static period 0-{seconds:g} s",
    }


def _euroc_v102(ctx: _Ctx) -> Iterator[SuiteRow]:
    folder = ctx.data_dir / "euroc_V1_02_medium"
    yield from _euroc(
        ctx,
        "euroc_V1_02",
        folder / "imu0_data_first40s.csv",
        folder / "state_groundtruth_estimate0_data.csv",
        "EuRoC state ground truth with true gyro biases b_w",
        "first 40 s of V1_02_medium; truth starts 1 s after the IMU; static 0-3.5 s",
    )


def _px4(ctx: _Ctx) -> Iterator[SuiteRow]:
    from imunav.readers.px4truth import read_px4_attitude_truth

    name = "px4_sample"
    path = ctx.data_dir / "px4_pyulog_samples" / "sample.ulg"
    base = SuiteRow(
        dataset=name,
        group=name,
        method="",
        status="ok",
        imu_file=_rel(ctx, path),
        truth="attitude: PX4 EKF2 vehicle_attitude (q_NED<-FRD -> NWU/FLU); position: 0 (on a bench)",
        alignment="origin-yaw",
        notes="69 s, rotated by hand 2.4-6.3 s, else still; end-point error = final displacement; "
        "integrated across its 6 logging gaps of 25-65 ms at 250 Hz "
        f"(max_gap_periods {PX4_MAX_GAP_PERIODS:g}, the CLI's --max-gap; by default it ends at the first)",
    )
    if not path.is_file():
        yield from skipped_rows(name, name, ctx.methods, f"missing {path}")
        return
    log, truth = read(path), read_px4_attitude_truth(path)
    bridged = {"settings": NavSettings(max_gap_periods=PX4_MAX_GAP_PERIODS)}
    yield from _per_method(ctx, base, log, _evaluated(truth), nav_kw=bridged)


def _loop_closure(label: str) -> Callable[[Trajectory], tuple[dict[str, Any], EvaluationReport | None, str]]:
    def work(traj: Trajectory) -> tuple[dict[str, Any], EvaluationReport | None, str]:
        d = traj.pos_w_m[-1] - traj.pos_w_m[0]
        closure = float(np.linalg.norm(d))
        path = traj.path_length_m
        metrics = {
            "loop_closure_m": closure,
            "loop_closure_horizontal_m": float(np.hypot(d[0], d[1])),
            "final_displacement_m": d.tolist(),
            "our_path_length_m": path,
            "loop_closure_pct_of_walk": 100.0 * closure / XIO_WALK_M[label],
            "walk_length_m": XIO_WALK_M[label],
            "published_m": XIO_PUBLISHED_M[label],
            "duration_s": float(traj.t_s[-1] - traj.t_s[0]),
            "stationary_fraction": float(np.mean(traj.stationary)),
        }
        return metrics, None, ""

    return work


def _xio(ctx: _Ctx) -> Iterator[SuiteRow]:
    folder = ctx.data_dir / "xio_gait_tracking_ngimu"
    for label in ("short_walk", "long_walk"):
        name = f"xio_{label}"
        path = folder / f"{label}.csv"
        base = SuiteRow(
            dataset=name,
            group=name,
            method="",
            status="ok",
            imu_file=_rel(ctx, path),
            truth="loop closure: final displacement = 0",
            alignment="none (final minus first position)",
            notes=f"foot-mounted NGIMU, ~{XIO_WALK_M[label]:g} m loop; published (Gait-Tracking) "
            f"{XIO_PUBLISHED_M[label]} m; settings: imunav.presets 'foot'; max_gap_periods "
            f"{XIO_MAX_GAP_PERIODS:g} (the CLI's --max-gap: the long walk has a 7-sample gap at 53.6 s)",
        )
        if not path.is_file():
            yield from skipped_rows(name, name, ctx.methods, f"missing {path}")
            continue

        def rows(path: Path = path, base: SuiteRow = base, label: str = label) -> Iterator[SuiteRow]:
            from imunav.presets import get_preset

            log = read(path)
            foot = {"settings": replace(get_preset("foot"), max_gap_periods=XIO_MAX_GAP_PERIODS)}
            yield from _per_method(ctx, base, log, _loop_closure(label), nav_kw=foot)

        yield from _guarded(ctx, name, name, rows)


def _ansfl_nav_kw(log: ImuLog) -> dict[str, Any]:
    from imunav.calibrate import StaticSettings
    from imunav.pipeline import NavSettings

    relaxed = StaticSettings(
        max_gyro_std_radps=math.inf, max_accel_std_mps2=math.inf, gravity_range_mps2=(5.0, 15.0)
    )
    t0 = float(log.t_s[0])
    return {"static": (t0, t0 + ANSFL_STATIC_S), "settings": NavSettings(static=relaxed)}


def _ansfl(ctx: _Ctx) -> Iterator[SuiteRow]:
    root = ctx.data_dir / "ansfl_quadrotor_dji_phantom4_xsens_dot"
    if not root.is_dir():
        yield from skipped_rows("ansfl", "ansfl", ctx.methods, f"missing {root}")
        return
    note = (
        f"no static period: auto calibration fails; calibrated on the first {ANSFL_STATIC_S:g} s "
        "in flight with quietness checks off (bias absorbs the motion); starts at 3-8 m/s but "
        "navigation starts at v = 0, so v0*t dominates; truth attitude is the drone's, not the IMU's"
    )
    for kind, group in (("StraightLine", "ansfl_straight"), ("Horizontal", "ansfl_horizontal")):
        folder = root / kind
        paths = sorted(
            (p for p in folder.glob("path_*") if p.is_dir()), key=lambda p: int(p.name.split("_")[-1])
        )
        for seg in paths:
            name = f"{group}_{seg.name}"
            imu, gt = seg / "IMU_1.csv", seg / "GT.csv"
            base = SuiteRow(
                dataset=name,
                group=group,
                method="",
                status="ok",
                imu_file=_rel(ctx, imu),
                truth="DJI RTK-GNSS log, 10 Hz (GT.csv)",
                alignment="origin-yaw",
                notes="",
            )
            if not imu.is_file() or not gt.is_file():
                yield from skipped_rows(name, group, ctx.methods, f"missing {imu} or {gt}")
                continue

            def rows(imu: Path = imu, gt: Path = gt, base: SuiteRow = base) -> Iterator[SuiteRow]:
                log = read(imu, time_units="s", gyro_units="deg/s", accel_units="m/s2")
                truth = read_truth(gt)
                kw = _ansfl_nav_kw(log)
                yield from _per_method(
                    replace(ctx, plots=False),
                    base,
                    log,
                    _evaluated(truth),
                    nav_kw=None,
                    fallback_kw=kw,
                    fallback_note=note,
                )

            yield from _guarded(ctx, name, group, rows)


def _bags(ctx: _Ctx) -> Iterator[SuiteRow]:
    folder = ctx.data_dir / "robot_localization_bags"
    for label, topic, desc in (
        ("test1", "/husky_velocity_controller/odom", "Husky, 395 s, IMU 30 Hz, gravity on +y"),
        ("test2", "/jackal_velocity_controller/odom", "Jackal, 61 s, IMU 50 Hz"),
    ):
        name = f"rl_{label}"
        path = folder / f"{label}.bag"
        base = SuiteRow(
            dataset=name,
            group=name,
            method="",
            status="ok",
            imu_file=_rel(ctx, path) + " /imu/data",
            truth=f"wheel odometry {topic} (rough reference, not truth)",
            alignment="origin-yaw",
            notes=f"ground robot moving almost from the start; {desc}; the odometry attitude is the "
            "robot base's, not the IMU's (mounting differs), so the attitude columns are not IMU errors",
        )
        if not path.is_file():
            yield from skipped_rows(name, name, ctx.methods, f"missing {path}")
            continue

        def rows(path: Path = path, base: SuiteRow = base, topic: str = topic) -> Iterator[SuiteRow]:
            from imunav.readers.odometry import read_odometry_truth

            log = read(path, topic="/imu/data")
            truth = read_odometry_truth(path, topic)
            t0 = float(log.t_s[0])
            kw = _ansfl_nav_kw(log) | {"static": (t0, t0 + ANSFL_STATIC_S)}
            yield from _per_method(
                replace(ctx, plots=False),
                base,
                log,
                _evaluated(truth),
                fallback_kw=kw,
                fallback_note=f"no static period found: calibrated on the first {ANSFL_STATIC_S:g} s, "
                "quietness checks off",
            )

        yield from _guarded(ctx, name, name, rows)


def _euroc_drag(ctx: _Ctx) -> Iterator[SuiteRow]:
    from imunav.apps.suite_drag import euroc_drag_rows

    rows = euroc_drag_rows(ctx.data_dir, partial(_per_method, ctx), _evaluated, ctx.methods)
    yield from _guarded(ctx, "euroc_drag", "euroc_drag", lambda: rows)


#: Dataset groups in table order; ``run_suite(only=...)`` selects by these keys.
DATASETS: dict[str, Runner] = {
    "euroc_V1_01": _euroc_v101,
    "euroc_V1_02": _euroc_v102,
    "euroc_drag": _euroc_drag,
    "px4_sample": _px4,
    "xio": _xio,
    "ansfl": _ansfl,
    "robot_localization": _bags,
}


# --------------------------------------------------------------------------------------------------
# entry point (the table itself: imunav.apps.suite_table)
# --------------------------------------------------------------------------------------------------


def run_suite(
    data_dir: Path,
    out_dir: Path,
    methods: Sequence[str] = METHODS,
    *,
    only: Sequence[str] | None = None,
    plots: bool = True,
) -> SuiteResult:
    """Run every real dataset under ``data_dir`` with every method and write one table.

    Parameters
    ----------
    data_dir : Path
        ``../shared/data`` (layout in its SOURCES.md).
    out_dir : Path
        Where ``eval_real.md``, ``eval_real.json`` (and ``plots/*.png``) are written; created.
    methods : sequence of str
        Navigation methods (``imunav.methods``).
    only : sequence of str, optional
        Keys of :data:`DATASETS` to run (default all).
    plots : bool
        Write an error-over-time PNG per evaluated EuRoC/PX4 row.

    Returns
    -------
    SuiteResult
        Every row (ok / skipped / failed with the reason); never raises for a dataset's failure.
    """
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    keys = list(DATASETS) if only is None else list(only)
    if unknown := [k for k in keys if k not in DATASETS]:
        raise ValueError(f"unknown datasets {unknown}; choose from {', '.join(DATASETS)}")
    ctx = _Ctx(data_dir=data_dir, out_dir=out_dir, methods=tuple(methods), plots=plots)
    rows: list[SuiteRow] = []
    with warnings.catch_warnings():
        # readers warn about repairs (duplicate rows, gaps); they are kept in each row's metrics
        warnings.simplefilter("ignore", ImuNavWarning)
        for key in keys:
            if not data_dir.is_dir():
                rows.extend(skipped_rows(key, key, ctx.methods, f"data folder {data_dir} not found"))
                continue
            rows.extend(_guarded(ctx, key, key, lambda key=key: DATASETS[key](ctx)))  # type: ignore[misc]
    result = SuiteResult(
        rows=tuple(rows),
        markdown_path=out_dir / "eval_real.md",
        json_path=out_dir / "eval_real.json",
        data_dir=data_dir,
    )
    result.markdown_path.write_text(suite_markdown(rows, data_dir, ctx.methods), encoding="utf-8")
    result.json_path.write_text(suite_json(result), encoding="utf-8")
    return result


__all__ = [
    "DATASETS",
    "HORIZONS_S",
    "METHODS",
    "REINIT_HORIZONS_S",
    "XIO_PUBLISHED_M",
    "Status",
    "SuiteResult",
    "SuiteRow",
    "run_suite",
]
