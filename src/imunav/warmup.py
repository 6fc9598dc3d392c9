"""Compile every numba kernel once, into the on-disk cache (``make setup`` runs it).

``python -m imunav.warmup`` reads a small generated EuRoC file and ROS 2 bag, navigates with every
method, offline and causal, and through the streaming navigator, so that the first real
``imunav run`` finds the machine code cached instead of compiling for several seconds.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np


def _say(what: str) -> None:
    print(f"imunav: compiling {what} ...", flush=True)


def warm_up() -> float:
    """Compile the kernels; return the seconds it took."""
    from dataclasses import replace

    from imunav.kalman import GyroKfSettings
    from imunav.methods import METHODS
    from imunav.pipeline import navigate
    from imunav.readers import read
    from imunav.settings import NavSettings
    from imunav.sim import simulate
    from imunav.stationary import StationarySettings
    from imunav.streaming import Navigator
    from imunav.writers import write_euroc_imu, write_ros2_bag
    from imunav.zvc import ZvcSettings

    t0 = time.perf_counter()
    _say("the simulator and the readers (csv, ROS 2 bag)")
    log, _truth = simulate("quad-translation", rate_hz=100.0, seed=0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "imu0.csv"
        write_euroc_imu(log, path)
        read(write_ros2_bag(log.slice(0, 50), Path(tmp) / "bag"))  # the sqlite3 bag kernels
        log = read(path)
    _say("the navigation pipeline, every method offline and causal (the longest step, 3-25 min on 2 cores)")
    for name in METHODS:
        navigate(log, name)
        navigate(log, name, causal=True)
    literal = replace(NavSettings(), zvc=ZvcSettings(mode="literal"))
    navigate(log, "kf-zvc", literal, intermediates=True)
    navigate(log, "kf-zvc", literal, causal=True, intermediates=True)
    aided = replace(NavSettings(), gyro_kf=GyroKfSettings(motion_gravity=True))  # --motion-gravity
    navigate(log, "kf-zvc", aided)
    navigate(log, "kf-zvc", aided, causal=True)
    _say("the statistical rest detectors (--detector shoe/ared/mag/mbgtd) for kf-zvc and eskf")
    skog = NavSettings(stationary=StationarySettings(detector="shoe"))
    for name in ("kf-zvc", "eskf"):
        navigate(log, name, skog)
        navigate(log, name, skog, causal=True)
    _say("the streaming navigator")
    for name in ("kf-zvc", "eskf"):
        # the caller's read-only arrays (a log's), and fresh writable ones (a live link's): numba
        # compiles each kind once, and a first compile inside a live stream would drop packets
        for row in (np.asarray, np.array):  # a view of the log's arrays; fresh copies
            t, w, f = (row(a) for a in (log.t_s, log.gyro_b_radps, log.accel_b_mps2))
            nav = Navigator(name)
            nav.update_many(t[:300], w[:300], f[:300])
            for k in range(300, 320):
                nav.update(float(t[k]), row(w[k]), row(f[k]))
    return time.perf_counter() - t0


def main() -> int:
    """Entry point of ``python -m imunav.warmup``."""
    print(f"imunav: numba kernels compiled and cached in {warm_up():.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
