"""Simulator speed on long logs: ``python bench/bench_sim.py [--hours H]``.

Times :func:`imunav.sim.simulate` of the never-stopping ``quad-long-flight`` (MEMS errors) at 100 and
200 Hz, in both sampling modes (``increment``: two motion evaluations per sample; ``average``: 20+
sub-steps per sample, 2 kHz internal), and reports samples/s. Medians of ``--runs`` runs.
"""

from __future__ import annotations

import argparse
import statistics
import time

from imunav.sim import simulate


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--runs", type=int, default=1)
    parser.add_argument("--average", action="store_true", help="also time the 2 kHz averaging mode")
    args = parser.parse_args()
    modes = ("increment", "average") if args.average else ("increment",)
    for rate in (100.0, 200.0):
        for mode in modes:
            times = []
            for _ in range(args.runs):
                t0 = time.perf_counter()
                log, _truth = simulate(
                    "quad-long-flight",
                    rate_hz=rate,
                    sampling=mode,
                    duration_s=3600.0 * args.hours,  # type: ignore[arg-type]
                )
                times.append(time.perf_counter() - t0)
            t = statistics.median(times)
            print(f"{args.hours:g} h at {rate:g} Hz, {mode:9s}: {t:6.1f} s  ({len(log) / t:,.0f} samples/s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
