"""Monte-Carlo accuracy of a method on simulated logs with realistic MEMS errors.

The four checks of the core issue, each over many seeds, scored against the pose an IMU-only
tool can know (the simulator's truth frame: origin and yaw 0 at the start, gravity-aligned):

* ``translation``: a quadrotor flies 1-4 m (random heading, 3-5 s, tilting to accelerate);
  end-point error in % of the path;
* ``legs``: three legs with stops; end-point error in % of the path;
* ``roll``: a 30-60 deg roll from rest; final roll error, deg;
* ``rest``: 60 s at rest; end-point drift, m.

Issue 9 adds flights the core checks did not have (:mod:`imunav.sim.flights`), each drawn per seed:

* ``quad-minjerk``: rest, minimum-jerk move of 1-4 m in 4-8 s, rest (thrust tilt);
* ``quad-yaw-translate``: yaw 45-180 deg at hover, then a minimum-jerk move;
* ``quad-legs-minjerk``: three minimum-jerk legs with stops and a yaw between them;
* ``long-flight``: a flight that never rests after 3 s (tilt up to 25 deg), ``long_s`` long; tilt
  RMSE, deg, beside imufusion's AHRS (x-io Fusion, when installed) on the same samples.

Rates are drawn from {100, 200} Hz. Seeds are reproducible. ``python -m imunav.report.acceptance N``
prints, per method, the median and p90 of every check over N seeds (flags: ``bimodal``, p90 > 5 x
median; ``worst W``, one seed > 5 x p90, then no check mark) and writes the scores as JSON.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from imunav import NavSettings, navigate
from imunav.errors import ImuNavError
from imunav.records import FloatArray, GroundTruth, ImuLog, Trajectory, path_length_m
from imunav.report.document import markdown_table
from imunav.stationary import DETECTORS, StationarySettings


@dataclass(frozen=True)
class Check:
    """One acceptance check: a scenario draw, a score, its unit and its target (upper bound)."""

    name: str
    unit: str
    target: float
    draw: Callable[[np.random.Generator], tuple[str, dict[str, Any]]]
    score: Callable[[Trajectory, GroundTruth], float]
    p90_target: float = math.inf
    sampling: str = "average"


def _end_error_pct(traj: Trajectory, truth: GroundTruth) -> float:
    return float(100 * np.linalg.norm(traj.pos_w_m[-1] - truth.pos_w_m[-1]) / path_length_m(truth.pos_w_m))


def _roll_error_deg(traj: Trajectory, truth: GroundTruth) -> float:
    euler = truth.euler_rad
    assert euler is not None  # the simulator always gives attitude
    d = (traj.euler_rad[-1, 0] - euler[-1, 0] + np.pi) % (2 * np.pi) - np.pi
    return float(abs(np.degrees(d)))


def _tilt_b(euler_rad: FloatArray) -> FloatArray:
    """Unit gravity direction in the body frame (up, as the accelerometer reads it at rest), (n, 3)."""
    roll, pitch = euler_rad[:, 0], euler_rad[:, 1]
    cp = np.cos(pitch)
    return np.column_stack([-np.sin(pitch), cp * np.sin(roll), cp * np.cos(roll)])


def tilt_rmse_deg(euler_rad: FloatArray, truth: GroundTruth) -> float:
    """RMS of the angle between estimated and true gravity directions in the body frame, deg."""
    true = truth.euler_rad
    assert true is not None  # the simulator always gives attitude
    cos = np.clip(np.einsum("ij,ij->i", _tilt_b(euler_rad), _tilt_b(true)), -1.0, 1.0)
    return float(np.degrees(np.sqrt(np.mean(np.arccos(cos) ** 2))))


def _tilt_rmse(traj: Trajectory, truth: GroundTruth) -> float:
    return tilt_rmse_deg(np.asarray(traj.euler_rad), truth)


def _drift_m(traj: Trajectory, truth: GroundTruth) -> float:
    return float(np.linalg.norm(traj.pos_w_m[-1] - truth.pos_w_m[-1]))


def _translation(rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
    return "quad-translation", {
        "distance_m": float(rng.uniform(1.0, 4.0)),
        "heading_deg": float(rng.uniform(-180, 180)),
        "move_s": float(rng.uniform(3.0, 5.0)),
    }


def _legs(rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
    legs = []
    for _ in range(3):
        d, h = rng.uniform(1.0, 2.5), rng.uniform(-np.pi, np.pi)
        legs.append((float(d * np.cos(h)), float(d * np.sin(h)), float(rng.uniform(-0.3, 0.3))))
    return "quad-legs", {"legs_m": tuple(legs)}


def _roll(rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
    return "roll", {"roll_deg": float(rng.uniform(30, 60) * rng.choice([-1, 1]))}


def _rest(_rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
    return "hover-still", {"duration_s": 60.0}


def _flight(name: str, **kwargs: Any) -> Callable[[np.random.Generator], tuple[str, dict[str, Any]]]:
    """A flight of :mod:`imunav.sim.flights`: its parameters are drawn from the simulation's seed."""

    def draw(_rng: np.random.Generator) -> tuple[str, dict[str, Any]]:
        return name, dict(kwargs)

    return draw


#: The core issue's checks (their targets are what tests/test_pipeline.py holds the default to).
CHECKS: dict[str, Check] = {
    c.name: c
    for c in (
        Check("translation", "% of path", 3.0, _translation, _end_error_pct),
        Check("legs", "% of path", 2.0, _legs, _end_error_pct),
        Check("roll", "deg", 0.5, _roll, _roll_error_deg),
        Check("rest", "m", 0.05, _rest, _drift_m),
    )
}

#: Issue 9's flights; targets (median, p90) are the issue's.
FLIGHT_CHECKS: dict[str, Check] = {
    c.name: c
    for c in (
        Check("quad-minjerk", "% of path", 0.7, _flight("quad-minjerk"), _end_error_pct, 2.0),
        Check("quad-yaw-translate", "% of path", 1.0, _flight("quad-yaw-translate"), _end_error_pct, 3.0),
        Check("quad-legs-minjerk", "% of path", 0.3, _flight("quad-legs-minjerk"), _end_error_pct, 1.0),
    )
}

#: Issue 9's roll target (the core check's is 0.5 deg).
ROLL_TARGET_DEG = 0.05


def long_flight_check(duration_s: float = 600.0) -> Check:
    """The never-resting flight, ``duration_s`` long; tilt RMSE (target: imufusion's, checked per row)."""
    return Check(
        "long-flight",
        "tilt RMSE deg",
        math.nan,
        _flight("quad-long-flight", duration_s=float(duration_s)),
        _tilt_rmse,
        sampling="increment",  # hours of samples: no 2 kHz oversampling (smooth motion, O(dt^2) apart)
    )


def get_check(name: str) -> Check:
    table = {**CHECKS, **FLIGHT_CHECKS}
    if name in table:
        return table[name]
    if name == "long-flight":
        return long_flight_check()
    raise KeyError(f"unknown check {name!r}; known: {', '.join([*table, 'long-flight'])}")


def noise_only_errors() -> Any:
    """The MEMS model's white noise and nothing else (no bias, drift, scale, misalignment,
    mounting; ``--noise-only``). The floor under it is :mod:`imunav.report.bound`'s."""
    from imunav.sim import SensorErrors, TriadErrors

    mems = SensorErrors()
    return SensorErrors(
        gyro=TriadErrors(noise_std=mems.gyro.noise_std),
        accel=TriadErrors(noise_std=mems.accel.noise_std),
        mounting_max_rad=0.0,
    )


def simulate_case(check: Check, seed: int, errors: Any = None) -> tuple[ImuLog, GroundTruth]:
    """The simulated log and truth of ``check`` for ``seed`` (``errors``: MEMS by default; 100 or 200 Hz)."""
    from imunav.sim import SensorErrors, simulate

    rng = np.random.default_rng([seed, 7919])
    scenario, kwargs = check.draw(rng)
    rate = float(rng.choice([100.0, 200.0]))
    sampling: Any = check.sampling
    errors = SensorErrors() if errors is None else errors
    return simulate(scenario, rate_hz=rate, errors=errors, seed=seed, sampling=sampling, **kwargs)


def run_check(
    name: str, seeds: Iterable[int], method: str = "kf-zvc", settings: NavSettings | None = None
) -> FloatArray:
    """Scores of check ``name`` (core or flight) for each seed."""
    check = get_check(name)
    scores = []
    for seed in seeds:
        log, truth = simulate_case(check, seed)
        scores.append(check.score(navigate(log, method, settings), truth))
    return np.asarray(scores)


def summarise(name: str, scores: FloatArray) -> dict[str, Any]:
    """Median, 90th percentile, worst and the target of one check."""
    check = get_check(name)
    return {
        "check": name,
        "unit": check.unit,
        "seeds": int(scores.size),
        "median": float(np.median(scores)),
        "p90": float(np.percentile(scores, 90)),
        "max": float(np.max(scores)),
        "target_median": check.target,
        "met": bool(np.median(scores) <= check.target),
    }


VARIANTS: dict[str, tuple[str, NavSettings | None]] = {
    "kf-zvc (default)": ("kf-zvc", None),
    "kf-zvc, Alg. 2 literal": ("kf-zvc", None),
    "kf-zvc, tilt held (no gravity update)": ("kf-zvc", None),
    "kf-zvc, Alg. 1 std only": ("kf-zvc", None),
    "kf": ("kf", None),
    "lpf": ("lpf", None),
    "raw": ("raw", None),
}


def _variant_settings() -> dict[str, tuple[str, NavSettings | None]]:
    from dataclasses import replace

    from imunav.kalman import GyroKfSettings
    from imunav.zvc import ZvcSettings

    base = NavSettings()
    return {
        **VARIANTS,
        "kf-zvc, Alg. 2 literal": ("kf-zvc", replace(base, zvc=ZvcSettings(mode="literal"))),
        "kf-zvc, tilt held (no gravity update)": (
            "kf-zvc",
            replace(base, gyro_kf=GyroKfSettings(tilt_source="hold")),
        ),
        "kf-zvc, Alg. 1 std only": ("kf-zvc", replace(base, stationary=StationarySettings(detector="std"))),
    }


def accuracy_table(seeds: int, variants: Iterable[str] | None = None) -> str:
    """Markdown table: median (p90) of every check for each variant, over ``seeds`` seeds."""
    table = _variant_settings()
    names = list(variants) if variants is not None else list(table)
    header = ["variant", *(f"{c.name} [{c.unit}] (target {c.target:g})" for c in CHECKS.values())]
    rows = []
    for name in names:
        method, settings = table[name]
        cells = [name]
        for check in CHECKS:
            scores = run_check(check, range(seeds), method, settings)
            cells.append(f"{np.median(scores):.3g} ({np.percentile(scores, 90):.3g})")
        rows.append(cells)
    return markdown_table(header, rows)


def fusion_euler_rad(log: ImuLog) -> FloatArray:
    """(roll, pitch, yaw) from imufusion's AHRS (x-io Fusion) without magnetometer, (n, 3), rad.

    Fusion's own recommended set-up (its README example): gain 0.5, acceleration rejection 10 deg,
    rejection timeout 5 s, gyroscope range 2000 deg/s, and its gyroscope bias estimator (``Bias``,
    learning at rest: the 3 s before the flight). Its inputs are deg/s and g; its NWU earth frame and
    quaternion ``rot_wb`` match ours (x forward, y left, z up).
    """
    import imufusion

    dt = np.diff(log.t_s, prepend=log.t_s[0] - (log.t_s[1] - log.t_s[0]))
    rate = float(1.0 / np.median(dt))
    ahrs = imufusion.Ahrs()
    ahrs.set_settings(
        imufusion.AhrsSettings(
            sample_rate=rate,
            convention=imufusion.CONVENTION_NWU,
            gain=0.5,
            gyroscope_range=2000.0,
            acceleration_rejection=10.0,
            rejection_timeout=5.0,
        )
    )
    bias = imufusion.Bias()
    bias.set_settings(imufusion.BiasSettings(sample_rate=rate))
    gyro = np.degrees(np.asarray(log.gyro_b_radps, dtype=np.float64))
    accel = np.asarray(log.accel_b_mps2, dtype=np.float64) / 9.80665
    quat = np.empty((len(log), 4))
    for k in range(len(log)):
        ahrs.set_sample_period(float(dt[k]))
        ahrs.update_no_magnetometer(bias.update(gyro[k]), accel[k])
        quat[k] = ahrs.get_quaternion()
    from imunav.frames import quat_wxyz_to_euler

    return np.asarray(quat_wxyz_to_euler(quat), dtype=np.float64)


def _have_fusion() -> bool:
    try:
        import imufusion  # noqa: F401
    except ImportError:
        return False
    return True


DEFAULT_METHODS = ("raw", "kf", "kf-zvc")
FUSION = "imufusion"


def run_acceptance(
    seeds: int,
    methods: Sequence[str] = DEFAULT_METHODS,
    *,
    long_s: float = 600.0,
    checks: Sequence[str] | None = None,
    fusion: bool = True,
    progress: Callable[[str], None] | None = None,
    errors: Any = None,
    settings: NavSettings | None = None,
) -> dict[str, Any]:
    """Scores of every method (with ``settings``) on every check over seeds 0 .. seeds-1; one
    simulation per (check, seed).

    A method that raises :class:`~imunav.errors.ImuNavError` on a case scores NaN and is counted
    in ``failures``. On the long flight imufusion's AHRS (when installed and ``fusion``) is scored too.

    Returns
    -------
    dict
        ``{"seeds", "long_s", "methods", "checks": {name: {"unit", "target_median", "target_p90",
        "scores": {method: [score per seed]}}}}`` -- what :func:`summary_rows` and the JSON use.
    """
    table = {**CHECKS, **FLIGHT_CHECKS, "long-flight": long_flight_check(long_s)}
    names = list(checks) if checks is not None else list(table)
    out: dict[str, Any] = {
        "seeds": int(seeds),
        "long_s": float(long_s),
        "methods": list(methods),
        "checks": {},
    }
    for name in names:
        check = table[name]
        target = ROLL_TARGET_DEG if name == "roll" else check.target
        scored = [*methods, FUSION] if name == "long-flight" and fusion and _have_fusion() else list(methods)
        scores: dict[str, list[float]] = {m: [] for m in scored}
        for seed in range(seeds):
            log, truth = simulate_case(check, seed, errors)
            for method in methods:
                try:
                    scores[method].append(check.score(navigate(log, method, settings), truth))
                except ImuNavError:
                    scores[method].append(math.nan)
            if FUSION in scores:
                scores[FUSION].append(tilt_rmse_deg(fusion_euler_rad(log), truth))
        out["checks"][name] = {
            "unit": check.unit,
            "target_median": target,
            "target_p90": check.p90_target,
            "scores": scores,
        }
        if progress is not None:
            progress(name)
    return out


def _stats(scores: Sequence[float]) -> dict[str, Any]:
    """Median, p90, max, failures (non-finite), bimodal (p90 > 5 x median), outlier (max > 5 x p90)."""
    arr = np.asarray(scores, dtype=np.float64)
    ok = arr[np.isfinite(arr)]
    if ok.size == 0:
        return {
            "median": math.nan,
            "p90": math.nan,
            "max": math.nan,
            "failures": int(arr.size),
            "bimodal": False,
            "outlier": False,
        }
    median, p90 = float(np.median(ok)), float(np.percentile(ok, 90))
    return {
        "median": median,
        "p90": p90,
        "max": float(ok.max()),
        "failures": int(arr.size - ok.size),
        "bimodal": bool(p90 > 5.0 * median and p90 > 0.0),
        "outlier": bool(ok.max() > 5.0 * p90 and ok.max() > 0.0),
    }


def summary_rows(result: dict[str, Any]) -> dict[str, dict[str, dict[str, Any]]]:
    """Per check and method: median, p90, max, failures, bimodal, outlier (:func:`_stats`), met."""
    rows: dict[str, dict[str, dict[str, Any]]] = {}
    for name, entry in result["checks"].items():
        fusion = entry["scores"].get(FUSION)
        fusion_median = _stats(fusion)["median"] if fusion is not None else math.nan
        rows[name] = {}
        for method, scores in entry["scores"].items():
            st = _stats(scores)
            if name == "long-flight":  # target: no worse than imufusion's on the same samples
                st["met"] = bool(st["median"] <= fusion_median) if method != FUSION else None
            else:
                st["met"] = bool(st["median"] <= entry["target_median"] and st["p90"] <= entry["target_p90"])
            rows[name][method] = st
    return rows


def _cell(st: dict[str, Any]) -> str:
    text = f"{st['median']:.3g} ({st['p90']:.3g})"
    if st["failures"]:
        text += f" [{st['failures']} failed]"
    if st["bimodal"]:
        text += " **bimodal**"
    if st["outlier"]:
        text += f" **worst {st['max']:.3g}**"
    if st["met"] is True and not st["outlier"]:
        text += " ✓"
    return text


def result_table(result: dict[str, Any]) -> str:
    """Rows: checks; columns: methods (and imufusion); cells: median (p90), flags, ✓ when on target."""
    rows = summary_rows(result)
    columns = list(result["methods"])
    if any(FUSION in r for r in rows.values()):
        columns.append(FUSION)
    rows_out = []
    for name, per_method in rows.items():
        entry = result["checks"][name]
        if name == "long-flight":
            target = f"<= {FUSION}"
            label = f"{name} {result['long_s']:g} s [{entry['unit']}]"
        else:
            p90 = entry["target_p90"]
            target = f"{entry['target_median']:g}" + (f" ({p90:g})" if math.isfinite(p90) else "")
            label = f"{name} [{entry['unit']}]"
        cells = [_cell(per_method[c]) if c in per_method else "" for c in columns]
        rows_out.append([label, target, *cells])
    return markdown_table(["check [unit]", "target median (p90)", *columns], rows_out)


def main(argv: list[str] | None = None) -> int:
    """``python -m imunav.report.acceptance [SEEDS] [--methods a,b] [--detector D] [--json PATH]``: the
    :func:`result_table` markdown and the scores as JSON (``--variants``: the settings-variant table)."""
    import argparse
    import json
    import sys
    import time
    from pathlib import Path

    parser = argparse.ArgumentParser(prog="python -m imunav.report.acceptance")
    parser.add_argument("seeds", nargs="?", type=int, default=20, help="seeds per check (default 20)")
    parser.add_argument("--methods", default=",".join(DEFAULT_METHODS), help="comma-separated method names")
    parser.add_argument("--long-s", type=float, default=600.0, help="long-flight duration, s (default 600)")
    parser.add_argument("--checks", help="comma-separated subset of checks (default: all)")
    parser.add_argument("--json", default="out/acceptance.json", help="where to write the JSON")
    parser.add_argument("--no-fusion", action="store_true", help="skip imufusion's AHRS")
    parser.add_argument("--variants", action="store_true", help="the settings-variant table (core checks)")
    parser.add_argument("--noise-only", action="store_true", help="white noise only")
    parser.add_argument("--detector", choices=DETECTORS, help="rest detector (default: the settings')")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    t0 = time.perf_counter()
    if args.variants:
        print(f"Monte-Carlo accuracy, {args.seeds} seeds per check, median (90th percentile)\n")
        print(accuracy_table(args.seeds))
        print(f"\n({time.perf_counter() - t0:.0f} s)")
        return 0
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    checks = [c.strip() for c in args.checks.split(",")] if args.checks else None

    def progress(name: str) -> None:
        print(f"  done {name} ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)

    chosen = NavSettings(stationary=StationarySettings(detector=args.detector)) if args.detector else None
    result = run_acceptance(
        args.seeds,
        methods,
        long_s=args.long_s,
        checks=checks,
        fusion=not args.no_fusion,
        progress=progress,
        errors=noise_only_errors() if args.noise_only else None,
        settings=chosen,
    )
    result["elapsed_s"] = elapsed = time.perf_counter() - t0
    print(f"Monte-Carlo acceptance, {args.seeds} seeds per check: median (90th percentile)\n")
    print(result_table(result))
    print(f"\n({elapsed:.0f} s)")
    result["summary"] = summary_rows(result)
    path = Path(args.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1, allow_nan=True), encoding="utf-8")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
