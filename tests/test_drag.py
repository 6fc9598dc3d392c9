"""Rotor-drag aiding (issue 10): the model file, the fit on simulated flights, the filter, streaming."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import feed_in_chunks
from imunav.drag import DragModel, read_drag_yaml, write_drag_yaml
from imunav.dragfit import check_drag, fit_drag
from imunav.errors import CalibrationError, SettingsError
from imunav.evaluate import evaluate
from imunav.kalman.eskf import EskfSettings
from imunav.pipeline import navigate
from imunav.records import GroundTruth, ImuLog
from imunav.settings import NavSettings
from imunav.sim import simulate
from imunav.sim.errors import SensorErrors
from imunav.streaming import Navigator

#: One airframe for every simulated flight here: drag, lever arm and rotor frame fixed, paths drawn.
AIRFRAME = {
    "drag_per_s": (0.24, 0.16),
    "lever_arm_m": (0.05, -0.04, 0.09),
    "rotor_rotvec_rad": (0.02, -0.03, 0.4),
}
#: The sensor is mounted exactly (the sim draws a mounting misalignment per seed otherwise, which
#: would rotate the rotor axes in the IMU frame from one flight to the next).
MEMS_MOUNTED = SensorErrors(mounting_max_rad=0.0)


@cache
def _flight(seed: int, clean: bool = False, duration_s: float = 60.0) -> tuple[ImuLog, GroundTruth]:
    errors = SensorErrors.clean() if clean else MEMS_MOUNTED
    return simulate(
        "quad-drag-flight", seed=seed, rate_hz=200.0, errors=errors, duration_s=duration_s, **AIRFRAME
    )


def _true_axes() -> np.ndarray:
    return Rotation.from_rotvec(AIRFRAME["rotor_rotvec_rad"]).as_matrix()


def test_yaml_round_trip(tmp_path: Path) -> None:
    model = DragModel(
        drag_per_s=np.array([0.21, 0.13]),
        rotor_axes_b=Rotation.from_rotvec([0.3, -0.2, 1.0]).as_matrix(),
        lever_arm_b_m=np.array([0.02, 0.01, 0.1]),
        drag_std_mps2=0.11,
        vehicle="hexacopter 'A'",
        fit={"r2_xy": [0.5, np.float64(0.2)], "nested": {"flight_s": 12.0}},
    )
    back = read_drag_yaml(write_drag_yaml(model, tmp_path / "drag.yaml"))
    # written with 9 significant digits: the rotation stays orthonormal to ~1e-9
    np.testing.assert_allclose(back.drag_per_s, model.drag_per_s, rtol=1e-8)
    np.testing.assert_allclose(back.rotor_axes_b, model.rotor_axes_b, atol=1e-8)
    np.testing.assert_allclose(back.lever_arm_b_m, model.lever_arm_b_m, atol=1e-10)
    assert back.drag_std_mps2 == pytest.approx(0.11)
    assert back.vehicle == model.vehicle
    assert back.fit["nested"] == {"flight_s": 12.0}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("drag_per_s: [0.2, -0.1]\n", "drag_per_s must be in"),
        ("drag_per_s: [0.2]\n", "2 finite numbers"),
        ("drag_per_s: [0.2, 0.1]\nrotor_axes_b: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n", "rotation"),
        ("drag_per_s: [0.2, 0.1]\nlever_arm_b_m: [0, 0, 5]\n", "beyond 2 m"),
        ("drag_per_s: [0.2, 0.1]\ndrag_std: 0.1\n", "unknown drag model keys"),
        ("drag_per_s: [0.2, 0.1]\ndrag_std_mps2: yes\n", "must be a number"),
        ("- 1\n- 2\n", "expected a YAML mapping"),
        ("drag_per_s: [0.2, 0.1\n", "not valid YAML"),
        ("drag_per_s: [0.2, 0.1]\nrotor_axes_b: abc\n", "rotor_axes_b must be 9 numbers"),
        ("drag_per_s: [0.2, 0.1]\nrotor_axes_b: [[1, 0], [0, 1, 0]]\n", "rotor_axes_b must be 9 numbers"),
    ],
)
def test_bad_yaml_is_refused(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "drag.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SettingsError, match=message) as err:
        read_drag_yaml(path)
    assert "\n" not in str(err.value)  # one line at the command line


def test_vehicle_names_survive_the_file(tmp_path: Path) -> None:
    for name in ['it\'s "x"', "back\\slash: and # hash", ""]:
        model = DragModel(drag_per_s=np.array([0.2, 0.1]), vehicle=name)
        assert read_drag_yaml(write_drag_yaml(model, tmp_path / "d.yaml")).vehicle == name


def test_fit_recovers_the_simulated_airframe_exactly_without_sensor_errors() -> None:
    log, truth = _flight(3, clean=True)
    model = fit_drag(log, truth)
    # clean readings: what remains is the block averaging (alpha by central differences of
    # 0.05 s block means) -- 0.1 % on mu, a few mm on the lever arm
    np.testing.assert_allclose(model.drag_per_s, AIRFRAME["drag_per_s"], rtol=2e-3)
    np.testing.assert_allclose(model.lever_arm_b_m, AIRFRAME["lever_arm_m"], atol=0.006)
    axes = _true_axes()
    assert np.degrees(np.arccos(model.thrust_axis_b @ axes[:, 2])) < 0.05
    assert np.degrees(np.arccos(model.rotor_axes_b[:, 0] @ axes[:, 0])) < 0.5
    assert min(model.fit["r2_xy"]) > 0.999


def test_fit_recovers_the_simulated_airframe_with_mems_errors() -> None:
    log, truth = _flight(4)
    model = fit_drag(log, truth)
    # MEMS: accelerometer bias 0.04 m/s^2 (its in-plane part is the fitted offset; along the
    # thrust axis it tilts the axis by ~0.04 / g = 0.2 deg), scale 0.2 % and 0.1 deg axis
    # misalignment, noise 0.02 m/s^2 per sample (0.002 per block mean)
    np.testing.assert_allclose(model.drag_per_s, AIRFRAME["drag_per_s"], rtol=0.02)
    np.testing.assert_allclose(model.lever_arm_b_m, AIRFRAME["lever_arm_m"], atol=0.015)
    assert np.degrees(np.arccos(model.thrust_axis_b @ _true_axes()[:, 2])) < 0.6
    # the same airframe on another flight: the model predicts its rotor-plane force
    check = check_drag(model, *_flight(5))
    assert min(check["r2_xy"]) > 0.99


def test_fit_refuses_a_log_without_flight() -> None:
    log, truth = simulate("paper-static", duration_s=30.0, rate_hz=100.0, seed=1)
    with pytest.raises(CalibrationError, match="airborne"):
        fit_drag(log, truth)


def _settings(model: DragModel | None, vertical: float | None = None) -> NavSettings:
    return NavSettings(eskf=EskfSettings(drag=model, vertical_prior_mps=vertical))


def test_drag_bounds_the_drift_of_a_flight_that_never_rests() -> None:
    # fitted on one flight, flown on another (same airframe); the flight rests only before take-off
    model = fit_drag(*_flight(6))
    log, truth = _flight(7, duration_s=120.0)
    free = evaluate(navigate(log, "eskf", settings=_settings(None)), truth)
    aided_traj = navigate(log, "eskf", settings=_settings(model))
    aided = evaluate(aided_traj, truth)
    # without drag, the velocity error of a tilt or bias grows unchecked (~30-50 m at +30 s over
    # seeds 0-3); with drag the horizontal velocity is measured every epoch, and what is left is the
    # vertical channel (unobservable from drag) and the bias/tilt ambiguity
    assert free.error_after(60.0) > 40.0
    assert aided.error_after(60.0) < 0.25 * free.error_after(60.0)
    assert aided.vel_h_rmse_mps < 0.5
    assert aided.tilt_rmse_deg < 0.6 < free.tilt_rmse_deg
    updates = aided_traj.meta["eskf_updates"]
    assert updates["takeoffs"] == 1
    assert updates["drag_accepted"] > 0.9 * (updates["drag_accepted"] + updates["drag_rejected"])
    assert "rotor drag" in aided_traj.meta["aiding"]
    # the drag-aided flight counts as aided: valid, not "unaided since take-off"
    assert aided_traj.unaided_s is not None
    assert aided_traj.unaided_s.max() < 1.0


def test_rejected_drag_does_not_count_as_aided() -> None:
    # a model that contradicts the flight (mu 5 per s, 1 mm/s^2 noise) and no forcing: every drag
    # update is refused by the gate, so the flight is as unaided as without drag
    wrong = DragModel(drag_per_s=np.array([5.0, 5.0]), drag_std_mps2=0.001)
    s = NavSettings(eskf=EskfSettings(drag=wrong, rest_force_after_s=np.inf))
    traj = navigate(_flight(8)[0], "eskf", causal=True, settings=s)
    updates = traj.meta["eskf_updates"]
    assert updates["drag_rejected"] > 10 * updates["drag_accepted"]
    assert traj.unaided_s is not None
    assert traj.unaided_s.max() > 30.0  # the 60 s flight after take-off


def test_without_drag_nothing_changes() -> None:
    # the flight-phase bookkeeping runs always; without drag or a vertical prior it must not touch
    # the estimate: compare against the same settings with the aiding switched off another way
    log, _truth = _flight(8)
    base = navigate(log, "eskf", causal=True)
    never = navigate(log, "eskf", causal=True, settings=NavSettings(eskf=EskfSettings(ground_switch_s=1e9)))
    np.testing.assert_array_equal(base.pos_w_m, never.pos_w_m)
    np.testing.assert_array_equal(base.euler_rad, never.euler_rad)
    assert base.meta["eskf_updates"]["takeoffs"] == 1
    assert never.meta["eskf_updates"]["takeoffs"] == 0


@pytest.mark.parametrize("vertical", [None, 0.5])
def test_navigator_with_drag_equals_batch_causal(vertical: float | None) -> None:
    model = fit_drag(*_flight(6))
    log, _truth = _flight(9)
    s = _settings(model, vertical)
    ref = navigate(log, "eskf", causal=True, settings=s)
    parts = feed_in_chunks(Navigator("eskf", s), log, 3, 4000)
    pos = np.concatenate([p.pos_w_m for p in parts])
    unaided = np.concatenate([p.unaided_s for p in parts])
    done = np.concatenate([p.calibrated for p in parts])
    # the same kernels on the same samples: bit for bit
    np.testing.assert_array_equal(pos[done], ref.pos_w_m[done])
    np.testing.assert_array_equal(unaided[done], ref.unaided_s[done])  # type: ignore[index]


def test_cli_calibrate_then_fly_with_drag(tmp_path: Path) -> None:
    from imunav.sim.io import write_simulation
    from test_cli import assert_one_line_error, run

    fit_dir, fly_dir = tmp_path / "fit", tmp_path / "fly"
    write_simulation(*_flight(6), fit_dir)
    write_simulation(*_flight(9), fly_dir)
    drag = tmp_path / "drag.yaml"
    cal = run(
        "calibrate-drag",
        fit_dir / "imu0.csv",
        "--truth",
        fit_dir / "truth.tum",
        "-o",
        drag,
        "--check",
        fly_dir / "imu0.csv",
        "--check-truth",
        fly_dir / "truth.tum",
        "--vehicle",
        "sim",
    )
    assert cal.returncode == 0, cal.stderr
    for word in ("mu_x, mu_y", "thrust axis", "lever arm", "R^2", "check", "wrote"):
        assert word in cal.stdout
    model = read_drag_yaml(drag)
    np.testing.assert_allclose(model.drag_per_s, AIRFRAME["drag_per_s"], rtol=0.03)
    assert model.fit["check"]["r2_xy"][0] > 0.99
    fly = run(
        "run",
        fly_dir / "imu0.csv",
        "--drag",
        drag,
        "--vertical-prior",
        "0.5",
        "-o",
        tmp_path / "t.csv",
        "--summary",
        tmp_path / "s.json",
    )
    assert fly.returncode == 0, fly.stderr
    assert "rotor drag" in fly.stdout
    assert "vertical-speed prior (0.5 m/s)" in fly.stdout
    assert "flight     1 take-off(s)" in fly.stdout
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["method"] == "eskf"
    assert summary["flight"]["drag_accepted"] > 100
    assert (tmp_path / "t.csv").read_text().splitlines()[0].endswith(",valid,vel_std_mps")
    plain = run("run", fly_dir / "imu0.csv", "-o", tmp_path / "p.csv")
    assert plain.returncode == 0, plain.stderr
    assert "flight " not in plain.stdout  # no flight aiding asked for: no flight line
    # refusals: one line, exit 2
    log = fly_dir / "imu0.csv"
    assert_one_line_error(
        run("run", log, "--drag", drag, "--method", "kf-zvc"), "need the error-state filter"
    )
    assert_one_line_error(run("run", log, "--drag", tmp_path / "none.yaml"), "no such file")
    bad = tmp_path / "bad.yaml"
    bad.write_text("drag_per_s: [0.2, 0]\n", encoding="utf-8")
    assert_one_line_error(run("run", log, "--drag", bad), "drag_per_s must be in")
    neg = run("run", log, "--vertical-prior", "-1")  # argparse's own refusal: usage + one error line
    assert neg.returncode == 2
    assert "argument --vertical-prior: expected a number > 0" in neg.stderr
    assert_one_line_error(
        run(
            "calibrate-drag",
            log,
            "--truth",
            fly_dir / "truth.tum",
            "-o",
            tmp_path / "d2.yaml",
            "--check",
            log,
        ),
        "go together",
    )
    assert_one_line_error(
        run("calibrate-drag", log, "--truth", fly_dir / "truth.tum", "-o", log), "overwritten"
    )
