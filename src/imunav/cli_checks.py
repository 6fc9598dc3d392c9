"""Checks and helpers of the ``imunav`` subcommands: output paths before any work, ``--static``
times (absolute or relative to the log start), and navigating a log with gaps segment by segment.

Kept out of :mod:`imunav.cli` so the parser stays a parser: every function here raises the
project's errors (:class:`~imunav.errors.SettingsError`, :class:`~imunav.errors.CalibrationError`)
with one line that names the flag.
"""

from __future__ import annotations

import argparse
import os
import warnings
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, NamedTuple, TextIO

from imunav.errors import CalibrationError, ImuNavWarning, SettingsError
from imunav.gaps import MAX_GAP_PERIODS, find_gaps, segment_bounds
from imunav.readers.fastcsv import number
from imunav.records import ImuLog, Trajectory
from imunav.writers import TRAJECTORY_SUFFIXES, trajectory_suffix_message


class StaticArg(NamedTuple):
    """``--static START:END``: seconds in the log's clock, or after the log's first sample (``+2.5``)."""

    start: float
    stop: float
    start_relative: bool
    stop_relative: bool

    def resolve(self, t0_s: float) -> tuple[float, float]:
        """(start_s, stop_s) in the log's clock, for a log whose first sample is at ``t0_s``."""
        return (
            self.start + (t0_s if self.start_relative else 0.0),
            self.stop + (t0_s if self.stop_relative else 0.0),
        )

    def __str__(self) -> str:
        a = ("+" if self.start_relative else "") + f"{self.start:g}"
        return a + ":" + ("+" if self.stop_relative else "") + f"{self.stop:g}"


def parse_static(text: str) -> StaticArg:
    """argparse type of ``--static``: ``10.5:12.9`` (log clock) or ``+0:+2.5`` (from the log start)."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError(text)
        rel = [p.strip().startswith("+") for p in parts]
        start, stop = (number(p.strip().lstrip("+")) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:END in seconds (e.g. 0:2, or +0:+2.5 from the log start), got {text!r}"
        ) from None
    arg = StaticArg(start, stop, rel[0], rel[1])
    if rel[0] == rel[1] and not stop > start:
        raise argparse.ArgumentTypeError(f"expected START < END, got {text!r}")
    return arg


def positive_int(text: str) -> int:
    """argparse type of counts that must be >= 1 (``--seeds``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def positive_float(text: str) -> float:
    """argparse type of rates and limits that must be > 0 (``--rate``, ``--max-gap``)."""
    try:
        value = number(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(
    inputs: Mapping[str, str | None],
    files: Mapping[str, str | None],
    dirs: Mapping[str, str | None] | None = None,
    *,
    trajectory: str | None = None,
) -> None:
    """Refuse output paths that would fail after the work, or destroy an input, before any work.

    Parameters
    ----------
    inputs : {label: path}
        What is read (``INPUT``, ``--truth``): never written, nor a file inside an input folder.
    files : {flag: path}
        Output files (``-o``, ``--summary``): not a folder, in a folder that exists, all different.
    dirs : {flag: path}
        Output folders (``--plot``, ``-o DIR``): not an existing file, not an input.
    trajectory : str, optional
        The flag of ``files`` that takes a trajectory: its suffix must be a trajectory format's.
    """
    outs = {flag: Path(p) for flag, p in files.items() if p}
    folders = {flag: Path(p) for flag, p in (dirs or {}).items() if p}
    ins = {label: Path(p) for label, p in inputs.items() if p}
    for flag, p in outs.items():
        if p.is_dir():
            hint = f"; give a file name such as {p / 'traj.tum'}" if flag == trajectory else ""
            raise SettingsError(f"{flag} {p}: is a folder, not a file{hint}")
        if not p.parent.is_dir():
            raise SettingsError(f"{flag} {p}: the folder {p.parent} does not exist")
        if flag == trajectory and p.suffix.lower() not in TRAJECTORY_SUFFIXES:
            raise SettingsError(
                trajectory_suffix_message(p).replace("cannot write", f"{flag}: cannot write", 1)
            )
    for flag, p in folders.items():
        if p.exists() and not p.is_dir():
            raise SettingsError(f"{flag} {p}: is a file, not a folder")
    every = list(outs.items()) + list(folders.items())
    for label, src in ins.items():
        for flag, p in every:
            if _same(p, src):
                raise SettingsError(f"{flag} {p}: is {label}; it would be overwritten")
            if src.is_dir() and p.exists() and p.resolve().is_relative_to(src.resolve()) and p.is_file():
                raise SettingsError(
                    f"{flag} {p}: is a file of the input folder {src}; it would be overwritten"
                )
    for i, (flag_a, a) in enumerate(every):
        for flag_b, b in every[i + 1 :]:
            if _same(a, b):
                raise SettingsError(
                    f"{flag_a} and {flag_b} name the same path {a}; one would overwrite the other"
                )


class Segment(NamedTuple):
    """One stretch of a log between gaps: sample range, times, and whether it was navigated."""

    start: int
    stop: int
    start_s: float
    stop_s: float
    navigated: bool
    note: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready view for the summary."""
        return {
            "samples": self.stop - self.start,
            "start_s": self.start_s,
            "stop_s": self.stop_s,
            "navigated": self.navigated,
            "note": self.note,
        }


def navigate_across_gaps(
    log: ImuLog,
    nav: Callable[[ImuLog], Trajectory],
    *,
    static_s: tuple[float, float] | None,
    max_gap_periods: float = MAX_GAP_PERIODS,
) -> tuple[Trajectory, ImuLog, list[Segment]]:
    """Navigate a log without integrating across a gap: the first segment that calibrates.

    A step longer than ``max_gap_periods`` median periods cuts the log (:func:`imunav.gaps.find_gaps`).
    With a static period given, the segment holding it is navigated; else the segments are tried
    in order and the first one with a static period at its start is navigated. The others are
    reported (warning and ``segments`` list), never joined.

    Returns
    -------
    (trajectory, navigated segment's log, segments)
        ``segments`` is empty when the log has no gap.
    """
    gaps = find_gaps(log.t_s, max_gap_periods)
    if not gaps:
        return nav(log), log, []
    bounds = segment_bounds(len(log), gaps)
    t = log.t_s
    if static_s is not None:
        inside = [(a, b) for a, b in bounds if t[a] <= static_s[0] <= t[b - 1]]
        if inside and static_s[1] > t[inside[0][1] - 1]:
            raise SettingsError(
                f"--static {static_s[0]:.6g}:{static_s[1]:.6g} spans a gap of the log (segment "
                f"{t[inside[0][0]]:.6g}..{t[inside[0][1] - 1]:.6g} s); "
                "give a static period inside one segment"
            )
        order = inside or bounds
    else:
        order = bounds
    chosen: tuple[int, int] | None = None
    traj: Trajectory | None = None
    why: dict[tuple[int, int], str] = {}
    for a, b in order:
        if b - a < 2:
            why[(a, b)] = "one sample"
            continue
        try:
            traj = nav(log.slice(a, b))
        except CalibrationError as err:
            why[(a, b)] = f"not navigated: {err}"
            continue
        chosen = (a, b)
        break
    longest = max(dt for _, dt in gaps)
    what = (
        f"{log.meta.get('source', 'the log')}: {len(gaps)} gap(s) longer than {max_gap_periods:g} "
        "sample periods "
        f"(longest {longest:.4g} s, first at t={t[gaps[0][0] - 1]:.6f} s); IMU-only navigation does not "
        "integrate across a gap"
    )
    if traj is None or chosen is None:
        first = next(iter(why.values()), "")
        raise CalibrationError(f"{what}, and no segment between them could be navigated ({first})")
    segments = [
        Segment(
            a,
            b,
            float(t[a]),
            float(t[b - 1]),
            (a, b) == chosen,
            "navigated"
            if (a, b) == chosen
            else why.get((a, b), "not navigated: after the navigated segment"),
        )
        for a, b in bounds
    ]
    k = next(i for i, s in enumerate(segments) if s.navigated)
    message = (
        f"{what}: navigated segment {k + 1} of {len(segments)} "
        f"(t={segments[k].start_s:.3f}..{segments[k].stop_s:.3f} s, "
        f"{segments[k].stop - segments[k].start} samples); "
        "the others are listed in the summary (give --max-gap PERIODS to accept longer steps)"
    )
    warnings.warn(message, ImuNavWarning, stacklevel=2)
    seg_log = log.slice(*chosen).with_meta(warnings=[*log.meta.get("warnings", []), message])
    return traj, seg_log, segments


def add_preset_option(p: argparse.ArgumentParser) -> None:
    """``--preset`` (no default: :func:`preset_settings` chooses from the log)."""
    from imunav.presets import PRESETS
    from imunav.stationary import DETECTORS

    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        help="settings for the kind of motion: quad (the paper's) or foot (foot-mounted IMU); "
        "default: foot when the log shows a gait (heel strikes at a walking cadence, short stances), "
        "else quad",
    )
    p.add_argument(
        "--detector",
        choices=DETECTORS,
        help="rest detector for an IMU log (default: the preset's, std+mean): std (the paper's "
        "Alg. 1), std+mean, Skog et al.'s shoe (GLRT), ared (gyro energy), mag (|f| - g), or mbgtd "
        "(a change of f inside the window, Bebek et al.'s graph detector); all "
        "on the static noise (the suite runs its own settings)",
    )
    p.add_argument(
        "--motion-gravity",
        action="store_true",
        help="kf and kf-zvc only: also measure roll and pitch from gravity in motion when |f| is "
        "near g (not in the paper; off by default; eskf has its own, EskfSettings.motion_gravity, on "
        "by default)",
    )


def preset_settings(args: argparse.Namespace, log: Any) -> Any:
    """The settings of ``--preset``, or of the preset the log's motion suggests (chosen once per
    command; ``args.preset_note`` then says which and why, for the command to print)."""
    from imunav.presets import choose_preset, get_preset

    if getattr(args, "preset", None) is None:
        name, why = choose_preset(log)
        args.preset = name
        args.preset_note = f"preset     {name} (chosen from the log: {why}; --preset forces one)"
    settings = get_preset(args.preset)
    if getattr(args, "detector", None) is not None:
        settings = replace(settings, stationary=replace(settings.stationary, detector=args.detector))
    if getattr(args, "motion_gravity", False):
        settings = replace(settings, gyro_kf=replace(settings.gyro_kf, motion_gravity=True))
    return settings


def print_preset_note(args: argparse.Namespace, out: TextIO) -> None:
    """The lines saying which preset :func:`preset_settings` chose and why (none when forced) and
    what :func:`no_static_setup` assumed."""
    for name in ("preset_note", "static_note"):
        note = getattr(args, name, None)
        if note:
            print(note, file=out)


def add_truth_options(p: argparse.ArgumentParser) -> None:
    """``--alignment`` and the static period of an IMU log navigated against truth (evaluate, compare)."""
    p.add_argument(
        "--alignment",
        default="origin-yaw",
        choices=("origin-yaw", "se3", "none"),
        help="how truth is aligned to ours (default origin-yaw: initial position and yaw)",
    )
    p.add_argument(
        "--static",
        type=parse_static,
        metavar="START:END",
        help="for an IMU log: static period, s in the log's clock (+START:+END from the log start)",
    )


#: Prior std of the gyro bias when nothing measured it (``--no-static``): a MEMS turn-on bias.
NO_STATIC_GYRO_BIAS_STD_RADPS = 0.01


def add_no_static_options(p: argparse.ArgumentParser) -> None:
    """``--no-static``, ``--level-s``, ``--imu-yaml``, ``--drag`` and ``--vertical-prior``
    (:func:`no_static_setup`)."""
    p.add_argument(
        "--no-static",
        action="store_true",
        help="the log does not start at rest (a flight): no calibration; gyro bias 0 (prior std "
        f"{NO_STATIC_GYRO_BIAS_STD_RADPS:g} rad/s), roll/pitch levelled over the first --level-s seconds, "
        "standard gravity; nothing bounds the drift until the body rests",
    )
    p.add_argument(
        "--level-s",
        type=positive_float,
        default=1.0,
        metavar="SECONDS",
        help="with --no-static: the window whose mean specific force gives roll and pitch (default 1 s)",
    )
    p.add_argument(
        "--imu-yaml",
        metavar="FILE",
        help="sensor noise from a Kalibr imu.yaml (e.g. from 'imunav noise'): the error-state filter's "
        "densities and random walks, and the noise --no-static assumes",
    )
    p.add_argument(
        "--drag",
        metavar="FILE",
        help="rotor-drag aiding in flight for a multirotor: the drag.yaml of 'imunav calibrate-drag' "
        "(the error-state filter only: other methods are run without it)",
    )
    p.add_argument(
        "--vertical-prior",
        type=positive_float,
        metavar="SIGMA_MPS",
        help="in flight, the vertical speed is 0 within SIGMA m/s (error-state filter; indoor flights)",
    )


#: Methods the flight aiding (--drag, --vertical-prior) applies to: those with the error-state filter.
_FLIGHT_AIDED_METHODS = ("eskf", "auto", "all")


def flight_aiding_setup(args: argparse.Namespace, settings: Any) -> Any:
    """The settings with ``--drag`` / ``--vertical-prior`` applied to the error-state filter."""
    drag_path = getattr(args, "drag", None)
    sigma = getattr(args, "vertical_prior", None)
    if drag_path is None and sigma is None:
        return settings
    method = getattr(args, "method", None) or "auto"
    if method not in _FLIGHT_AIDED_METHODS:
        raise SettingsError(
            f"--drag and --vertical-prior need the error-state filter (--method eskf), not {method}"
        )
    es = settings.eskf
    if drag_path is not None:
        from imunav.drag import read_drag_yaml

        if not Path(drag_path).is_file():
            raise SettingsError(f"--drag {drag_path}: no such file")
        es = replace(es, drag=read_drag_yaml(drag_path))
    if sigma is not None:
        es = replace(es, vertical_prior_mps=float(sigma))
    return replace(settings, eskf=es, default_method="eskf")


def no_static_setup(args: argparse.Namespace, settings: Any) -> tuple[Any, Callable[[ImuLog], Any] | None]:
    """The settings with ``--imu-yaml`` and the flight aiding (:func:`flight_aiding_setup`)
    applied, and with ``--no-static`` the calibration to use
    per navigated part (:func:`imunav.calibrate.assumed_calibration`), else None. Sets
    ``args.static_note`` (what was assumed) for the command to print."""
    settings = flight_aiding_setup(args, settings)
    path = getattr(args, "imu_yaml", None)
    if path:
        from imunav.kalman.eskf import settings_from_kalibr
        from imunav.noise import read_kalibr_yaml

        if not Path(path).is_file():
            raise SettingsError(f"--imu-yaml {path}: no such file")
        settings = replace(settings, eskf=settings_from_kalibr(read_kalibr_yaml(path), settings.eskf))
        settings = replace(settings, eskf_noise="given")
    if not getattr(args, "no_static", False):
        return settings, None
    if args.static is not None:
        raise SettingsError("--no-static and --static exclude each other: is there a static period or not?")
    from imunav.calibrate import assumed_calibration
    from imunav.frames import STANDARD_GRAVITY_MPS2

    es = settings.eskf
    bias_std = es.gyro_bias_std_radps or NO_STATIC_GYRO_BIAS_STD_RADPS
    settings = replace(settings, eskf=replace(es, gyro_bias_std_radps=bias_std), eskf_noise="given")
    gyro_n, accel_n = es.gyro_noise_radps_per_sqrt_hz, es.accel_noise_mps2_per_sqrt_hz
    level_s = float(args.level_s)
    noise = f"from {path}" if path else "MEMS-class defaults"
    args.static_note = (
        f"static     none (--no-static): gyro bias 0 (prior std {bias_std:g} rad/s), roll/pitch levelled "
        f"over the first {level_s:g} s, gravity {STANDARD_GRAVITY_MPS2}, noise {noise}: "
        "nothing bounds the drift until the body rests"
    )
    return settings, lambda part: assumed_calibration(part, level_s, gyro_n, accel_n)
