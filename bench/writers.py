"""Writers vs readers: poses/s and peak memory of the TUM and csv writers next to the csv reader's rows/s.

Issue 11: with 10^7 rows, reading and navigating took 8 s, writing the TUM 95 s more and 8.4 GB.
The writers must keep up with the reader (>= 1e6 poses/s) with bounded memory. All rates are
measured in the same run on the same machine (a loaded shared VM gives other absolute figures,
the ratio is what to compare); peak memory is tracemalloc's peak of the allocations made during
the write (numpy arrays included), next to the size of the trajectory itself.

    python bench/writers.py --rows 1000000
"""

from __future__ import annotations

import argparse
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from imunav._floattext import format_rows
from imunav.readers import read
from imunav.records import Trajectory
from imunav.writers import write_csv, write_tum


def timed(fn: Callable[[], Any], repeat: int) -> tuple[float, float]:
    """(best seconds of ``repeat`` untraced runs, peak MB allocated during one traced run)."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return best, peak


def main() -> None:
    """Write an n-row IMU csv, read it, write an n-pose trajectory as TUM and csv; print rates."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=2, help="best of this many runs")
    args = ap.parse_args()
    n = args.rows
    rng = np.random.default_rng(0)
    t = 1.4e9 + np.arange(n) / 200.0
    gyro = 0.01 * rng.standard_normal((n, 3))
    accel = np.array([0.0, 0.0, 9.81]) + 0.05 * rng.standard_normal((n, 3))
    traj = Trajectory(
        t,
        np.cumsum(rng.normal(0, 1e-3, (n, 3)), axis=0),
        rng.normal(0, 0.1, (n, 3)),
        rng.uniform(-1, 1, (n, 3)),
        rng.random(n) < 0.3,
    )
    traj_mb = sum(a.nbytes for a in (traj.t_s, traj.pos_w_m, traj.vel_w_mps, traj.euler_rad)) / 1e6
    with tempfile.TemporaryDirectory() as tmp:
        imu = Path(tmp) / "imu.csv"
        with imu.open("wb") as fh:
            fh.write(b"t [s],gx [rad/s],gy [rad/s],gz [rad/s],ax [m/s^2],ay [m/s^2],az [m/s^2]\n")
            for chunk in format_rows(np.column_stack([t, gyro, accel]), ","):
                fh.write(chunk)
        read(imu)  # compile / warm the page cache
        write_tum(Trajectory(t[:10], traj.pos_w_m[:10], traj.vel_w_mps[:10], traj.euler_rad[:10],
                             traj.stationary[:10]), Path(tmp) / "warm.tum")  # fmt: skip
        runs: dict[str, tuple[float, float]] = {}
        for name, fn in (
            ("read csv", lambda: read(imu)),
            ("write tum", lambda: write_tum(traj, Path(tmp) / "t.tum")),
            ("write csv", lambda: write_csv(traj, Path(tmp) / "t.csv")),
        ):
            runs[name] = timed(fn, args.repeat)
        sizes = {
            k: (Path(tmp) / f).stat().st_size / 1e6
            for k, f in (("write tum", "t.tum"), ("write csv", "t.csv"))
        }
    read_rate = n / runs["read csv"][0]
    print(f"rows {n}, trajectory arrays {traj_mb:.0f} MB, imu csv {imu.name}")
    print(f"{'step':10s} {'s':>7s} {'rows/s':>10s} {'vs read':>8s} {'peak MB':>8s} {'file MB':>8s}")
    for name, (dt, peak) in runs.items():
        size = f"{sizes[name]:8.0f}" if name in sizes else f"{'':8s}"
        print(f"{name:10s} {dt:7.2f} {n / dt:10.3g} {n / dt / read_rate:8.2f} {peak:8.0f} {size}")


if __name__ == "__main__":
    main()
