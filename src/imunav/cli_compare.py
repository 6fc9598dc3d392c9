"""The ``compare`` subcommand of the ``imunav`` command line: every method on one log (issue 9).

:mod:`imunav.cli` passes in its own input options, reader and gap-aware navigation, so a log is
read and navigated here exactly as ``imunav run`` / ``imunav evaluate`` do it (the options are
written once, in :mod:`imunav.cli`). The work is in :mod:`imunav.apps.compare`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any, TextIO

from imunav.cli_checks import add_truth_options, check_outputs, print_preset_note
from imunav.methods import METHODS

#: cli's ``_read(args)`` and ``_navigate(args, log, method) -> (trajectory, log navigated, segments)``.
ReadFn = Callable[[argparse.Namespace], Any]
NavigateFn = Callable[[argparse.Namespace, Any, str], tuple[Any, Any, list[Any]]]


def _cmd_compare(args: argparse.Namespace, out: TextIO, *, read: ReadFn, navigate: NavigateFn) -> int:
    from imunav.apps.compare import format_comparison, parse_methods, run_compare

    check_outputs({"the input": args.input, "the --truth file": args.truth}, {}, {"-o": args.output})
    names = parse_methods(args.methods)
    truth = None
    if args.truth:
        from imunav.readers import read_truth

        truth = read_truth(args.truth)
    log = read(args)
    comparison, png, js = run_compare(
        lambda name: navigate(args, log, name)[:2],
        names,
        args.output,
        source=str(log.meta.get("source") or args.input),
        truth=truth,
        alignment=args.alignment,
    )
    print(format_comparison(comparison), file=out)
    print_preset_note(args, out)
    print(f"wrote      {png} and {js}", file=out)
    return 0


def add_compare_parser(
    sub: Any,
    *,
    options: Sequence[Callable[[argparse.ArgumentParser], None]],
    read: ReadFn,
    navigate: NavigateFn,
) -> None:
    """Register ``imunav compare``; ``options`` add the shared input options (units, gaps, ...)."""
    p = sub.add_parser(
        "compare",
        help="run every method on one log: one table and one overlay figure (errors with --truth)",
        description="Navigate LOG with every method (or --methods); print one table (end point, path, "
        "rest and valid shares, longest unaided stretch, final position std; with --truth: end-point "
        "error, ATE, tilt RMSE) and write DIR/compare.png (x-y tracks; error vs time) and "
        "DIR/compare.json. A method that fails gets a row saying so.",
    )
    p.add_argument("input", help="IMU log file or folder")
    p.add_argument("--truth", help="ground-truth file (as for 'imunav evaluate')")
    p.add_argument(
        "--methods",
        metavar="M1,M2",
        help=f"methods to run, comma-separated (default all: {','.join(METHODS)})",
    )
    add_truth_options(p)
    p.add_argument(
        "-o", "--output", default="out/compare", metavar="DIR", help="output folder (default out/compare)"
    )
    for add in options:
        add(p)
    p.set_defaults(func=partial(_cmd_compare, read=read, navigate=navigate))
