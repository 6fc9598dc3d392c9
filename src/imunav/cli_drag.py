"""The ``calibrate-drag`` subcommand: fit a multirotor's rotor-drag model on a flight with a reference.

The fit is :func:`imunav.dragfit.fit_drag` (rotor frame, mu_x, mu_y, lever arm); the file is
:func:`imunav.drag.write_drag_yaml`, read back by ``--drag`` of run / evaluate / compare.
:mod:`imunav.cli` passes in its reader, so the flight is read exactly as ``imunav run`` reads it.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial
from typing import Any, TextIO

from imunav.cli_checks import check_outputs, positive_float
from imunav.errors import SettingsError

#: cli's ``_read(args, path=None)``.
ReadFn = Callable[..., Any]


def _vec(values: Any, fmt: str = "{:.3f}") -> str:
    return "(" + ", ".join(fmt.format(v) for v in values) + ")"


def _cmd_calibrate_drag(args: argparse.Namespace, out: TextIO, *, read: ReadFn) -> int:
    from imunav.drag import write_drag_yaml
    from imunav.dragfit import check_drag, fit_drag
    from imunav.readers import read_truth

    if (args.check is None) != (args.check_truth is None):
        raise SettingsError("--check FLIGHT2 and --check-truth GT2 go together")
    inputs = {"the flight": args.input, "the --truth file": args.truth}
    if args.check is not None:
        inputs |= {"the --check flight": args.check, "the --check-truth file": args.check_truth}
    check_outputs(inputs, {"-o": args.output}, {})
    log, truth = read(args), read_truth(args.truth)
    model = fit_drag(log, truth, block_s=args.block_s, vehicle=args.vehicle or "")
    fit = dict(model.fit)
    fit["flight"] = str(log.meta.get("source") or args.input)
    if args.check is not None:
        check = check_drag(model, read(args, args.check), read_truth(args.check_truth), block_s=args.block_s)
        fit["check"] = {"flight": str(args.check), **check}
    model = replace(model, fit=fit)
    path = write_drag_yaml(model, args.output)
    print(
        f"flight     {fit['flight']}: {fit['flight_s']:.1f} s airborne in blocks of {args.block_s:g} s",
        file=out,
    )
    print(f"drag       mu_x, mu_y = {_vec(model.drag_per_s, '{:.4f}')} 1/s", file=out)
    print(
        f"rotor      thrust axis {_vec(model.thrust_axis_b)} (IMU frame), "
        f"{fit['thrust_tilt_from_that_axis_deg']:.2f} deg from the IMU {fit['thrust_nearest_imu_axis']} "
        "axis; "
        f"rotor x nearest the IMU {fit['rotor_x_nearest_imu_axis']} axis",
        file=out,
    )
    print(f"lever arm  {_vec(model.lever_arm_b_m)} m (IMU from the centre of mass, IMU frame)", file=out)
    print(
        f"fit        R^2 {_vec(fit['r2_xy'])}, residual std {_vec(fit['residual_std_mps2_xy'])} m/s^2 "
        "(rotor x, y)",
        file=out,
    )
    if "check" in fit:
        c = fit["check"]
        print(
            f"check      {c['flight']}: R^2 {_vec(c['r2_xy'])}, residual std "
            f"{_vec(c['residual_std_mps2_xy'])} m/s^2 ({c['flight_s']:.1f} s airborne)",
            file=out,
        )
    print(f"wrote      {path}", file=out)
    return 0


def add_calibrate_drag_parser(
    sub: Any, *, options: Sequence[Callable[[argparse.ArgumentParser], None]], read: ReadFn
) -> None:
    """Register ``imunav calibrate-drag``; ``options`` add the shared input options."""
    p = sub.add_parser(
        "calibrate-drag",
        help="fit a multirotor's rotor-drag model (for --drag) on a flight with a reference trajectory",
        description="Fit the rotor frame (thrust axis and rotor x/y), the drag coefficients mu_x, mu_y and "
        "the IMU's lever arm on FLIGHT against its reference (EuRoC state csv, TUM poses, imunav csv; "
        "velocity from the reference or differentiated), and write a commented drag.yaml. The fit uses "
        "the airborne part (from the reference's take-off to its landing).",
    )
    p.add_argument("input", metavar="FLIGHT", help="IMU log of the flight")
    p.add_argument("--truth", required=True, metavar="GT", help="reference trajectory of the flight")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="the drag.yaml to write")
    p.add_argument("--check", metavar="FLIGHT2", help="a second flight to cross-check the fit on")
    p.add_argument("--check-truth", metavar="GT2", help="the reference of --check")
    p.add_argument("--vehicle", help="airframe name written into the file")
    p.add_argument(
        "--block-s",
        type=positive_float,
        default=0.05,
        metavar="SECONDS",
        help="averaging block, s (default 0.05: the error-state filter's covariance period)",
    )
    for add in options:
        add(p)
    p.set_defaults(func=partial(_cmd_calibrate_drag, read=read))
