"""Monte-Carlo accuracy of a method on simulated logs with realistic MEMS errors.

The four checks of the core issue, each over many seeds, scored against the pose an IMU-only
tool can know (the simulator's truth frame: origin and yaw 0 at the start, gravity-aligned):

* ``translation``: a quadrotor flies 1-4 m (random heading, 3-5 s, tilting to accelerate);
  end-point error in % of the path;
* ``legs``: three legs with stops; end-point error in % of the path;
* ``roll``: a 30-60 deg roll from rest; final roll error, deg;
* ``rest``: 60 s at rest; end-point drift, m.

Rates are drawn from {100, 200} Hz. Seeds are reproducible.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from imunav.pipeline import NavSettings, navigate
from imunav.records import FloatArray, GroundTruth, ImuLog, Trajectory
from imunav.report.document import markdown_table


@dataclass(frozen=True)
class Check:
    """One acceptance check: a scenario draw, a score, its unit and its target (upper bound)."""

    name: str
    unit: str
    target: float
    draw: Callable[[np.random.Generator], tuple[str, dict[str, Any]]]
    score: Callable[[Trajectory, GroundTruth], float]


def _path_length(pos: FloatArray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1)))


def _end_error_pct(traj: Trajectory, truth: GroundTruth) -> float:
    return float(100 * np.linalg.norm(traj.pos_w_m[-1] - truth.pos_w_m[-1]) / _path_length(truth.pos_w_m))


def _roll_error_deg(traj: Trajectory, truth: GroundTruth) -> float:
    euler = truth.euler_rad
    assert euler is not None  # the simulator always gives attitude
    d = (traj.euler_rad[-1, 0] - euler[-1, 0] + np.pi) % (2 * np.pi) - np.pi
    return float(abs(np.degrees(d)))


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


CHECKS: dict[str, Check] = {
    c.name: c
    for c in (
        Check("translation", "% of path", 3.0, _translation, _end_error_pct),
        Check("legs", "% of path", 2.0, _legs, _end_error_pct),
        Check("roll", "deg", 0.5, _roll, _roll_error_deg),
        Check("rest", "m", 0.05, _rest, _drift_m),
    )
}


def simulate_case(check: Check, seed: int) -> tuple[ImuLog, GroundTruth]:
    """The simulated log and truth of ``check`` for ``seed`` (MEMS errors, 100 or 200 Hz)."""
    from imunav.sim import SensorErrors, simulate

    rng = np.random.default_rng([seed, 7919])
    scenario, kwargs = check.draw(rng)
    rate = float(rng.choice([100.0, 200.0]))
    return simulate(scenario, rate_hz=rate, errors=SensorErrors(), seed=seed, **kwargs)


def run_check(
    name: str, seeds: Iterable[int], method: str = "kf-zvc", settings: NavSettings | None = None
) -> FloatArray:
    """Scores of check ``name`` for each seed."""
    check = CHECKS[name]
    scores = []
    for seed in seeds:
        log, truth = simulate_case(check, seed)
        scores.append(check.score(navigate(log, method, settings), truth))
    return np.asarray(scores)


def summarise(name: str, scores: FloatArray) -> dict[str, Any]:
    """Median, 90th percentile, worst and the target of one check."""
    check = CHECKS[name]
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
    from imunav.stationary import StationarySettings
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


def main(argv: list[str] | None = None) -> int:
    """``python -m imunav.report.acceptance [SEEDS]``: print the accuracy table."""
    import sys
    import time

    args = sys.argv[1:] if argv is None else argv
    seeds = int(args[0]) if args else 100
    t0 = time.perf_counter()
    print(f"Monte-Carlo accuracy, {seeds} seeds per check, median (90th percentile)\n")
    print(accuracy_table(seeds))
    print(f"\n({time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
