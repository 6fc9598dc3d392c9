"""Batch throughput on Dask: the same inputs with 1 and with 2 worker processes, in one run.

``python bench/batch.py [--logs 24] [--samples 60000] [--repeat 3]`` writes the logs (EuRoC csv
and MAVLink tlogs, 1 kHz) into a temporary folder, starts a LocalCluster of 1 worker and one of 2,
warms each worker (imports, numba kernels loaded from the cache), and times ``run_batch`` over
all logs into a fresh output folder, alternating the two clusters: logs per second, median of
``--repeat`` runs each, and the ratio 2 workers / 1 worker. Cluster start-up is not in the
timing (a long batch pays it once). The issue asks for >= 1.6x on 2 cores; the load average
printed says how much of the machine other processes took meanwhile, and the worker CPU seconds
per log and the share of the workers' time spent in tasks say whether the second worker adds
overhead (it should not: same CPU per log, both busy) or only lacks a free core.
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
# the workers (spawned processes) import the synthetic-log helpers of tests/ too
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "tests"), os.environ.get("PYTHONPATH")]))

from fastlogs import rest_motion_log  # noqa: E402
from imunav.apps.batch import run_batch  # noqa: E402
from imunav.writers import write_euroc_imu  # noqa: E402
from mavlogs import float32_log, imu_packets, write_tlog  # noqa: E402


def make_inputs(folder: Path, n_logs: int, n_samples: int) -> list[str]:
    """Half EuRoC csv, half HIGHRES_IMU tlogs, each ``n_samples`` at 1 kHz."""
    paths = []
    for k in range(n_logs):
        log = rest_motion_log(n_samples, 1000.0, seed=k)
        if k % 2:
            p = write_tlog(folder / f"flight{k:03d}.tlog", imu_packets(float32_log(log))[0], rate_hz=1000.0)
        else:
            p = write_euroc_imu(log, folder / f"flight{k:03d}.csv")
        paths.append(str(p))
    return paths


def _warm(folder: str) -> None:
    """On a worker: read, navigate and write one csv and one tlog (loads the numba cache, imports)."""
    from imunav import navigate, read, write

    for path in sorted(Path(folder).iterdir())[:2]:
        write(navigate(read(path)), Path(folder).parent / f"warm-{os.getpid()}-{path.name}.tum")


def _cpu_s() -> float:
    return time.process_time()


def _batch(inputs: list[str], client: object, address: str, out: Path) -> tuple[float, float, float]:
    """One timed batch: (logs/s, worker CPU s per log, share of worker time spent in tasks)."""
    cpu0 = client.run(_cpu_s)  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    result = run_batch(inputs, out, scheduler=address, progress=None)
    wall = time.perf_counter() - t0
    cpu1 = client.run(_cpu_s)  # type: ignore[attr-defined]
    if result.failed:
        raise SystemExit(f"{result.failed} inputs failed: see {out / 'summary.md'}")
    cpu = sum(cpu1[k] - cpu0[k] for k in cpu0)
    busy = sum(float(r["wall_s"]) for r in result.table.sorted_rows()) / (len(cpu0) * wall)
    return len(inputs) / wall, cpu / len(inputs), busy


def throughputs(inputs: list[str], repeat: int, tmp: Path) -> dict[int, list[float]]:
    """Logs per second with 1 and 2 workers: two LocalClusters, their batches interleaved.

    Interleaving (1, 2, 1, 2, ...) spreads the load that other processes put on the shared
    machine over both counts instead of favouring whichever ran in the quieter minutes.
    """
    from dask.distributed import Client, LocalCluster

    rates: dict[int, list[float]] = {1: [], 2: []}
    opts: dict[str, Any] = {"threads_per_worker": 1, "dashboard_address": None, "silence_logs": logging.ERROR}
    with (
        LocalCluster(n_workers=1, **opts) as c1,
        LocalCluster(n_workers=2, **opts) as c2,
        Client(c1) as k1,
        Client(c2) as k2,
    ):
        folder = str(Path(inputs[0]).parent)
        k1.run(_warm, folder)
        k2.run(_warm, folder)
        for r in range(repeat):
            for workers, cluster, client in ((1, c1, k1), (2, c2, k2)):
                rate, cpu, busy = _batch(
                    inputs, client, cluster.scheduler_address, tmp / f"out-w{workers}-r{r}"
                )
                rates[workers].append(rate)
                print(
                    f"  run {r + 1}, {workers} worker(s): {rate:.3f} logs/s, {cpu:.3f} worker CPU s per log,"
                    f" workers in tasks {100 * busy:.0f} % of the time",
                    flush=True,
                )
    return rates


def main() -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--logs", type=int, default=24, help="number of logs (default 24)")
    ap.add_argument("--samples", type=int, default=60_000, help="samples per log at 1 kHz (default 60000)")
    ap.add_argument("--repeat", type=int, default=3, help="batches per worker count (default 3)")
    args = ap.parse_args()
    print(f"cpus {os.cpu_count()}, load average before {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        (tmp / "in").mkdir()
        inputs = make_inputs(tmp / "in", args.logs, args.samples)
        print(f"{len(inputs)} logs of {args.samples} samples (csv + tlog)")
        rates = throughputs(inputs, args.repeat, tmp)
    one, two = statistics.median(rates[1]), statistics.median(rates[2])
    print(f"load average after {os.getloadavg()}")
    pairs = [b / a for a, b in zip(rates[1], rates[2], strict=True)]
    print("ratio of each interleaved pair: " + ", ".join(f"{p:.2f}" for p in pairs))
    print(f"median throughput: 1 worker {one:.2f} logs/s, 2 workers {two:.2f} logs/s, ratio {two / one:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
