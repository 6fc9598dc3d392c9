"""Delimited-text IMU logs with a header: EuRoC ASL csv, xio NGIMU, Xsens DOT, and generic csv.

Columns are found by name, units from the header where they are written (``gx [deg/s]``,
``Time (s)``, ``w_RS_S_x [rad s^-1]``, ``gyro_x_dps``) or from the user (``time_units`` ...,
CLI ``--time-units --gyro-units --accel-units``). A unit that cannot be known raises
:class:`~imunav.errors.UnitsError` naming the flags; a user unit that contradicts a written one
raises too. The body frame is taken as is (the file's sensor axes are imunav's body axes).
"""

from __future__ import annotations

import gzip
import math
import mmap
import os
import re
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from imunav.errors import ReaderError, SettingsError, UnitsError
from imunav.readers.common import build_imu_log, row_namer, warn
from imunav.readers.fastcsv import Data, Table, number, parse_table
from imunav.readers.units import (
    FACTORS,
    FLAGS,
    TIME_DIVISORS,
    Kind,
    canonical_unit,
    missing_units_message,
    user_unit,
)
from imunav.records import FloatArray, ImuLog

_TIME_NAMES: Final = {"t", "time", "times", "timestamp", "timestamps", "stamp", "ts", "sampletime"}
_GYRO_RE: Final = re.compile(
    r"(?:gyro|gyroscope|gyr|g|w|omega|angvel|angularvelocity|angularrate|rate|wrss)([xyz])"
)
_ACCEL_RE: Final = re.compile(r"(?:accel|accelerometer|acc|a|linacc|linearacceleration|arss|f)([xyz])")
_UNIT_RE: Final = re.compile(r"^(.*?)\s*[\[(]([^\])]*)[\])]\s*$")

#: Exports whose units are fixed by the exporting tool, not written in the header.
#: Xsens DOT (as in the ANSFL quadrotor data set, Hurwitz & Klein 2023): s, m/s^2, deg/s.
KNOWN_LAYOUTS: Final[dict[str, tuple[tuple[str, ...], dict[Kind, str]]]] = {
    "xsens-dot": (
        ("time", "Euler_X", "Euler_Y", "Euler_Z", "Acc_X", "Acc_Y", "Acc_Z", "Gyr_X", "Gyr_Y", "Gyr_Z"),
        {"time": "s", "accel": "m/s2", "gyro": "deg/s"},
    ),
}

EXAMPLE_NAMES: Final = "t [s], gx [rad/s], gy, gz, ax [m/s^2], ay, az (or EuRoC / xio / Xsens DOT headers)"


@dataclass(frozen=True)
class Header:
    """What the header line tells: names, delimiter, line count before the body."""

    names: list[str]
    delim: str
    body_start: int  # byte offset
    body_line: int  # 1-based line number of the first body line


@dataclass(frozen=True)
class ColumnMap:
    """Indices of t, gyro x/y/z, accel x/y/z and the unit written in the header per kind."""

    index: dict[str, int]  # "t", "gx", "gy", "gz", "ax", "ay", "az" -> column
    written: dict[Kind, str | None]


def split_unit(name: str) -> tuple[str, str | None]:
    """``"gx [deg/s]"`` -> ``("gx", "deg/s")``; ``"gyro_x_dps"`` -> ``("gyro_x", "dps")``; else no unit."""
    m = _UNIT_RE.match(name)
    if m:
        return m.group(1).strip(), m.group(2).strip()
    head, sep, tail = name.rpartition("_")
    if sep and head and any(canonical_unit(k, tail) for k in ("time", "gyro", "accel")):
        return head, tail
    return name, None


def classify(base: str) -> tuple[Kind, str] | None:
    """Kind and axis of a column base name (``"Gyroscope X"`` -> ``("gyro", "x")``), or None."""
    key = re.sub(r"[^a-z0-9]", "", base.lower())
    if key in _TIME_NAMES:
        return "time", ""
    if m := _GYRO_RE.fullmatch(key):
        return "gyro", m.group(1)
    if m := _ACCEL_RE.fullmatch(key):
        return "accel", m.group(1)
    return None


def read_header(data: Data, source: object) -> Header:
    """Find the header, its delimiter and where the body starts.

    The header is the first non-blank line, skipping comment lines that start with ``#`` unless
    they start with a time column name (EuRoC's ``#timestamp [ns],...``).
    """
    if is_blank(data):
        raise ReaderError(f"{source}: file is empty")
    pos = 0
    line_no = 1
    while True:
        end = data.find(b"\n", pos)
        end = len(data) if end < 0 else end
        raw = data[pos:end]
        if raw.strip() and not (raw.lstrip().startswith(b"#") and not _names_time(raw)):
            break  # the header: a line not starting with "#", or "#timestamp ..." (EuRoC)
        if end >= len(data):
            raise ReaderError(f"{source}: only comment lines, no header")
        pos = end + 1
        line_no += 1
    try:
        line = raw.decode("utf-8-sig").strip()
    except UnicodeDecodeError as err:
        raise ReaderError(f"{source}: not a text file (the first line is not UTF-8)") from err
    counts = {d: line.count(d) for d in (",", ";", "\t")}
    delim = max(counts, key=lambda d: counts[d]) if max(counts.values()) else " "
    fields = line.lstrip("#").split() if delim == " " else line.lstrip("#").split(delim)
    names = [f.strip().strip("\"'") for f in fields]
    if all(_is_number(f) for f in names if f):
        raise ReaderError(
            f"{source}: line {line_no} is numbers, not a header; expected names like {EXAMPLE_NAMES}"
        )
    return Header(names, delim, end + 1, line_no + 1)


def is_blank(data: Data) -> bool:
    """True for an empty or whitespace-only file (without copying a large one)."""
    return not data[:4096].strip() and not bytes(data).strip()


def _names_time(raw: bytes) -> bool:
    """True when a ``#`` line starts with a time column name (a commented header, as EuRoC's)."""
    first = re.split(r"[,;\t ]", raw.decode("utf-8", "replace").strip().lstrip("#").strip(), maxsplit=1)[0]
    role = classify(split_unit(first)[0])
    return role is not None and role[0] == "time"


def _is_number(text: str) -> bool:
    try:
        number(text)
    except ValueError:
        return False
    return True


def map_columns(names: list[str], source: object, *, need_time: bool = True) -> ColumnMap:
    """Find the t, gyro and accel columns by name; raise ReaderError naming the columns found.

    With ``need_time=False`` (a sample rate was given) the file must have no time column.
    """
    index: dict[str, int] = {}
    written_per: dict[Kind, dict[str, str]] = {"time": {}, "gyro": {}, "accel": {}}
    for i, name in enumerate(names):
        if not name:
            continue  # an unnamed index column (pandas export)
        base, unit = split_unit(name)
        role = classify(base)
        if role is None:
            continue
        kind, axis = role
        key = "t" if kind == "time" else f"{kind[0]}{axis}"
        if key in index:
            raise ReaderError(f"{source}: two columns could be {key}: {names[index[key]]!r} and {name!r}")
        index[key] = i
        if unit is not None:
            written_per[kind][name] = unit
    wanted = ("t", "gx", "gy", "gz", "ax", "ay", "az") if need_time else ("gx", "gy", "gz", "ax", "ay", "az")
    if not need_time and "t" in index:
        raise ReaderError(
            f"{source}: has a time column {names[index['t']]!r}; a sample rate (--rate) is only for "
            "files without one"
        )
    if missing := [k for k in wanted if k not in index]:
        found = ", ".join(repr(n) for n in names)
        only_time = missing == ["t"]
        raise ReaderError(
            f"{source}: no column for {', '.join(missing)}; columns found: {found}; "
            + (
                "if the samples are evenly spaced, give their rate (--rate HZ)"
                if only_time
                else f"expected names like {EXAMPLE_NAMES}"
            )
        )
    written: dict[Kind, str | None] = {}
    for kind, per in written_per.items():
        canon = {}
        for col, text in per.items():
            unit = canonical_unit(kind, text)
            if unit is None:
                raise UnitsError(
                    f"{source}: column {col!r}: unit {text!r} is not one imunav reads "
                    f"({' or '.join(FACTORS[kind])})"
                )
            canon[col] = unit
        if len(set(canon.values())) > 1:
            raise UnitsError(f"{source}: the {kind} columns disagree on their unit: {canon}")
        written[kind] = next(iter(canon.values()), None)
    return ColumnMap(index, written)


def resolve_units(
    source: object, cmap: ColumnMap, layout: str | None, given: dict[Kind, str | None]
) -> tuple[dict[Kind, str], dict[Kind, str]]:
    """Units per kind and where each came from (``header``, ``user``, ``layout <name>``)."""
    units: dict[Kind, str] = {}
    origin: dict[Kind, str] = {}
    missing: dict[Kind, str] = {}
    defaults = KNOWN_LAYOUTS[layout][1] if layout else {}
    what = {"time": "time", "gyro": "gyro", "accel": "accel"}
    kinds: tuple[Kind, ...] = ("time", "gyro", "accel") if "t" in cmap.index else ("gyro", "accel")
    for kind in kinds:
        written = cmap.written[kind]
        user = user_unit(kind, given[kind])
        if written and user and written != user:
            raise UnitsError(f"{source}: {FLAGS[kind]} {user} contradicts the header, which says {written}")
        if written:
            units[kind], origin[kind] = written, "header"
        elif user:
            units[kind], origin[kind] = user, "user"
        elif kind in defaults:
            units[kind], origin[kind] = defaults[kind], f"layout {layout}"
        else:
            missing[kind] = what[kind]
    if missing:
        raise UnitsError(missing_units_message(source, missing))
    return units, origin


def detect_layout(names: list[str]) -> str | None:
    """Name of a known export layout (``xsens-dot``), ignoring unnamed index columns."""
    named = tuple(n for n in names if n)
    for layout, (cols, _) in KNOWN_LAYOUTS.items():
        if named == cols:
            return layout
    return None


def is_euroc_header(names: list[str]) -> bool:
    """True for the EuRoC ASL IMU header ``#timestamp [ns],w_RS_S_x [rad s^-1],...``."""
    return len(names) >= 7 and names[0].startswith("timestamp") and names[1].startswith("w_RS_S_x")


#: First bytes of a gzip stream: a compressed csv (``log.csv.gz``) is read the same way.
GZIP_MAGIC = b"\x1f\x8b"


def _gunzip(data: bytes, source: Path) -> bytes:
    try:
        return gzip.decompress(data)
    except (OSError, EOFError, zlib.error) as err:
        raise ReaderError(f"{source}: not a readable gzip file ({err})") from err


#: Files from this size on are memory-mapped rather than read (no copy of the bytes: ~0.2 s per 500 MB).
MMAP_BYTES = 1 << 24


def _load(source: Path) -> Data:
    """The file's bytes: a read-only memory map for a large file, else read."""
    try:
        with source.open("rb") as fh:
            if os.fstat(fh.fileno()).st_size < MMAP_BYTES:
                return fh.read()
            return mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    except OSError as err:
        raise ReaderError(f"{source}: cannot read ({err.strerror or err})") from err


def header_table(data: Data, header: Header, cols: list[int], source: Path, *, fast: bool = True) -> Table:
    """The numeric rows below ``header`` (columns ``cols``); ReaderError if there are none."""
    table = parse_table(
        data,
        header.body_start,
        header.body_line,
        ncols=len(header.names),
        wanted=cols,
        names=header.names,
        delim=header.delim,
        source=source,
        fast=fast,
    )
    if table.values.shape[0] == 0:
        raise ReaderError(f"{source}: header only, no data rows")
    return table


def read_csv(
    path: str | Path,
    *,
    time_units: str | None = None,
    gyro_units: str | None = None,
    accel_units: str | None = None,
    fast: bool = True,
    rate_hz: float | None = None,
    on_duplicate: str = "error",
) -> ImuLog:
    """Read a delimited-text IMU log with a header line.

    Parameters
    ----------
    path : path-like
        The file.
    time_units : {"s", "ms", "us", "ns"}, optional
        Unit of the time column where the header does not say it.
    gyro_units : {"rad/s", "deg/s"}, optional
        Unit of the gyro columns where the header does not say it.
    accel_units : {"m/s2", "g"}, optional
        Unit of the accelerometer columns where the header does not say it (g = 9.80665 m/s^2).
    fast : bool
        Use the numba scanner (the reference parser gives the same result, slower).
    rate_hz : float, optional
        For a file without a time column: its sample rate; times are ``k / rate_hz`` s.
    on_duplicate : {"error", "first", "mean"}
        Repeated time stamps with different readings (see :func:`imunav.readers.read`).

    Returns
    -------
    ImuLog
        ``t_s`` (n,) s in the file's clock; ``gyro_b_radps`` (n, 3) rad/s and ``accel_b_mps2``
        (n, 3) m/s^2 on the sensor's own axes. ``meta`` has ``source``, ``format``, ``columns``,
        ``units``, ``units_source``, ``warnings`` and ``gaps``.

    Raises
    ------
    ReaderError
        Missing/empty file, header only, unknown columns, a non-numeric or NaN value, time going
        backwards, a duplicate stamp with different readings.
    UnitsError
        Units not written and not given, or given and contradicting the header.
    """
    source = Path(path)
    if rate_hz is not None and not (math.isfinite(rate_hz) and rate_hz > 0):
        raise SettingsError(f"the sample rate must be a positive number of Hz, got {rate_hz!r}")
    if rate_hz is not None and time_units is not None:
        raise SettingsError("give a time unit (--time-units) or a sample rate (--rate), not both")
    data = _load(source)
    if data[:2] == GZIP_MAGIC:
        data = _gunzip(bytes(data), source)
    early: list[str] = []
    data = _cr_line_ends(data, source, early)
    header = read_header(data, source)
    cmap = map_columns(header.names, source, need_time=rate_hz is None)
    layout = detect_layout(header.names)
    units, origin = resolve_units(
        source, cmap, layout, {"time": time_units, "gyro": gyro_units, "accel": accel_units}
    )
    order = (
        ("t", "gx", "gy", "gz", "ax", "ay", "az") if rate_hz is None else ("gx", "gy", "gz", "ax", "ay", "az")
    )
    cols = [cmap.index[k] for k in order]
    table = header_table(data, header, cols, source, fast=fast)
    vals = table.values
    if rate_hz is None:
        raw_t = _unwrap_clock(vals[:, 0], source, units["time"], row_namer(table.lines), early)
        t_s = raw_t / TIME_DIVISORS[units["time"]]
    else:
        vals = np.column_stack([np.zeros(len(vals)), vals])
        t_s = np.arange(len(vals)) / float(rate_hz)
        units["time"], origin["time"] = "s", f"--rate {rate_hz:g} Hz"
        warn(f"{source}: no time column; times are sample number / {rate_hz:g} Hz (given rate)", early)
    gyro = vals[:, 1:4] * FACTORS["gyro"][units["gyro"]]
    accel = vals[:, 4:7] * FACTORS["accel"][units["accel"]]
    names = (
        [header.names[c] for c in cols] if rate_hz is None else ["(rate)", *(header.names[c] for c in cols)]
    )
    fmt = "euroc" if is_euroc_header(header.names) else (layout or "csv")
    meta: dict[str, Any] = {
        "source": str(source),
        "format": fmt,
        "columns": names,
        "units": dict(units),
        "units_source": dict(origin),
        "frame": "sensor axes as in the file (taken as imunav body axes)",
    }
    return build_imu_log(
        source,
        np.ascontiguousarray(t_s),
        np.ascontiguousarray(gyro),
        np.ascontiguousarray(accel),
        meta,
        names=names,
        name_row=row_namer(table.lines),
        notes=[*early, *_emit(table.warnings)],
        check_units=True,
        on_duplicate=on_duplicate,
    )


def _emit(parser_notes: list[str]) -> list[str]:
    """Warn for the repairs the parser made (it only records them)."""
    notes: list[str] = []
    for note in parser_notes:
        warn(note, notes)
    return notes


#: Counters that wrap: a 32-bit tick count (us: every 71.6 min, ms: every 49.7 days).
CLOCK_WRAP: Final = 2.0**32


def _unwrap_clock(raw: FloatArray, source: Path, unit: str, name_row: Any, notes: list[str]) -> FloatArray:
    """Undo 32-bit clock wraps in the raw time column: a step back by ~2**32 ticks, then on as before.

    A step is a wrap when adding 2**32 ticks makes it a normal step (within 10 median steps);
    any other step back is left for the time-order check to report.
    """
    steps = np.diff(raw)
    back = np.flatnonzero(steps < 0)
    if not back.size:
        return raw
    forward = steps[steps > 0]
    med = float(np.median(forward)) if forward.size else 0.0
    wraps = back[np.abs(steps[back] + CLOCK_WRAP - med) <= 10.0 * med]
    if not wraps.size:
        return raw
    jump = np.zeros(raw.size)
    jump[wraps + 1] = CLOCK_WRAP
    warn(
        f"{source}: unwrapped {wraps.size} 32-bit clock wrap(s) of the time column (2^32 {unit} back, first "
        f"at {name_row(int(wraps[0]) + 1)}); the times continue across",
        notes,
    )
    return np.asarray(raw + np.cumsum(jump), dtype=np.float64)


def _cr_line_ends(data: Data, source: Path, notes: list[str]) -> Data:
    """A file whose lines end in CR alone (classic Mac, some spreadsheet exports) with LF line ends."""
    head = bytes(data[:65536])
    if b"\n" in head or b"\r" not in head:
        return data
    warn(f"{source}: lines end in CR only (an old Mac / spreadsheet export); read them as line breaks", notes)
    return bytes(data).replace(b"\r", b"\n")
