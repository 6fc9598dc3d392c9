"""make bench: samples/s of each stage and of navigate(), streaming rates, memory, cold start, files.

Ratios are against the plain numpy per-sample reference (tests/oracles/kalman.py, timed on a
slice and scaled) and against filterpy's KalmanFilter measured in the same run. Medians of
several runs; one core (numba kernels are single-threaded). ``--quick`` skips n = 1e7 and the
1-hour files.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from fastlogs import rest_motion_log  # noqa: E402
from imunav import bias, navbuffer, navloop, pipeline, runs, stationary, zvc  # noqa: E402
from imunav.calibrate import calibrate  # noqa: E402
from imunav.kalman import AccelKfSettings, GyroKfSettings, accel_noise, gyro_noise  # noqa: E402
from imunav.methods import get_method  # noqa: E402
from imunav.pipeline import navigate  # noqa: E402
from imunav.records import ImuLog, Trajectory  # noqa: E402
from imunav.settings import NavSettings  # noqa: E402
from imunav.streaming import Navigator  # noqa: E402
from oracles.kalman import accel_kf_reference, gyro_kf_reference  # noqa: E402
from oracles.staged import navigate_oracle  # noqa: E402


def median_time(fn: Callable[[], Any], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def rate(n: int, seconds: float) -> str:
    return f"{n / seconds / 1e6:9.2f} M/s"


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"


def stages(log: ImuLog, repeat: int) -> dict[str, float]:
    """Seconds per stage of the offline path (as imunav.pipeline._offline runs them)."""
    s = NavSettings()
    m = get_method("kf-zvc")
    t, g, a = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    n = t.size
    calib = calibrate(log)
    cal_hi = int(np.searchsorted(t, calib.stop_s, side="right"))
    w = stationary.window_samples(t, s.stationary.window_s)
    dp = stationary.detector_params(calib, s.stationary, w)
    raw = np.empty(n, dtype=bool)
    still = np.empty(n, dtype=bool)
    outs = pipeline._Outputs(n, False)
    knots: list[Any] = []

    def detect() -> None:
        stationary.detect_kernel(
            stationary.detector_token(s.stationary), g, a, dp, stationary.detector_state(w), raw
        )

    def mask() -> None:
        runs.centre_mask_kernel(raw, w, 200, cal_hi, still)

    def knots_() -> None:
        knots[:] = bias.bias_knots(t, g, still, 500, w // 2)

    def filters() -> None:
        bounds = runs.run_bounds(still)
        tilts = runs.run_tilts(a, bounds)
        buf = pipeline._buffer(
            calib, m, s, window=w, min_len=200, cal_hi=cal_hi, rate_hz=1000.0, zvc_window=300
        )
        navloop.offline_kernel(
            navbuffer.method_token(m, s, detector=False),
            buf,
            t,
            g,
            a,
            still,
            knots[0],
            knots[1],
            np.ascontiguousarray(bounds[:, 1]),
            tilts,
            *outs.per_sample(),
        )

    def detrend() -> None:
        zvc.detrend_kernel(t, still, outs.vel_w.copy(), outs.pos_w, s.zvc.max_detrend_s)

    def record() -> None:
        Trajectory(
            t,
            outs.pos_w,
            outs.vel_w,
            outs.euler_rad,
            still,
            gyro_bias_b_radps=outs.gyro_bias_b,
            accel_bias_w_mps2=outs.accel_bias_w,
        )

    res = {"calibrate (static period)": median_time(lambda: calibrate(log), repeat)}
    for name, fn in (
        ("A  Alg. 1 detector (trailing)", detect),
        ("   centre + short runs", mask),
        ("   gyro bias knots", knots_),
        ("B  filters + rotation (fused)", filters),
        ("C  ZVC + detrend + position", detrend),
        ("   Trajectory record (validation)", record),
    ):
        fn()
        res[name] = median_time(fn, repeat)
    return res


def reference_rate(n: int = 3000) -> float:
    """Samples/s of the numpy per-sample reference of both filter triples."""
    log = rest_motion_log(n + 3000, seed=2)
    calib = calibrate(log)
    sl = slice(3000, 3000 + n)
    t, rate_b = log.t_s[sl], log.gyro_b_radps[sl] - calib.gyro_bias_b_radps
    still = np.zeros(n, dtype=bool)
    still[::3] = True
    r_meas, P0 = gyro_noise(calib, GyroKfSettings())
    r_pos, P0a = accel_noise(calib, AccelKfSettings())
    t0 = time.perf_counter()
    gyro_kf_reference(
        t,
        rate_b,
        np.zeros((n, 2)),
        still,
        use_updates=True,
        tilt_from_gravity=True,
        gamma=1e-9,
        r_meas=r_meas,
        angle0=calib.euler0_rad,
        P0=P0,
    )
    accel_kf_reference(
        t, log.accel_b_mps2[sl], still, use_updates=True, beta=0.00617, r_pos=r_pos, r_zupt=1e-6, P0=P0a
    )
    return n / (time.perf_counter() - t0)


def filterpy_rate(n: int = 20_000) -> float | None:
    """Samples/s of ONE filterpy 3-state KalmanFilter (predict + update per sample) in a Python loop."""
    try:
        from filterpy.kalman import KalmanFilter
    except ImportError:
        return None
    dt = 1e-3
    kf = KalmanFilter(dim_x=3, dim_z=1, dim_u=1)
    kf.F = np.array([[1.0, dt, -0.5 * dt * dt], [0.0, 1.0, -dt], [0.0, 0.0, 1.0]])
    kf.B = np.array([[0.5 * dt * dt], [dt], [0.0]])
    kf.H = np.array([[1.0, 0.0, 0.0]])
    kf.Q *= 0.00617
    kf.R *= 1e-3
    z = np.random.default_rng(0).normal(size=n)
    t0 = time.perf_counter()
    for k in range(n):
        kf.predict(u=z[k])
        kf.update(z[k])
    return n / (time.perf_counter() - t0)


def peak_memory_ratio(log: ImuLog) -> float:
    navigate(log, "kf-zvc")
    tracemalloc.start()
    tracemalloc.reset_peak()
    traj = navigate(log, "kf-zvc")
    _cur, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del traj
    inputs = log.t_s.nbytes + log.gyro_b_radps.nbytes + log.accel_b_mps2.nbytes
    return peak / inputs


def streaming(log: ImuLog, chunk: int, repeat: int) -> float:
    t, g, a = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    nav = Navigator("kf-zvc")
    nav.update_many(t[:12_000], g[:12_000], a[:12_000])  # calibrated
    n = t.size - 12_000

    def run() -> None:
        nv = Navigator("kf-zvc")
        nv.update_many(t[:12_000], g[:12_000], a[:12_000])
        t_run = time.perf_counter()
        for lo in range(12_000, t.size, chunk):
            nv.update_many(t[lo : lo + chunk], g[lo : lo + chunk], a[lo : lo + chunk])
        times.append(time.perf_counter() - t_run)

    times: list[float] = []
    for _ in range(repeat):
        run()
    return n / statistics.median(times)


def per_sample(log: ImuLog, n: int = 200_000, repeat: int = 3) -> float:
    t, g, a = log.t_s, log.gyro_b_radps, log.accel_b_mps2
    rows_g = [np.array(row) for row in g[12_000 : 12_000 + n]]
    rows_a = [np.array(row) for row in a[12_000 : 12_000 + n]]
    ts = t[12_000 : 12_000 + n].tolist()
    rates = []
    for _ in range(repeat):
        nav = Navigator("kf-zvc")
        nav.update_many(t[:12_000], g[:12_000], a[:12_000])
        update = nav.update
        t0 = time.perf_counter()
        for k in range(len(ts)):
            update(ts[k], rows_g[k], rows_a[k])
        rates.append(len(ts) / (time.perf_counter() - t0))
    return statistics.median(rates)


def cold_start() -> tuple[float, float]:
    """Seconds for `imunav run` on a small EuRoC file: empty numba cache, then warm cache."""
    with tempfile.TemporaryDirectory() as tmp:
        from imunav.writers import write_euroc_imu

        path = Path(tmp) / "imu0.csv"
        write_euroc_imu(rest_motion_log(20_000, 200.0, seed=3), path)
        # imunav keeps its numba cache under $IMUNAV_CACHE_DIR (see imunav._numba): an empty one is cold
        env = {**os.environ, "IMUNAV_CACHE_DIR": str(Path(tmp) / "numba-cache")}
        exe = str(Path(sys.executable).parent / "imunav")
        times = []
        for _ in range(2):
            t0 = time.perf_counter()
            subprocess.run(
                [exe, "run", str(path), "-o", str(Path(tmp) / "out.tum")],
                env=env,
                check=True,
                capture_output=True,
            )
            times.append(time.perf_counter() - t0)
        return times[0], times[1]


def write_ros2_bag(log: ImuLog, path: Path) -> None:
    """A ROS 2 (sqlite3) bag of sensor_msgs/Imu: one message serialised, then patched per sample."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    ty = store.types
    v3, quat = ty["geometry_msgs/msg/Vector3"], ty["geometry_msgs/msg/Quaternion"]
    cov = np.zeros(9)
    sentinel = (1.2345e-3, 2.3456e-3, 3.4567e-3, 4.5678e-3, 5.6789e-3, 6.789e-3)
    header = ty["std_msgs/msg/Header"](
        stamp=ty["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="imu"
    )
    msg = ty["sensor_msgs/msg/Imu"](
        header=header,
        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=cov,
        angular_velocity=v3(x=sentinel[0], y=sentinel[1], z=sentinel[2]),
        angular_velocity_covariance=cov,
        linear_acceleration=v3(x=sentinel[3], y=sentinel[4], z=sentinel[5]),
        linear_acceleration_covariance=cov,
    )
    raw = bytearray(store.serialize_cdr(msg, "sensor_msgs/msg/Imu"))
    offs = [raw.find(np.float64(v).tobytes()) for v in sentinel]
    stamp_off = raw.find(np.array([1, 2], dtype="<i4").tobytes())
    n = log.t_s.size
    stamp_ns = np.round(log.t_s * 1e9).astype(np.int64) + 1_700_000_000 * 10**9
    table = np.tile(np.frombuffer(bytes(raw), dtype=np.uint8), (n, 1))
    table[:, stamp_off : stamp_off + 4] = (stamp_ns // 10**9).astype("<i4").view(np.uint8).reshape(n, 4)
    table[:, stamp_off + 4 : stamp_off + 8] = (stamp_ns % 10**9).astype("<u4").view(np.uint8).reshape(n, 4)
    values = np.concatenate((log.gyro_b_radps, log.accel_b_mps2), axis=1)
    for j, off in enumerate(offs):
        table[:, off : off + 8] = values[:, j].astype("<f8").view(np.uint8).reshape(n, 8)
    with Writer(path, version=9) as writer:
        conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        for k in range(n):
            writer.write(conn, int(stamp_ns[k]), table[k].tobytes())


def files_step() -> None:
    try:
        from imunav.readers import read
    except ImportError:
        print("files: skipped: readers not available")
        return
    from imunav.writers import write_euroc_imu

    log = rest_motion_log(3_600_000, 1000.0, seed=8)  # 1 hour at 1 kHz
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = Path(tmp) / "imu0" / "data.csv"
        csv_path.parent.mkdir()
        write_euroc_imu(log, csv_path)
        bag_path = Path(tmp) / "bag"
        t0 = time.perf_counter()
        write_ros2_bag(log, bag_path)
        print(
            f"files: 1 h at 1 kHz ({log.t_s.size} samples); "
            f"ROS 2 bag written in {time.perf_counter() - t0:.1f} s"
        )
        for name, path in (("EuRoC csv", csv_path), ("ROS 2 bag", bag_path)):
            t_read = median_time(lambda p=path: read(p), 3)  # type: ignore[misc]
            t_all = median_time(lambda p=path: navigate(read(p), "kf-zvc"), 3)  # type: ignore[misc]
            ok = "OK" if t_all < 2.0 else "over the 2 s target"
            print(f"  {name:10s} read {t_read:6.2f} s   read+navigate {t_all:6.2f} s   ({ok})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="skip n = 1e7 and the 1-hour files")
    args = parser.parse_args()
    print(f"machine: {machine()}")
    small = rest_motion_log(50_000, seed=1)
    navigate(small, "kf-zvc")
    navigate(small, "kf-zvc", causal=True)  # compile / load the numba cache
    ref = reference_rate()
    fp = filterpy_rate()
    staged_n = 20_000
    staged = staged_n / median_time(lambda: navigate_oracle(rest_motion_log(staged_n, seed=1)), 1)
    print(f"numpy per-sample reference (both filter triples): {ref / 1e3:8.1f} k samples/s")
    if fp is None:
        print("filterpy: not installed (pip install -r bench/requirements.txt)")
    else:
        print(
            f"filterpy KalmanFilter, one 3-state filter:       {fp / 1e3:8.1f} k samples/s "
            f"(six per IMU sample: {fp / 6e3:.1f} k/s)"
        )
    print(f"staged numpy/scipy oracle (tests/oracles):       {staged / 1e3:8.1f} k samples/s")
    sizes = [100_000, 1_000_000] if args.quick else [100_000, 1_000_000, 10_000_000]
    for n in sizes:
        log = rest_motion_log(n, seed=1)
        repeat = 5 if n <= 1_000_000 else 3
        print(f"\nn = {n:.0e} samples ({(log.t_s.nbytes + 6 * 8 * n) / 1e6:.0f} MB input)")
        for name, sec in stages(log, repeat).items():
            print(f"  {name:36s} {rate(n, sec)}")
        t_nav = median_time(lambda lg=log: navigate(lg, "kf-zvc"), repeat)  # type: ignore[misc]
        t_causal = median_time(lambda lg=log: navigate(lg, "kf-zvc", causal=True), repeat)  # type: ignore[misc]
        nav_rate = n / t_nav
        vs_fp = f", x{nav_rate / (fp / 6):,.0f} vs filterpy (6 filters)" if fp else ""
        print(
            f"  {'navigate(log)  [kf-zvc, offline]':36s} {rate(n, t_nav)}   "
            f"x{nav_rate / ref:,.0f} vs numpy reference{vs_fp}"
        )
        print(f"  {'navigate(log, causal=True)':36s} {rate(n, t_causal)}")
        for meth in ("raw", "lpf", "kf"):
            t_m = median_time(lambda lg=log, mm=meth: navigate(lg, mm), repeat)  # type: ignore[misc]
            print(f"  {f'navigate(log, {meth!r})':36s} {rate(n, t_m)}")
        print(f"  {'Navigator.update_many, 1000/chunk':36s} {streaming(log, 1000, 3) / 1e6:9.2f} M/s")
        print(f"  {'Navigator.update_many, 100k/chunk':36s} {streaming(log, 100_000, 3) / 1e6:9.2f} M/s")
        print(f"  peak memory during navigate(): {peak_memory_ratio(log):.2f} x the input arrays")
        if n == 1_000_000:
            print(f"  {'Navigator.update, per sample':36s} {per_sample(log) / 1e3:9.0f} k/s (from Python)")
        del log
    cold, warm = cold_start()
    print(
        f"\n`imunav run` on a 20 000-sample EuRoC file: cold numba cache {cold:.2f} s, "
        f"warm cache {warm:.2f} s (make setup fills the cache once: python -m imunav.warmup)"
    )
    if args.quick:
        print("files: skipped (--quick)")
    else:
        files_step()


if __name__ == "__main__":
    main()
