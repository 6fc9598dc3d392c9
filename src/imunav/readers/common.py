"""Checks every reader shares: finite values, time order, duplicate rows, gaps, warnings in meta."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from imunav.errors import ImuNavWarning, ReaderError, RecordError, SettingsError
from imunav.gaps import MAX_GAP_PERIODS
from imunav.gaps import find_gaps as gap_steps
from imunav.quality import QualitySettings, check_quality
from imunav.readers.units import plausibility_warnings, unit_hint
from imunav.records import FloatArray, ImuLog

#: A step longer than this many median steps is a gap (the log is split there by ``imunav run``).
GAP_FACTOR = MAX_GAP_PERIODS

RowName = Callable[[int], str]
DEFAULT_QUALITY: Final = QualitySettings()


def warn(message: str, notes: list[str]) -> None:
    """Emit an :class:`ImuNavWarning` and keep the message for ``meta["warnings"]``."""
    notes.append(message)
    warnings.warn(message, ImuNavWarning, stacklevel=3)


def row_namer(lines: NDArray[np.int64] | None, word: str = "line") -> RowName:
    """``row -> "line 12"`` using the file line numbers, or ``"message 12"`` (1-based) without them."""
    if lines is None:
        return lambda k: f"{word} {k + 1}"
    return lambda k: f"{word} {int(lines[k])}"


def check_finite(source: object, table: FloatArray, names: Sequence[str], name_row: RowName) -> None:
    """Raise ReaderError at the first NaN/inf: ``FILE: line 7, column 'gx': nan is not a finite number``."""
    bad = ~np.isfinite(table)
    if bad.any():
        k, c = (int(i) for i in np.argwhere(bad)[0])
        raise ReaderError(
            f"{source}: {name_row(k)}, column {names[c]!r}: {table[k, c]!r} is not a finite number"
        )


#: What to do with samples that repeat a time stamp with different readings (CLI ``--on-duplicate``).
ON_DUPLICATE: Final = ("error", "first", "mean")


def drop_duplicates(
    source: object,
    t: FloatArray,
    gyro: FloatArray,
    accel: FloatArray,
    *,
    name_row: RowName,
    notes: list[str],
    on_duplicate: str = "error",
) -> tuple[NDArray[np.bool_], FloatArray, FloatArray] | None:
    """Check time order; resolve repeated stamps. None if every step is positive.

    A sample whose time is earlier than the one before raises. Samples with the same time as the
    one before are dropped when the whole row repeats (a logger re-sending its last sample, as the
    xio NGIMU logs do). With different readings, ``on_duplicate`` decides: ``"error"`` raises
    (which of the two is right is unknown), ``"first"`` keeps the first of each run of equal
    stamps, ``"mean"`` keeps one sample with the mean of the run's readings; both warn.

    Returns
    -------
    (keep, gyro, accel) or None
        The keep-mask over the samples and the readings (averaged where ``"mean"`` merged a run).
    """
    if on_duplicate not in ON_DUPLICATE:
        raise SettingsError(f"on_duplicate must be one of {', '.join(ON_DUPLICATE)}, got {on_duplicate!r}")
    steps = np.diff(t)
    if steps.size and np.all(steps > 0):
        return None
    back = np.flatnonzero(steps < 0)
    if back.size:
        k = int(back[0]) + 1
        raise ReaderError(
            f"{source}: {name_row(k)}: time goes backwards ({float(t[k])!r} after {float(t[k - 1])!r}); "
            "sort the file or cut it at that point"
        )
    same = np.flatnonzero(steps == 0) + 1
    changed = np.any(gyro[same] != gyro[same - 1], axis=1) | np.any(accel[same] != accel[same - 1], axis=1)
    differ = same[changed]
    keep = np.ones(t.size, dtype=bool)
    keep[same] = False
    exact = same[~changed]
    if exact.size:
        shown = ", ".join(name_row(int(k)) for k in exact[:5]) + (", ..." if exact.size > 5 else "")
        warn(
            f"{source}: dropped {exact.size} exact repeated row(s) with a duplicate time stamp ({shown})",
            notes,
        )
    if not differ.size:
        return keep, gyro, accel
    k = int(differ[0])
    where = (
        f"{name_row(k)} repeats the time stamp {float(t[k])!r} of {name_row(k - 1)} with different readings"
    )
    if on_duplicate == "error":
        raise ReaderError(
            f"{source}: {where} ({differ.size} such row(s)); which one is right is unknown: give "
            "--on-duplicate first (keep the first) or --on-duplicate mean (average them), or fix the file"
        )
    if on_duplicate == "mean":
        group = np.cumsum(keep) - 1  # sample -> index of the kept sample of its stamp
        counts = np.bincount(group).astype(np.float64)[:, None]
        gyro = gyro.copy()
        accel = accel.copy()
        for arr in (gyro, accel):
            sums = np.zeros((int(group[-1]) + 1, 3))
            np.add.at(sums, group, arr)
            arr[keep] = sums / counts
    what = "kept the first reading" if on_duplicate == "first" else "kept the mean of the readings"
    warn(
        f"{source}: {differ.size} repeated time stamp(s) with different readings, {what} (first: {where})",
        notes,
    )
    return keep, gyro, accel


def find_gaps(source: object, t: FloatArray, notes: list[str]) -> list[tuple[float, float]]:
    """Steps longer than ``GAP_FACTOR`` median steps, as (t_start, t_end) pairs; warn once if any."""
    found = gap_steps(t, GAP_FACTOR)
    gaps = [(float(t[k - 1]), float(t[k])) for k, _ in found]
    if gaps:
        worst = max(dt for _, dt in found)
        warn(
            f"{source}: {len(gaps)} gap(s) longer than {GAP_FACTOR:g} median steps "
            f"(longest {worst:.4g} s, first at t={gaps[0][0]:.6f} s); see meta['gaps']",
            notes,
        )
    return gaps


def build_imu_log(
    source: object,
    t_s: FloatArray,
    gyro_b_radps: FloatArray,
    accel_b_mps2: FloatArray,
    meta: dict[str, Any],
    *,
    names: Sequence[str],
    name_row: RowName,
    notes: list[str] | None = None,
    check_units: bool = True,
    quality: QualitySettings | None = DEFAULT_QUALITY,
    on_duplicate: str = "error",
) -> ImuLog:
    """Run the shared checks and build the :class:`ImuLog`.

    Parameters
    ----------
    source : path-like
        Named in every message.
    t_s : (n,) float64
        Times, s.
    gyro_b_radps, accel_b_mps2 : (n, 3) float64
        Body-frame rate (rad/s) and specific force (m/s^2), already in SI and in imunav's body frame.
    meta : dict
        Reader meta; ``warnings`` and ``gaps`` are added here.
    names : 7 str
        Column (or field) names of t, gyro x/y/z, accel x/y/z, for messages.
    name_row : callable
        Row index -> human name (``line 12``, ``message 12``).
    notes : list of str, optional
        Warnings already emitted by the reader (e.g. a dropped truncated line).
    check_units : bool
        Add unit plausibility warnings (off where the format fixes the units).
    quality : QualitySettings or None
        Limits of :func:`imunav.quality.check_quality` (spikes repaired; out of range, clipped,
        frozen refused); None skips the checks.
    on_duplicate : {"error", "first", "mean"}
        Repeated time stamps with different readings: raise, keep the first, or average them.
    """
    notes = [] if notes is None else notes
    if t_s.size == 0:
        raise ReaderError(f"{source}: no data rows")
    if t_s.size < 2:
        raise ReaderError(f"{source}: only one data row; an IMU log needs at least 2 samples")
    if not (np.isfinite(t_s).all() and np.isfinite(gyro_b_radps).all() and np.isfinite(accel_b_mps2).all()):
        check_finite(source, np.column_stack([t_s, gyro_b_radps, accel_b_mps2]), names, name_row)
    resolved = drop_duplicates(
        source, t_s, gyro_b_radps, accel_b_mps2, name_row=name_row, notes=notes, on_duplicate=on_duplicate
    )
    keep = None
    if resolved is not None:
        keep, gyro_b_radps, accel_b_mps2 = resolved
        t_s, gyro_b_radps, accel_b_mps2 = t_s[keep], gyro_b_radps[keep], accel_b_mps2[keep]
    if quality is not None:
        if keep is not None:
            kept = np.flatnonzero(keep)
            name_row = _renumbered(name_row, kept)
        units, origin = meta.get("units", {}), meta.get("units_source", {})
        hints = (unit_hint("gyro", "deg/s", units, origin), unit_hint("accel", "g", units, origin))
        gyro_b_radps, accel_b_mps2, repaired = check_quality(
            source,
            t_s,
            gyro_b_radps,
            accel_b_mps2,
            names=names,
            name_row=name_row,
            settings=quality,
            range_hints=hints if check_units else ("", ""),
        )
        for msg in repaired:
            warn(msg, notes)
    if check_units:
        for msg in plausibility_warnings(
            t_s, gyro_b_radps, accel_b_mps2, meta.get("units", {}), meta.get("units_source", {})
        ):
            warn(f"{source}: {msg}", notes)
    gaps = find_gaps(source, t_s, notes)
    meta = {**meta, "warnings": list(notes), "gaps": gaps, "n_samples": int(t_s.size)}
    try:
        return ImuLog(t_s, gyro_b_radps, accel_b_mps2, meta)
    except RecordError as err:  # e.g. two stamps equal after conversion to float seconds
        raise ReaderError(f"{source}: {err}") from err


def _renumbered(name_row: RowName, kept: NDArray[np.intp]) -> RowName:
    """Names of the rows left after dropping some: row k of the kept ones is row ``kept[k]`` of the file."""
    return lambda k: name_row(int(kept[k]))
