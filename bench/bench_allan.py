"""Overlapping Allan deviation on 10^6 samples: imunav.noise (numba) vs plain numpy vs allantools.

``python bench/bench_allan.py [--allantools-path DIR]``: medians of 3 runs at the same 60 log-spaced
cluster sizes; allantools (LGPL-3.0+, not a dependency) is timed when importable (pass the folder
it was installed into with ``pip install --target DIR allantools``). Prints the times, the ratios
and the largest relative difference between the three results.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from imunav.noise import allan_deviation


def numpy_oadev(y: np.ndarray, tau0: float, m: np.ndarray) -> np.ndarray:
    """The estimator with numpy slices (three temporaries per tau): the plain reference."""
    x = np.concatenate([[0.0], np.cumsum(y - y.mean())]) * tau0
    out = np.empty(m.size)
    for i, mi in enumerate(m.astype(np.int64)):
        d = x[2 * mi :] - 2.0 * x[mi:-mi] + x[: -2 * mi]
        out[i] = np.sqrt(np.dot(d, d) / (2.0 * (mi * tau0) ** 2 * d.size))
    return out


def _median_time(fn: Callable[[], Any], runs: int = 3) -> tuple[float, Any]:
    times, result = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--allantools-path", help="folder holding an allantools install")
    parser.add_argument("-n", type=int, default=1_000_000)
    args = parser.parse_args()
    if args.allantools_path:
        sys.path.insert(0, args.allantools_path)
    rng = np.random.default_rng(0)
    tau0 = 0.01
    y = 2e-3 * rng.standard_normal(args.n) + np.cumsum(1e-6 * rng.standard_normal(args.n))
    m = np.unique(np.round(np.logspace(0, np.log10((args.n - 1) // 2), 60)))
    allan_deviation(y[:1000], tau0, m[m <= 499])  # compile (cached on disk after the first run)
    t_ours, ours = _median_time(lambda: allan_deviation(y, tau0, m).adev)
    t_np, ref = _median_time(lambda: numpy_oadev(y, tau0, m))
    print(f"n = {args.n}, {m.size} taus")
    print(f"imunav.noise (numba)  {t_ours:.3f} s")
    print(
        f"numpy slices          {t_np:.3f} s  ({t_np / t_ours:.1f} x)"
        f"   max rel diff {np.max(np.abs(ours / ref - 1)):.1e}"
    )
    try:
        import allantools
    except ImportError:
        print("allantools            not installed")
        return 0
    t_at, res = _median_time(lambda: allantools.oadev(y, rate=1.0 / tau0, data_type="freq", taus=m * tau0))
    print(
        f"allantools {allantools.__version__}  {t_at:.3f} s  ({t_at / t_ours:.1f} x)"
        f"   max rel diff {np.max(np.abs(np.asarray(res[1]) / ours - 1)):.1e} (taus {len(res[0])})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
