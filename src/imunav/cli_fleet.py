"""The fleet and live subcommands of the ``imunav`` command line: ``batch`` (Dask) and ``live`` (MAVLink)."""

from __future__ import annotations

import argparse
import sys
from typing import Any, TextIO

from imunav.methods import DEFAULT_METHOD, METHODS, PAPER_METHOD
from imunav.presets import PRESETS

# ---- batch (issue 12) -------------------------------------------------------------------------


def _cmd_batch(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.apps.batch import run_batch

    result = run_batch(
        args.inputs,
        args.output,
        method=args.method,
        preset=args.preset,
        workers=args.workers,
        scheduler=args.scheduler,
        sets=args.set,
        causal=args.causal,
        progress=sys.stderr,
    )
    table = result.table
    print(
        f"batch      {len(table.rows)} runs: {len(table.rows) - result.failed} ok, {result.failed} failed;"
        f" ran {result.ran}, skipped {result.skipped} (outputs complete and newer than the input)",
        file=out,
    )
    for row in table.failed:
        where = ", ".join(f"{k}={row[k]}" for k in table.setting_keys)
        print(f"failed     {row['input']}{f' [{where}]' if where else ''}: {row['error']}", file=out)
    print(f"wrote      {table.out / 'summary.csv'} and {table.out / 'summary.md'}", file=out)
    return result.exit_code


def add_batch_parser(sub: Any) -> None:
    p = sub.add_parser(
        "batch",
        help="navigate many logs (folders, globs) on a Dask cluster; one summary table",
        description="Navigate every log under INPUTS (files, folders searched recursively, globs) on "
        "dask.distributed: a LocalCluster of --workers processes, or the cluster at --scheduler. Writes "
        "OUT/<relative path>.tum and .json per log and OUT/summary.csv + summary.md (a row per input; a "
        "broken log is an error row). A rerun skips the logs whose outputs are complete and newer. Exit "
        "code 0 when every input is ok, 1 when some failed, 2 for a usage error.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="log files, folders or globs")
    p.add_argument("-o", "--output", required=True, metavar="OUT", help="output folder")
    p.add_argument(
        "--method",
        default=DEFAULT_METHOD,
        choices=(DEFAULT_METHOD, *METHODS),
        help=f"default {DEFAULT_METHOD} (eskf)",
    )
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        help="settings preset (default: chosen per input from its motion, as 'imunav run')",
    )
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use the Dask cluster at ADDRESS (tcp://host:8786)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=V1[,V2...]",
        help="override a setting by dotted name (stationary.window_s=0.2,0.3; accel_kf.k = "
        "accel_kf.r_factor, the paper's k); several --set run their grid over every input",
    )
    p.add_argument("--causal", action="store_true", help="past samples only (as the streaming navigator)")
    p.set_defaults(func=_cmd_batch)


# ---- live MAVLink (issue 12) --------------------------------------------------------------------


def _cmd_live(args: argparse.Namespace, out: TextIO) -> int:
    from imunav.apps.live import run_live

    def ready() -> None:
        print(f"listening  {args.mavlink} (Ctrl-C to stop)", file=out, flush=True)

    stats = run_live(
        args.mavlink,
        output=args.output,
        duration_s=args.duration,
        method=args.method,
        preset=args.preset,
        imu_id=args.imu_id,
        tlog=args.tlog,
        status=sys.stderr,
        on_ready=ready,
    )
    print(
        f"live       {stats.imu_samples} IMU samples ({stats.message or 'none'}) in {stats.packets} packets;"
        f" lost {stats.lost} (sequence gaps), {stats.bad} bad, {stats.out_of_order} out of order",
        file=out,
    )
    if args.output:
        print(f"wrote      {stats.poses_written} poses to {args.output}", file=out)
    if args.tlog:
        print(f"wrote      {args.tlog}", file=out)
    return 0


def add_live_parser(sub: Any) -> None:
    p = sub.add_parser(
        "live",
        help="navigate a live MAVLink stream (HIGHRES_IMU / SCALED_IMU / RAW_IMU)",
        description="Run the streaming navigator on the IMU messages arriving on a MAVLink UDP port; show "
        "a live status line; append the trajectory to -o as it goes. Ends on Ctrl-C or after --duration. "
        "The file written equals 'imunav run --causal --method M --preset P' (the same method and "
        "preset: live cannot choose them from data it has not seen yet) of the same messages saved "
        "as a tlog (--tlog).",
    )
    p.add_argument("--mavlink", required=True, metavar="udpin:HOST:PORT", help="where to listen")
    p.add_argument("-o", "--output", help="append the poses to this TUM file")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: Ctrl-C)")
    p.add_argument(
        "--method",
        default=PAPER_METHOD,
        choices=("kf-zvc", "kf", "eskf"),
        help=f"streaming method (default {PAPER_METHOD}: 2 us per sample; eskf: tens of us)",
    )
    p.add_argument("--preset", default="quad", choices=tuple(PRESETS), help="settings preset (quad)")
    p.add_argument("--imu-id", type=int, help="which IMU (default: the first one heard)")
    p.add_argument("--tlog", metavar="PATH", help="save the packets received as a MAVLink tlog")
    p.set_defaults(func=_cmd_live)
