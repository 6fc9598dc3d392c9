"""Checks every reader shares: finite values, time order, duplicate rows, gaps, warnings in meta."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from imunav.errors import ImuNavWarning, ReaderError, RecordError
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


def drop_duplicates(
    source: object, t: FloatArray, gyro: FloatArray, accel: FloatArray, *, name_row: RowName, notes: list[str]
) -> NDArray[np.bool_] | None:
    """Check time order; return a keep-mask when exact repeated rows were dropped (None if nothing dropped).

    A sample whose time is earlier than the one before raises. A sample with the same time as the
    one before is dropped when the whole row repeats (a logger re-sending its last sample, as the
    xio NGIMU logs do); with different readings it raises, since which of the two is right is unknown.
    """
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
    if differ.size:
        k = int(differ[0])
        raise ReaderError(
            f"{source}: {name_row(k)} repeats the time stamp {float(t[k])!r} of {name_row(k - 1)} "
            "with different readings; remove one of the two"
        )
    keep = np.ones(t.size, dtype=bool)
    keep[same] = False
    shown = ", ".join(name_row(int(k)) for k in same[:5]) + (", ..." if same.size > 5 else "")
    warn(f"{source}: dropped {same.size} exact repeated row(s) with a duplicate time stamp ({shown})", notes)
    return keep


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
    """
    notes = [] if notes is None else notes
    if t_s.size == 0:
        raise ReaderError(f"{source}: no data rows")
    if t_s.size < 2:
        raise ReaderError(f"{source}: only one data row; an IMU log needs at least 2 samples")
    if not (np.isfinite(t_s).all() and np.isfinite(gyro_b_radps).all() and np.isfinite(accel_b_mps2).all()):
        check_finite(source, np.column_stack([t_s, gyro_b_radps, accel_b_mps2]), names, name_row)
    keep = drop_duplicates(source, t_s, gyro_b_radps, accel_b_mps2, name_row=name_row, notes=notes)
    if keep is not None:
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
