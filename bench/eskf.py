"""Error-state filter: speed against the paper's per-axis filters, choice of cov_period_s, accuracy.

Run from the repository root::

    PYTHONPATH=src python bench/eskf.py [--quick]

1. samples/s of ``eskf_kernel`` (via eskf_filter) on a 10^6-sample log (1 kHz and 100 Hz, rest /
   motion alternating) against ``gyro_kf_kernel`` + ``accel_kf_kernel`` (via gyro_filter / accel_filter,
   the kf-zvc filters) in the same run, for several covariance periods; ratio ESKF / paper KFs.
2. exactness of the covariance period: end-position difference against every-sample
   propagation (cov_period_s = 0) on simulated scenarios, and the end error of each.
3. accuracy over 10 seeds: roll 30/45/60 deg from rest (final roll error), translations (end error
   % of path), the gate on a false rest in motion, filter vs RTS smoother.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import imunav  # noqa: E402
from fastlogs import rest_motion_log  # noqa: E402
from imunav.calibrate import calibrate  # noqa: E402
from imunav.kalman import AccelKfSettings, GyroKfSettings, accel_filter, gyro_filter  # noqa: E402
from imunav.kalman.eskf import EskfSettings, eskf_filter, eskf_smooth, settings_from_calibration  # noqa: E402
from imunav.stationary import StationarySettings, detect_stationary  # noqa: E402


def median_time(fn: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def speed(n: int, repeat: int, rate_hz: float) -> None:
    log = rest_motion_log(n, rate_hz, seed=1)
    calib = calibrate(log)
    still = detect_stationary(log.t_s, log.gyro_b_radps, log.accel_b_mps2, calib, StationarySettings())
    rate_b = log.gyro_b_radps - calib.gyro_bias_b_radps
    tilt = np.zeros((n, 2))
    accel_w = log.accel_b_mps2 - np.array([0.0, 0.0, calib.gravity_mps2])  # the world accel's stand-in

    def paper() -> None:
        gyro_filter(log.t_s, rate_b, tilt, still, calib, GyroKfSettings(), use_updates=True)
        accel_filter(log.t_s, accel_w, still, calib, AccelKfSettings(), use_updates=True)

    paper()
    t_paper = median_time(paper, repeat)
    print(f"n = {n}, {rate_hz:.0f} Hz, {still.mean():.0%} rest candidates")
    print(f"paper gyro+accel KFs: {n / t_paper / 1e6:6.2f} M samples/s")
    base = settings_from_calibration(calib)
    for period in (0.0, 0.005, 0.01, 0.02, 0.05, 0.1):
        s = replace(base, cov_period_s=period)

        def run(s: EskfSettings = s) -> None:
            eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, still, calib, s)

        run()
        t_e = median_time(run, repeat)
        print(
            f"eskf cov_period_s={period:5.3f}: {n / t_e / 1e6:6.2f} M samples/s"
            f"  ratio to paper KFs {t_paper / t_e:5.3f}"
        )


def _sim(name: str, seed: int, **kwargs: Any) -> tuple[Any, ...]:
    log, truth = imunav.simulate(name, seed=seed, **kwargs)
    calib = calibrate(log)
    rest = np.asarray(truth.meta["stationary"])
    path = float(np.sum(np.linalg.norm(np.diff(truth.pos_w_m, axis=0), axis=1)))
    return log, truth, calib, rest, path


def _run(log: Any, calib: Any, rest: Any, s: EskfSettings) -> Any:
    return eskf_filter(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)


def exactness(seeds: range) -> None:
    print("\ncovariance period: end error % of path (median over seeds), max |end pos - period 0| (m)")
    for name in ("paper-translation", "quad-translation", "quad-legs"):
        for rate in (100.0, 400.0):
            errs: dict[float, list[float]] = {}
            diffs: dict[float, list[float]] = {}
            for seed in seeds:
                log, truth, calib, rest, path = _sim(name, seed, rate_hz=rate)
                base = settings_from_calibration(calib)
                ref = _run(log, calib, rest, replace(base, cov_period_s=0.0))
                for period in (0.0, 0.01, 0.02, 0.05, 0.1):
                    out = ref if period == 0.0 else _run(log, calib, rest, replace(base, cov_period_s=period))
                    end = float(np.linalg.norm(out.pos_w_m[-1] - truth.pos_w_m[-1]))
                    errs.setdefault(period, []).append(100.0 * end / path)
                    diffs.setdefault(period, []).append(
                        float(np.linalg.norm(out.pos_w_m[-1] - ref.pos_w_m[-1]))
                    )
            row = "  ".join(
                f"{p:4.2f}: {np.median(errs[p]):5.3f}% ({max(diffs[p]) * 1e3:5.1f} mm)" for p in sorted(errs)
            )
            print(f"{name:18s} {rate:5.0f} Hz  {row}")


def accuracy(seeds: range) -> None:
    print(f"\naccuracy over seeds {seeds.start}..{seeds.stop - 1}, default settings (noise from calibration)")
    errors_by_name = {"mems": imunav.SensorErrors(), "paper": imunav.SensorErrors.paper()}
    for deg in (30.0, 45.0, 60.0):
        for (errors_name, errors), g in itertools.product(errors_by_name.items(), (None, 9.80665)):
            r = []
            for seed in seeds:
                log, truth = imunav.simulate("roll", seed=seed, roll_deg=deg, errors=errors)
                calib = calibrate(log)
                s = settings_from_calibration(calib, EskfSettings(gravity_mps2=g))
                out = _run(log, calib, np.asarray(truth.meta["stationary"]), s)
                r.append(abs(np.degrees(out.euler_rad[-1, 0] - truth.euler_rad[-1, 0])))
            print(
                f"roll {deg:4.0f} deg ({errors_name:5s} errors, g {'calibrated' if g is None else g}):"
                f" final roll error median {np.median(r):.4f} p90 {np.percentile(r, 90):.4f} deg"
            )
    for name in ("paper-translation", "quad-translation", "quad-legs"):
        e_f, e_s, rms_f, rms_s = [], [], [], []
        for seed in seeds:
            log, truth, calib, rest, path = _sim(name, seed)
            s = settings_from_calibration(calib)
            sm = eskf_smooth(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
            out = sm.filtered
            e_f.append(100.0 * float(np.linalg.norm(out.pos_w_m[-1] - truth.pos_w_m[-1])) / path)
            e_s.append(100.0 * float(np.linalg.norm(sm.pos_w_m[-1] - truth.pos_w_m[-1])) / path)
            rms_f.append(float(np.sqrt(np.mean(np.sum((out.pos_w_m - truth.pos_w_m) ** 2, axis=1)))))
            rms_s.append(float(np.sqrt(np.mean(np.sum((sm.pos_w_m - truth.pos_w_m) ** 2, axis=1)))))
        print(
            f"{name:18s} end error % of path: median {np.median(e_f):.3f} p90 {np.percentile(e_f, 90):.3f};"
            f" position RMS filter {np.median(rms_f) * 1e3:6.1f} mm,"
            f" smoother {np.median(rms_s) * 1e3:6.1f} mm"
        )
    print("smoother between epochs (linear interpolation of the corrections), quad-legs 100 Hz:")
    for period in (0.0, 0.02, 0.05, 0.1):
        rms = []
        for seed in seeds:
            log, truth, calib, rest, path = _sim("quad-legs", seed)
            s = replace(settings_from_calibration(calib), cov_period_s=period)
            sm = eskf_smooth(log.t_s, log.gyro_b_radps, log.accel_b_mps2, rest, calib, s)
            rms.append(float(np.sqrt(np.mean(np.sum((sm.pos_w_m - truth.pos_w_m) ** 2, axis=1)))))
        print(f"  cov_period_s {period:4.2f}: smoothed position RMS median {np.median(rms) * 1e3:6.1f} mm")
    log, truth, calib, rest, path = _sim("paper-translation", 1)
    fake = rest.copy()
    fake[(log.t_s > 3.65) & (log.t_s <= 3.85)] = True
    s = settings_from_calibration(calib)
    for label, settings in (("gated", s), ("ungated (accept at once)", replace(s, rest_force_after_s=0.0))):
        out = _run(log, calib, fake, settings)
        end = float(np.linalg.norm(out.pos_w_m[-1] - truth.pos_w_m[-1]))
        print(f"false 0.2 s rest at 1.4 m/s, {label}: end error {end:.3f} m, counters {out.state.counters()}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10^5 samples, 3 seeds")
    args = parser.parse_args()
    for rate_hz in (1000.0, 100.0):
        speed(100_000 if args.quick else 1_000_000, 3 if args.quick else 5, rate_hz)
    seeds = range(3) if args.quick else range(10)
    exactness(seeds)
    accuracy(seeds)


if __name__ == "__main__":
    main()
