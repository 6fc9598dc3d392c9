"""A/B of two revisions: navigate() offline/causal/raw/lpf rates and Navigator.update per sample.

Run it once per revision, alternately, in the same session (a shared VM's speed drifts; the
ratio of neighbouring runs is what to compare). For an older revision, from a worktree of it::

    git worktree add ../wt-old 30f8fd0
    PYTHONPATH=../wt-old/src .venv/bin/python bench/ab.py old
    .venv/bin/python bench/ab.py new

It uses only the API both sides have (``navigate``, ``Navigator.update_many``/``update``).
"""

from __future__ import annotations

import statistics
import sys
import time
import warnings

import numpy as np

from imunav.pipeline import navigate
from imunav.records import ImuLog
from imunav.streaming import Navigator


def _log(n: int = 1_000_000, rate_hz: float = 200.0) -> ImuLog:
    """10 s at rest, then every 20 s: 5 s at rest, 15 s of turning and accelerating."""
    rng = np.random.default_rng(0)
    t = np.arange(n) / rate_hz
    gyro = 0.002 * rng.standard_normal((n, 3))
    accel = np.array([0.0, 0.0, 9.81]) + 0.02 * rng.standard_normal((n, 3))
    moving = (t > 10) & ((t - 10) % 20 > 5)
    accel[moving, 0] += 0.5 * np.sin(t[moving])
    gyro[moving, 2] += 0.2 * np.cos(0.5 * t[moving])
    return ImuLog(t, gyro, accel)


def main() -> None:
    """Print one line per measurement, labelled with argv[1]."""
    label = sys.argv[1] if len(sys.argv) > 1 else "this"
    warnings.simplefilter("ignore")
    log = _log()
    n = len(log)
    for method, causal in (("kf-zvc", False), ("kf-zvc", True), ("raw", False), ("lpf", False)):
        navigate(log, method, causal=causal)  # compiled and warm
        rates = []
        for _ in range(9):
            t0 = time.perf_counter()
            navigate(log, method, causal=causal)
            rates.append(n / (time.perf_counter() - t0))
        mode = "causal" if causal else "offline"
        print(f"{label:8s} navigate {method:7s} {mode:8s} {statistics.median(rates) / 1e6:6.2f} M samples/s")
    head, m = 12_000, 40_000
    t, g, a = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    ts = t[head : head + m].tolist()
    rows_g = [np.array(row) for row in g[head : head + m]]
    rows_a = [np.array(row) for row in a[head : head + m]]
    per = []
    for _ in range(7):
        nav = Navigator("kf-zvc")
        nav.update_many(t[:head], g[:head], a[:head])
        update = nav.update
        t0 = time.perf_counter()
        for k in range(m):
            update(ts[k], rows_g[k], rows_a[k])
        per.append((time.perf_counter() - t0) / m * 1e6)
    print(f"{label:8s} Navigator.update per sample {statistics.median(per):.2f} us")


if __name__ == "__main__":
    main()
