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
    e, s = foot.eskf, foot.stationary
    rows: list[tuple[str, str, NavSettings, bool]] = [
        ("none (the preset: `eskf`, offline, RTS-smoothed)", "eskf", foot, False),
        (
            "velocity gate on (`rest_force_after_s` 1 s, the quadrotor's)",
            "eskf",
            replace(foot, eskf=replace(e, rest_force_after_s=1.0)),
            False,
        ),
        (
            "zero-rate floor 1e-4 rad/s (the quadrotor's)",
            "eskf",
            replace(foot, eskf=replace(e, zero_rate_floor_radps=1e-4)),
            False,
        ),
        (
            "zero-rate floor 0.01 rad/s",
            "eskf",
            replace(foot, eskf=replace(e, zero_rate_floor_radps=0.01)),
            False,
        ),
        (
            "zero-rate floor 0.2 rad/s",
            "eskf",
            replace(foot, eskf=replace(e, zero_rate_floor_radps=0.2)),
            False,
        ),
        ("no zero-rate update", "eskf", replace(foot, eskf=replace(e, zero_rate=False)), False),
        (
            "rest-gravity floor 0.005 m/s² (the quadrotor's)",
            "eskf",
            replace(foot, eskf=replace(e, gravity_floor_mps2=0.005)),
            False,
        ),
        ("no rest-gravity update", "eskf", replace(foot, eskf=replace(e, rest_gravity=False)), False),
        (
            "all three as the quadrotor's (the preset before)",
            "eskf",
            replace(
                foot,
                eskf=replace(e, rest_force_after_s=1.0, zero_rate_floor_radps=1e-4, gravity_floor_mps2=0.005),
            ),
            False,
        ),
        ("no stillness test", "eskf", replace(foot, eskf=replace(e, still_test=False)), False),
        (
            "zero-velocity std 0.005 m/s (0.01)",
            "eskf",
            replace(foot, eskf=replace(e, zupt_std_mps=0.005)),
            False,
        ),
        ("zero-velocity std 0.02 m/s", "eskf", replace(foot, eskf=replace(e, zupt_std_mps=0.02)), False),
        (
            "covariance epoch 0.025 s (0.05)",
            "eskf",
            replace(foot, eskf=replace(e, cov_period_s=0.025)),
            False,
        ),
        ("covariance epoch 0.1 s", "eskf", replace(foot, eskf=replace(e, cov_period_s=0.1)), False),
        ("detector window 0.05 s (0.1)", "eskf", replace(foot, stationary=replace(s, window_s=0.05)), False),
        ("detector window 0.2 s", "eskf", replace(foot, stationary=replace(s, window_s=0.2)), False),
        (
            "detector gyro floor 0.1 rad/s (0.2)",
            "eskf",
            replace(foot, stationary=replace(s, gyro_floor_radps=0.1)),
            False,
        ),
        (
            "detector gyro floor 0.5 rad/s",
            "eskf",
            replace(foot, stationary=replace(s, gyro_floor_radps=0.5)),
            False,
        ),
        (
            "detector accel floor 0.5 m/s² (1)",
            "eskf",
            replace(foot, stationary=replace(s, accel_floor_mps2=0.5)),
            False,
        ),
        (
            "detector accel floor 2 m/s²",
            "eskf",
            replace(foot, stationary=replace(s, accel_floor_mps2=2.0)),
            False,
        ),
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
