"""Loop closure of the x-io walks under one-at-a-time changes of the foot preset (docs/paper.md).

    .venv/bin/python bench/foot_sensitivity.py [DATA_DIR]     # default ../shared/data

Prints the markdown table of docs/paper.md "Foot-mounted walks": start-to-end distance, m, of
the short and long walk (the long walk's 7-period gap accepted, as ``--max-gap 10``). ~4 min on 2 cores.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from imunav import ImuLog, navigate, read
from imunav.presets import get_preset
from imunav.settings import NavSettings


def closure_m(log: ImuLog, method: str, settings: NavSettings, causal: bool = False) -> float:
    traj = navigate(log, method, settings, causal=causal)
    return float(np.linalg.norm(traj.pos_w_m[-1] - traj.pos_w_m[0]))


def _m(x: float) -> str:
    return f"{x:.3g}" if x < 1000 else f"{x:.0f}"


def main() -> None:
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[2] / "shared" / "data"
    warnings.simplefilter("ignore")
    logs = [read(data / "xio_gait_tracking_ngimu" / f"{w}_walk.csv") for w in ("short", "long")]
    foot = replace(get_preset("foot"), max_gap_periods=10.0)
    quad = {"rest_force_after_s": 1.0, "zero_rate_floor_radps": 1e-4, "gravity_floor_mps2": 0.005}
    #: (row label, change to the foot preset's eskf settings, change to its detector settings)
    eskf_rows: list[tuple[str, dict[str, Any], dict[str, Any]]] = [
        ("none (the preset: `eskf`, offline, RTS-smoothed)", {}, {}),
        ("velocity gate on (`rest_force_after_s` 1 s, the quadrotor's)", {"rest_force_after_s": 1.0}, {}),
        ("zero-rate floor 1e-4 rad/s (the quadrotor's)", {"zero_rate_floor_radps": 1e-4}, {}),
        ("zero-rate floor 0.01 rad/s", {"zero_rate_floor_radps": 0.01}, {}),
        ("zero-rate floor 0.2 rad/s", {"zero_rate_floor_radps": 0.2}, {}),
        ("no zero-rate update", {"zero_rate": False}, {}),
        ("rest-gravity floor 0.005 m/s² (the quadrotor's)", {"gravity_floor_mps2": 0.005}, {}),
        ("no rest-gravity update", {"rest_gravity": False}, {}),
        ("all three as the quadrotor's (the preset before)", quad, {}),
        ("no stillness test", {"still_test": False}, {}),
        ("turn-in-place updates on (`turn_rest`, the quadrotor's)", {"turn_rest": True}, {}),
        ("zero-velocity std 0.005 m/s (0.01)", {"zupt_std_mps": 0.005}, {}),
        ("zero-velocity std 0.02 m/s", {"zupt_std_mps": 0.02}, {}),
        ("covariance epoch 0.025 s (0.05)", {"cov_period_s": 0.025}, {}),
        ("covariance epoch 0.1 s", {"cov_period_s": 0.1}, {}),
        ("detector window 0.05 s (0.1)", {}, {"window_s": 0.05}),
        ("detector window 0.2 s", {}, {"window_s": 0.2}),
        ("detector gyro floor 0.1 rad/s (0.2)", {}, {"gyro_floor_radps": 0.1}),
        ("detector gyro floor 0.5 rad/s", {}, {"gyro_floor_radps": 0.5}),
        ("detector accel floor 0.5 m/s² (1)", {}, {"accel_floor_mps2": 0.5}),
        ("detector accel floor 2 m/s²", {}, {"accel_floor_mps2": 2.0}),
    ]
    rows = [
        (
            label,
            "eskf",
            replace(foot, eskf=replace(foot.eskf, **de), stationary=replace(foot.stationary, **ds)),
            False,
        )
        for label, de, ds in eskf_rows
    ]
    rows += [
        ("`kf-zvc` with the foot preset (its method before)", "kf-zvc", foot, False),
        ("causal (`Navigator`: no smoother)", "eskf", foot, True),
        ("`kf-zvc` causal", "kf-zvc", foot, True),
    ]
    print("| change from the foot preset | short walk | long walk |\n|---|---|---|")
    for label, method, settings, causal in rows:
        short, long = (closure_m(log, method, settings, causal) for log in logs)
        print(f"| {label} | {_m(short)} | {_m(long)} |", flush=True)


if __name__ == "__main__":
    main()
