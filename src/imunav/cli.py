"""The ``imunav`` command line: parses, calls the library, prints. Bad input -> one line, exit 2."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

from imunav import __version__
from imunav.cli_checks import (
    StaticArg,
    add_no_static_options,
    add_preset_option,
    add_truth_options,
    check_outputs,
    navigate_across_gaps,
    no_static_setup,
    parse_static,
    positive_float,
    positive_int,
    preset_settings,
    print_preset_note,
)
from imunav.cli_compare import add_compare_parser
from imunav.cli_drag import add_calibrate_drag_parser
from imunav.cli_fleet import add_batch_parser, add_live_parser
from imunav.errors import ImuNavError, ImuNavWarning, SettingsError
from imunav.gaps import MAX_GAP_PERIODS
from imunav.methods import DEFAULT_METHOD, METHODS

EXIT_BAD_INPUT = 2


def _static_s(arg: StaticArg | None, log: Any) -> tuple[float, float] | None:
    """``--static`` in the log's clock (relative times are from its first sample)."""
    return None if arg is None else arg.resolve(float(log.t_s[0]))


def _add_input_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("input units and selection (when the file does not say)")
    g.add_argument("--time-units", choices=("s", "ms", "us", "ns"), help="unit of the time column")
    g.add_argument("--gyro-units", choices=("rad/s", "deg/s"), help="unit of the gyro columns")
    g.add_argument("--accel-units", choices=("m/s2", "g"), help="unit of the accelerometer columns")
    g.add_argument("--topic", help="ROS bag: the sensor_msgs/Imu topic (needed when there are several)")
    g.add_argument("--multi-id", type=int, help="PX4 ULog: the sensor_combined instance")
    g.add_argument(
        "--rate", type=positive_float, metavar="HZ", help="csv without a time column: the sample rate, Hz"
    )
    g.add_argument(
        "--on-duplicate",
        default="error",
        choices=("error", "first", "mean"),
        help="samples repeating a time stamp with different readings: stop (default), keep the first, "
        "or average them",
    )
    g.add_argument("--imu-id", type=int, help="MAVLink .tlog: which IMU (default the lowest id in the log)")


def _add_gap_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--max-gap",
        type=positive_float,
        default=MAX_GAP_PERIODS,
        metavar="PERIODS",
        help=f"longest step, in median sample periods, navigated across (default {MAX_GAP_PERIODS:g}); "
        "the log is cut at longer gaps and one segment is navigated",
    )


def _read(args: argparse.Namespace, path: str | Path | None = None) -> Any:
    from imunav.readers import read

    return read(
        path if path is not None else args.input,
        time_units=args.time_units,
        gyro_units=args.gyro_units,
        accel_units=args.accel_units,
        topic=args.topic,
        multi_id=args.multi_id,
        rate_hz=args.rate,
        on_duplicate=args.on_duplicate,
        imu_id=getattr(args, "imu_id", None),
    )


def _navigate(args: argparse.Namespace, log: Any, method: str, **kw: Any) -> tuple[Any, Any, list[Any]]:
    """Navigate ``log`` without integrating across a gap: (trajectory, the log navigated, segments).

    The settings are ``kw["settings"]``, else those of the preset (:func:`preset_settings`)."""
    from imunav.pipeline import navigate

    static = _static_s(args.static, log)
    settings = replace(kw.get("settings") or preset_settings(args, log), max_gap_periods=args.max_gap)
    kw["settings"], assumed = no_static_setup(args, settings)
    return navigate_across_gaps(
        log,
        lambda part: navigate(
            part, method, static=static, calibration=assumed(part) if assumed else None, **kw
        ),
        static_s=static,
        max_gap_periods=args.max_gap,
    )


def _cmd_run(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.apps.summary import format_summary, run_summary

    check_outputs(
        {"the input": args.input},
        {"-o": args.output, "--summary": args.summary},
        {"--plot": args.plot},
        trajectory="-o",
    )
    whole = _read(args)
    traj, log, segments = _navigate(
        args,
        whole,
        args.method,
        causal=args.causal,
        intermediates=bool(args.plot),
    )
    summary = run_summary(log, traj)
    summary["log_samples"] = len(whole)
    summary["preset"] = {"name": args.preset, "chosen_from_log": bool(getattr(args, "preset_note", None))}
    summary["navigated_span_s"] = [float(traj.t_s[0]), float(traj.t_s[-1])]
    summary["segments"] = [seg.as_dict() for seg in segments]
    print(format_summary(summary), file=out)
    print_preset_note(args, out)
    print(_navigated_line(whole, traj, segments), file=out)
    if args.output:
        from imunav.writers import write

        write(traj, args.output)
        print(f"wrote      {args.output}", file=out)
    if args.summary:
        from imunav.writers import write_summary

        write_summary(summary, args.summary)
        print(f"wrote      {args.summary}", file=out)
    if args.plot:
        from imunav.report.plots import plot_run

        paths = plot_run(log, traj, args.plot)
        print(f"wrote      {len(paths)} figures in {args.plot}", file=out)
    return 0


def _navigated_line(whole: Any, traj: Any, segments: list[Any]) -> str:
    """What of the log the trajectory covers (a static period given later, a segment between gaps)."""
    line = (
        f"navigated  t={traj.t_s[0]:.3f}..{traj.t_s[-1]:.3f} s: {len(traj)} of {len(whole)} samples"
        f" (log t={whole.t_s[0]:.3f}..{whole.t_s[-1]:.3f} s)"
    )
    if segments:
        k = next(i for i, s in enumerate(segments) if s.navigated)
        line += f"; segment {k + 1} of {len(segments)} between gaps"
    return line


def _cmd_methods(_args: argparse.Namespace, out: TextIO) -> int:
    for m in METHODS.values():
        print(f"{m.name:8s} {m.description}", file=out)
    print(f"{DEFAULT_METHOD:8s} the default: eskf (with the foot preset: its stance settings)", file=out)
    return 0


def _cmd_simulate(args: argparse.Namespace, out: TextIO) -> int:
    from imunav import sim

    errors = sim.SensorErrors.clean() if args.clean else sim.SensorErrors()
    log, truth = sim.simulate(args.scenario, rate_hz=args.rate, errors=errors, seed=args.seed)
    paths = sim.write_simulation(log, truth, args.output)
    print(
        f"simulated  {args.scenario}: {len(log)} samples at {args.rate:g} Hz, {log.duration_s:.2f} s,"
        f" seed {args.seed}"
        f" ({'clean' if args.clean else 'MEMS errors'})",
        file=out,
    )
    for p in paths:
        print(f"wrote      {p}", file=out)
    return 0


def _cmd_noise(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.noise import analyse, write_kalibr_yaml

    log = _read(args)
    if args.static:
        log = _cut(log, args.static)
    result = analyse(log)
    print(f"noise      {len(log)} samples, {result.duration_s:.0f} s at {result.rate_hz:.6g} Hz", file=out)
    for sensor, axes, units in (
        ("gyro", result.gyro, ("rad/s/√Hz", "rad/s²/√Hz", "rad/s")),
        ("accel", result.accel, ("m/s²/√Hz", "m/s³/√Hz", "m/s²")),
    ):
        for j, a in enumerate(axes):
            flags = (
                ""
                if all(a.found.values())
                else "  (bound: " + ", ".join(k for k, v in a.found.items() if not v) + ")"
            )
            print(
                f"{sensor:5s} {'xyz'[j]}    N {a.white:.4g} {units[0]}   K {a.random_walk:.4g} {units[1]}"
                f"   B {a.bias_instability:.3g} {units[2]} at {a.tau_bias_instability_s:.3g} s{flags}",
                file=out,
            )
    for note in result.notes:
        print(f"note       {note}", file=out)
    path = write_kalibr_yaml(args.output, result)
    print(f"wrote      {path}", file=out)
    if args.plot:
        from imunav.report.noise_plot import plot_allan

        for png in plot_allan(result, args.plot):
            print(f"wrote      {png}", file=out)
    return 0


def _cut(log: Any, window: tuple[float, float]) -> Any:
    """The samples of ``log`` with ``start <= t_s - t_s[0] <= end`` (the static part to analyse)."""
    import numpy as np

    from imunav.records import ImuLog

    t = np.asarray(log.t_s) - float(log.t_s[0])
    keep = (t >= window[0]) & (t <= window[1])
    if int(keep.sum()) < 100:
        raise SettingsError(
            f"--static {window[0]:g}:{window[1]:g} keeps {int(keep.sum())} samples (need >= 100)"
        )
    return ImuLog(log.t_s[keep], log.gyro_b_radps[keep], log.accel_b_mps2[keep], dict(log.meta))


def _trajectory_file(path: str) -> Any:
    """A trajectory file written by imunav (TUM or csv) as a Trajectory (velocity by differences)."""
    import numpy as np

    from imunav.frames import quat_wxyz_to_euler
    from imunav.readers import read_truth
    from imunav.records import Trajectory

    gt = read_truth(path)
    vel = gt.vel_w_mps if gt.vel_w_mps is not None else np.gradient(gt.pos_w_m, gt.t_s, axis=0)
    if gt.quat_wxyz is None:
        raise SettingsError(f"{path}: a trajectory to evaluate needs an attitude (TUM or imunav csv)")
    still = gt.meta.get("stationary")
    mask = np.asarray(still, bool) if still is not None else np.zeros(len(gt), bool)
    return Trajectory(gt.t_s, gt.pos_w_m, vel, quat_wxyz_to_euler(gt.quat_wxyz), mask, method=Path(path).name)


def _cmd_evaluate(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.evaluate import evaluate
    from imunav.report.evaluation import evaluation_markdown, plot_errors

    if args.suite:
        from imunav.apps.suite import run_suite

        out_dir = Path(args.output or "out/eval-real")
        check_outputs({"the --suite folder": args.suite}, {}, {"-o": str(out_dir)})
        result = run_suite(Path(args.suite), out_dir)
        print(result.markdown_path.read_text(encoding="utf-8"), file=out)
        print(f"wrote      {result.markdown_path} and {result.json_path}", file=out)
        return 0
    if not args.input or not args.truth:
        raise SettingsError("give TRAJ (or an IMU log) and --truth GT, or --suite DATA_DIR")
    check_outputs({"the input": args.input, "the --truth file": args.truth}, {}, {"-o": args.output})
    from imunav.readers import read_truth

    truth = read_truth(args.truth)
    suffix = Path(args.input).suffix.lower()
    if suffix in (".tum", ".txt") or (suffix == ".csv" and _is_trajectory_csv(args.input)):
        trajs = [_trajectory_file(args.input)]
    else:
        from imunav.methods import METHODS

        log = _read(args)
        names = list(METHODS) if args.method == "all" else [args.method]
        trajs = [_navigate(args, log, name)[0] for name in names]
        print_preset_note(args, out)
    for traj in trajs:
        report = evaluate(traj, truth, alignment=args.alignment)
        print(evaluation_markdown(report), file=out)
        if args.output:
            Path(args.output).mkdir(parents=True, exist_ok=True)
            png = plot_errors(report, Path(args.output) / f"errors_{traj.method}.png")
            print(f"wrote      {png}", file=out)
    return 0


def _is_trajectory_csv(path: str) -> bool:
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = f.readline()
    except OSError:
        return False
    return head.lstrip("#").startswith("t_s,x_m")


def _cmd_reproduce(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.report.reproduce import reproduce

    check_outputs({}, {}, {"-o": args.output})
    result = reproduce(Path(args.output), seeds=args.seeds, progress=not args.quiet)
    print(f"wrote      {result.report_md} and {result.report_html}", file=out)
    return 0


def _cmd_demo(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.apps.demo import run_demo

    return run_demo(Path(args.output), out)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``imunav`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="imunav",
        description="Inertial navigation from IMU data alone: static calibration, per-axis Kalman filters, "
        "stationary detection and zero-velocity compensation (Lasmadi et al. 2017), and baselines.",
    )
    parser.add_argument("--version", action="version", version=f"imunav {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser(
        "run",
        help="navigate an IMU log and print a summary",
        description="Read an IMU log (EuRoC csv or folder, plain CSV with units, ROS 1/2 bag, PX4 ULog), "
        "calibrate on its initial static period, and compute a drift-compensated trajectory.",
    )
    p.add_argument("input", help="IMU log file or folder")
    p.add_argument("-o", "--output", help="write the trajectory: .tum (t x y z qx qy qz qw) or .csv")
    p.add_argument(
        "--method",
        default=DEFAULT_METHOD,
        choices=(DEFAULT_METHOD, *METHODS),
        help=f"navigation method (default {DEFAULT_METHOD}: eskf); see 'imunav methods'",
    )
    p.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--summary", metavar="JSON", help="write the run summary as JSON")
    p.add_argument(
        "--static",
        type=parse_static,
        metavar="START:END",
        help="static period to calibrate from, seconds in the log's clock, or +START:+END from its start",
    )
    _add_gap_option(p)
    p.add_argument(
        "--causal", action="store_true", help="use past samples only (what the streaming navigator computes)"
    )
    add_preset_option(p)
    add_no_static_options(p)
    _add_input_options(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser(
        "methods", help="list the navigation methods", description="List the navigation methods."
    )
    p.set_defaults(func=_cmd_methods)

    p = sub.add_parser(
        "simulate",
        help="simulate an IMU log with ground truth",
        description="Simulate a scenario with MEMS sensor errors; write imu0.csv (EuRoC), truth.tum, "
        "truth.csv.",
    )
    p.add_argument("scenario", help="scenario name (see the list below)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--rate", type=float, default=100.0, help="output rate, Hz (default 100)")
    p.add_argument("--clean", action="store_true", help="no sensor errors")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.set_defaults(func=_cmd_simulate)
    try:
        from imunav.sim import SCENARIOS

        p.epilog = "scenarios:\n" + "\n".join(
            f"  {name:20s} {e.description}" for name, e in SCENARIOS.items()
        )
        p.formatter_class = argparse.RawDescriptionHelpFormatter
    except ImportError:  # pragma: no cover - the simulator ships with the package
        pass

    p = sub.add_parser(
        "noise",
        help="IMU noise densities and random walks from a static log (Allan deviation, Kalibr imu.yaml)",
        description="Overlapping Allan deviation of every axis of a static log; white-noise density "
        "(-1/2 slope, at 1 s), bias random walk (+1/2 slope, at 3 s) and bias instability (minimum / 0.664). "
        "Writes Kalibr's imu.yaml keys (usable by Kalibr, OpenVINS, VINS).",
    )
    p.add_argument("input", help="static IMU log (hours long for the random walks)")
    p.add_argument("-o", "--output", default="imu.yaml", help="Kalibr imu.yaml to write (default imu.yaml)")
    p.add_argument("--plot", metavar="DIR", help="write allan_gyro.png and allan_accel.png into DIR")
    p.add_argument(
        "--static",
        type=parse_static,
        metavar="START:END",
        help="use only this part of the log, s from its start",
    )
    _add_input_options(p)
    p.set_defaults(func=_cmd_noise)

    p = sub.add_parser(
        "evaluate",
        help="compare a trajectory (or an IMU log, navigated) with ground truth",
        description="Evaluate TRAJ (imunav TUM/csv output, or an IMU log that is navigated first) against "
        "--truth GT (TUM, EuRoC state csv, ANSFL GT csv, imunav csv): end-point error, the paper's accuracy, "
        "RMSE/ATE, attitude RMSE, drift over fixed horizons. With --suite DIR: every real set in DIR.",
    )
    p.add_argument("input", nargs="?", help="trajectory file or IMU log")
    p.add_argument("--truth", help="ground-truth file")
    p.add_argument(
        "--suite", metavar="DATA_DIR", help="run the real-data suite over DATA_DIR (../shared/data)"
    )
    p.add_argument(
        "--method",
        default=DEFAULT_METHOD,
        choices=(DEFAULT_METHOD, *METHODS, "all"),
        help=f"for an IMU log: method(s) to run (default {DEFAULT_METHOD}: the preset's)",
    )
    add_truth_options(p)
    _add_gap_option(p)
    add_preset_option(p)
    add_no_static_options(p)
    p.add_argument("-o", "--output", metavar="DIR", help="write error plots (or the suite's table) into DIR")
    _add_input_options(p)
    p.set_defaults(func=_cmd_evaluate)
    add_compare_parser(
        sub,
        options=(_add_gap_option, add_preset_option, add_no_static_options, _add_input_options),
        read=_read,
        navigate=_navigate,
    )

    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's experiments and Table 1 on simulated data",
        description="Run the paper's static, 46 deg roll and (2, 1) m translation tests and its Table 1 "
        "grid on "
        "simulated data with the paper's sensor levels; write report.md, report.html and Figures 3-6.",
    )
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")
    p.add_argument(
        "--seeds", type=positive_int, default=50, help="Monte-Carlo seeds for Table 1 (default 50, >= 1)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser(
        "demo",
        help="run the main job on the embedded sample data",
        description="Run every method on the embedded sample logs; write trajectories, figures and "
        "summaries.",
    )
    p.add_argument(
        "-o", "--output", default="out/demo", metavar="DIR", help="output folder (default out/demo)"
    )
    p.set_defaults(func=_cmd_demo)
    add_calibrate_drag_parser(sub, options=(_add_input_options,), read=_read)
    add_batch_parser(sub)
    add_live_parser(sub)
    return parser


def _warning_line(stream: TextIO) -> Callable[..., None]:
    def show(message: Warning | str, category: type[Warning], *_args: Any, **_kwargs: Any) -> None:
        if issubclass(category, ImuNavWarning):
            print(f"imunav: warning: {message}", file=stream)
        else:
            print(f"imunav: {category.__name__}: {message}", file=stream)

    return show


def main(argv: Sequence[str] | None = None, out: TextIO | None = None) -> int:
    """Entry point of ``imunav``; returns the exit code (2 for bad input)."""
    stdout = out or sys.stdout
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _warning_line(sys.stderr)
    try:
        code: int = args.func(args, stdout)
    except (ImuNavError, SettingsError) as err:
        print(f"imunav: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:
        print(f"imunav: error: {err.strerror or err}: {err.filename or ''}".rstrip(": "), file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("imunav: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
